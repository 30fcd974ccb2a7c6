"""The glove's thumb is calibrated to the cardboard thumb (hand.motion.glove.GLOVE_CALIBRATION).

Without the calibration the recorded thumb rotation (median about 80 deg) swings the model's
thumb across the whole palm and past the little finger, or below the wrist; these tests pin
that the shipped fixtures and model keep it inside the hand.
"""

from __future__ import annotations

import numpy as np

from hand.model.cardboard import cardboard_hand
from hand.model.joints import JOINT_LIMITS, JOINT_NAMES
from hand.model.kinematics import ArticulatedModel
from hand.motion.fixtures import list_fixture_trajectories, load_fixture_trajectory
from hand.motion.glove import (
    GLOVE_CALIBRATION,
    GLOVE_COLUMNS,
    GLOVE_TO_JOINT,
    glove_to_joint_angles,
    load_r2g,
)
from hand.motion.natural_motion import NaturalMotionModel
from tests.shared_data import require_shared_data

ROT = JOINT_NAMES.index("thumb_cmc_rot")


def _outside(theta: np.ndarray) -> np.ndarray:
    """Per pose: the thumb tip below the wrist line or past the palm's ulnar border."""
    model = ArticulatedModel(cardboard_hand(160.0))
    proj = model.project(np.asarray(theta, dtype=float), np.zeros(2), clip=True)
    palm = proj.quads[:, proj.link_index("palm")]
    tip = proj.end_effector_tips[:, 0]  # right hand, palm on: the thumb side is image right
    return (tip[:, 1] > palm[:, :, 1].max(axis=1)) | (tip[:, 0] < palm[:, :, 0].min(axis=1))


def _uncalibrate(theta: np.ndarray) -> np.ndarray:
    """The same frames with the thumb rotation as the plain sign-and-units conversion."""
    offset, gain = GLOVE_CALIBRATION["thumb_cmc_rot"]
    out = np.array(theta, dtype=float)
    out[:, ROT] = np.clip(out[:, ROT] / gain + offset, *JOINT_LIMITS["thumb_cmc_rot"])
    return out


def test_calibration_maps_the_rest_reading_to_the_model_rest():
    offset, gain = GLOVE_CALIBRATION["thumb_cmc_rot"]
    assert (offset, gain) == (8.5, 0.55)
    assert set(GLOVE_CALIBRATION) <= set(GLOVE_TO_JOINT)
    rows = np.zeros((3, 23))
    col = GLOVE_COLUMNS.index("T_Rot")
    rows[:, col] = -np.radians([8.5, 131.3, 84.4])  # rest, 99th percentile, grasp peak
    rows[:, GLOVE_COLUMNS.index("I_MCP")] = -0.5
    out = glove_to_joint_angles(rows)
    np.testing.assert_allclose(out[:, ROT], [0.0, 67.54, 41.745], atol=1e-9)
    plain = glove_to_joint_angles(rows, calibrate=False)
    np.testing.assert_allclose(plain[:, ROT], [8.5, 131.3, 84.4])
    # every other joint is untouched by the calibration
    others = np.arange(len(JOINT_NAMES)) != ROT
    np.testing.assert_array_equal(out[:, others], plain[:, others])


def test_shipped_fixtures_keep_the_thumb_tip_inside_the_hand():
    names = list_fixture_trajectories()
    theta = np.concatenate([load_fixture_trajectory(n).angles for n in names])
    assert theta.shape[0] >= 1200
    assert _outside(theta).mean() <= 0.01  # radial of the ulnar border and above the wrist
    # the uncalibrated thumb (the fixtures as they were) leaves the hand in most frames
    assert _outside(_uncalibrate(theta)).mean() > 0.4
    # and the calibrated thumb still moves: towards opposition and back
    assert np.percentile(theta[:, ROT], 95) - np.percentile(theta[:, ROT], 5) > 30


def test_shipped_model_bases_keep_the_thumb_inside_the_hand():
    model = NaturalMotionModel.default()
    theta = model.to_joint_angles(model.bases)
    out = _outside(theta)
    share = np.asarray(model.info["basis_frames"], dtype=float)
    share /= share.sum()
    assert out.sum() <= 3 and share[out].sum() < 0.06
    assert _outside(_uncalibrate(theta)).sum() >= 10  # as learned before: b3, b24, ... outside


def test_training_frames_thumb_inside_the_hand():
    trajectories, _ = load_r2g(require_shared_data(), (1, 2, 3, 4, 5))
    theta = np.concatenate([t.angles for t in trajectories])
    assert abs(np.median(theta[:, ROT]) - 39.7) < 1.0  # was 80.8 deg uncalibrated
    outside = _outside(theta)
    assert outside.mean() < 0.08  # was 68 %
    first = np.array([t.angles[0, ROT] for t in trajectories])
    assert abs(np.median(first)) < 0.5  # the hand at rest: the model's rest thumb
