"""Keypoints of the cardboard hand, the fit to 2-D keypoints, the keypoint terms, skin colour."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage as ndi

import smc
from hand import (
    FINGERS,
    KEYPOINT_NAMES,
    ArticulatedModel,
    KeypointImportance,
    KeypointLikelihood,
    ObservationPipeline,
    StateSpace,
    cardboard_hand,
    fit_state_to_keypoints,
    fit_to_keypoints,
    keypoint_columns,
    model_keypoints,
    named_pose,
    render_silhouettes,
)
from hand.model.observation import Observation
from hand.model.skin import SkinColourModel


def _truth(handedness="left", hl=190.0, ratio=0.48, pose_name="pinch", pose=(130, 128, 0.3, 1.0),
           distal=1.0):  # fmt: skip
    model = ArticulatedModel(
        cardboard_hand(hl, ratio * hl, handedness=handedness, distal_ratio=distal)
    )
    angles = named_pose(pose_name)
    return model, angles, np.asarray(pose, float), model_keypoints(model.project(angles, pose))[0]


def test_keypoints_are_the_model_joints():
    model, angles, pose, kp = _truth()
    proj = model.project(angles, pose)
    names = proj.link_names
    assert kp.shape == (21, 2) and len(KEYPOINT_NAMES) == 21
    tips = [KEYPOINT_NAMES.index(f"{f}_tip") for f in FINGERS]
    np.testing.assert_allclose(kp[tips], proj.end_effector_tips[0])
    np.testing.assert_allclose(kp[KEYPOINT_NAMES.index("index_pip")],
                               proj.base[0, names.index("index_middle")])  # fmt: skip
    np.testing.assert_allclose(kp[KEYPOINT_NAMES.index("thumb_mcp")],
                               proj.base[0, names.index("thumb_metacarpal")])  # fmt: skip
    palm = names.index("palm")
    np.testing.assert_allclose(kp[0], proj.quads[0, palm, :2].mean(axis=0))
    assert keypoint_columns()[:3] == ["wrist_u", "wrist_v", "thumb_mcp_u"]


def test_fit_recovers_proportions_pose_and_points():
    _, _, pose, kp = _truth()
    fit = fit_to_keypoints(kp, handedness="left")
    assert fit.rms_px < 1.5
    assert abs(fit.hand_length - 190.0) < 4.0
    assert abs(fit.pose[2] - pose[2]) < 0.05
    np.testing.assert_allclose(fit.pose[:2], pose[:2], atol=3.0)


def test_fit_recovers_the_fingers_distal_ratio():
    """Fingertips further out than the table's (datasets mark the skin's end): the fit
    picks the ratio from its grid, and the fitted spec carries it."""
    _, _, _, kp = _truth(distal=1.3, pose_name="open")
    fit = fit_to_keypoints(kp, handedness="left")
    assert fit.distal_ratio == 1.3 and fit.rms_px < 1.0
    assert "distal segments x 1.3" in fit.spec().description
    table = fit_to_keypoints(kp, handedness="left", distal_ratios=(1.0,))
    assert table.distal_ratio == 1.0 and table.rms_px > fit.rms_px + 1.0
    # a curled hand of the table's proportions keeps the table (the ratio must not absorb
    # the pose's residual)
    assert fit_to_keypoints(_truth(pose_name="fist")[3], handedness="left").distal_ratio == 1.0
    with pytest.raises(ValueError, match="distal_ratios"):
        fit_to_keypoints(kp, distal_ratios=())
    with pytest.raises(ValueError, match="distal_ratios"):
        fit_to_keypoints(kp, distal_ratios=(1.0, -2.0))


def test_wrong_handedness_fits_worse_and_missing_points_are_allowed():
    _, _, _, kp = _truth()
    right = fit_to_keypoints(kp, handedness="right")
    auto = fit_to_keypoints(kp)
    assert auto.handedness == "left" and right.rms_px > 3 * auto.rms_px + 3
    partial = kp.copy()
    partial[[2, 7, 13]] = np.nan
    fit = fit_to_keypoints(partial, handedness="left")
    assert np.isnan(fit.residuals_px[[2, 7, 13]]).all() and fit.rms_px < 2.0
    with pytest.raises(ValueError, match=r"shape \(21, 2\)"):
        fit_to_keypoints(kp[:20])
    with pytest.raises(ValueError, match="at least 6"):
        fit_to_keypoints(np.full((21, 2), np.nan))


def test_refit_from_the_previous_frame():
    model, angles, pose, kp = _truth(pose_name="fist")
    start = np.concatenate([pose[:3] + [6, -5, 0.1], [0.05], named_pose("open")])
    x, res, rms = fit_state_to_keypoints(model, kp, start)
    assert rms < 3.0 and res.shape == (21,)


def test_keypoint_likelihood_is_the_t_density_and_silent_without_points():
    model, angles, pose, kp = _truth()
    space = StateSpace.joint_space(model.joint_names, pose="similarity")
    states = space.from_render(np.stack([angles, angles]), np.stack([pose, pose + [5, 0, 0, 0]]))
    obs = Observation(np.zeros((256, 256), bool), np.zeros((256, 256), bool), (256, 256))
    lik = KeypointLikelihood(model, space, sigma_px=5.0, dof=4.0)
    np.testing.assert_array_equal(lik.log_likelihood(states, obs), [0.0, 0.0])
    obs.keypoints = kp
    ll = lik.log_likelihood(states, obs)
    # every point 5 px off in the second state: 21 * -(4 + 2) / 2 * log(1 + 1 / 4)
    np.testing.assert_allclose(ll, [0.0, -21 * 3.0 * np.log1p(0.25)], atol=1e-9)
    obs.keypoints = kp.copy()
    obs.keypoints[:10] = np.nan
    np.testing.assert_allclose(lik.log_likelihood(states, obs)[1], -11 * 3.0 * np.log1p(0.25))


def test_keypoint_importance_centres_on_the_fit_and_declines_without_points():
    model, angles, pose, kp = _truth()
    space = StateSpace.joint_space(model.joint_names, pose="similarity")
    start = space.from_render(named_pose("open")[None], pose[None])[0]
    imp = KeypointImportance(model, space, start)
    blank = Observation(np.zeros((8, 8), bool), np.zeros((8, 8), bool), (8, 8))
    rng = np.random.default_rng(0)
    assert imp.sample(5, blank, rng) is None and imp.log_density(start[None], blank) is None
    obs = Observation(np.zeros((8, 8), bool), np.zeros((8, 8), bool), (8, 8), keypoints=kp)
    draws = imp.sample(4000, obs, rng)
    fitted = imp.fitted_state(obs)
    ang, pos = space.to_render(fitted[None])
    assert np.abs(model_keypoints(model.project(ang, pos))[0] - kp).max() < 3.0
    assert np.all(np.abs(draws.mean(axis=0) - fitted) < 4 * imp.sd / np.sqrt(4000))
    logd = imp.log_density(draws[:3], obs)
    z = (draws[:3] - fitted) / imp.sd
    expect = -0.5 * (z**2).sum(1) - np.log(imp.sd).sum() - 0.5 * len(fitted) * np.log(2 * np.pi)
    np.testing.assert_allclose(logd, expect)


def test_learned_skin_segments_the_hand_against_a_skin_like_background():
    rng = np.random.default_rng(1)
    model, angles, pose, _ = _truth(pose=(128, 128, 0.0, 1.0))
    hand = render_silhouettes(model.project(angles, pose), (256, 256))[0]
    frame = np.empty((256, 256, 3))
    frame[:] = (0.55, 0.45, 0.35)  # brownish, inside the fixed YCbCr skin box
    frame[:, :40] = (0.1, 0.3, 0.8)
    frame[hand] = (0.85, 0.55, 0.45)
    frame = np.clip(frame + 0.01 * rng.standard_normal(frame.shape), 0, 1)
    fixed = ObservationPipeline(segmentation="skin").process(frame)
    skin = SkinColourModel.learn(frame, hand)
    learned = ObservationPipeline(
        segmentation="learned", skin_model=skin, largest_region=True, edge_band=4
    ).process(frame)
    iou = lambda m: (m & hand).sum() / (m | hand).sum()  # noqa: E731
    assert iou(learned.silhouette) > 0.9 > iou(fixed.silhouette) + 0.2
    far = ~ndi.binary_dilation(hand, iterations=8)  # edges far from the hand go with edge_band
    assert learned.edges[far].sum() == 0 < fixed.edges[far].sum()
    with pytest.raises(ValueError, match="skin_model"):
        ObservationPipeline(segmentation="learned")


def test_largest_region_does_not_depend_on_min_region():
    mask_image = np.zeros((40, 40, 3))
    mask_image[5:15, 5:15] = (0.85, 0.6, 0.5)
    mask_image[20:38, 20:38] = (0.85, 0.6, 0.5)
    for min_region in (0, 1, 30):
        obs = ObservationPipeline(largest_region=True, min_region=min_region,
                                  morph_radius=0).process(mask_image)  # fmt: skip
        assert obs.silhouette.sum() == 18 * 18


def test_keypoint_importance_without_a_cache_fits_once_per_frame():
    model, angles, pose, kp = _truth()
    space = StateSpace.joint_space(model.joint_names, pose="similarity")
    start = space.from_render(named_pose("open")[None], pose[None])[0]
    imp = KeypointImportance(model, space, start)

    class Bare:  # an observation without a cache
        keypoints = kp

    frame = Bare()
    draws = imp.sample(3, frame, np.random.default_rng(0))
    first = imp.fitted_state(frame)
    assert imp.fitted_state(frame) is first  # not refitted from the moved start
    assert imp.log_density(draws, frame).shape == (3,)
    with pytest.raises(ValueError, match="sigma_deg"):
        KeypointImportance(model, space, start, sigma_deg=0.0)


def test_state_sigmas_per_column_and_named_errors():
    space = StateSpace.joint_space(tuple(f"j{i}" for i in range(3)), pose="similarity")
    np.testing.assert_allclose(space.state_sigmas(5.0, 2.0, 0.1, 0.03),
                               [2.0, 2.0, 0.1, 0.03, 5.0, 5.0, 5.0])  # fmt: skip
    flat = StateSpace.joint_space(("a", "b"), pose="translation")
    np.testing.assert_allclose(flat.state_sigmas(4.0, 3.0), [3.0, 3.0, 4.0, 4.0])
    # orthonormal configuration axes keep the per-joint spread on every axis
    axes = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 2)))[0].T
    config = StateSpace(("a", "b", "c"), pose="none", basis=axes)
    np.testing.assert_allclose(config.state_sigmas(6.0), [6.0, 6.0])
    with pytest.raises(ValueError, match="sigma_rotation_rad"):
        space.state_sigmas(5.0, 2.0, -0.1, 0.03)


def test_weak_perspective_state_space_round_trips_and_refuses_what_it_cannot_hold():
    names = tuple(f"j{i}" for i in range(3))
    space = StateSpace.joint_space(names, pose="weak_perspective")
    assert space.labels[:6] == ("tx", "ty", "rotation", "log_scale", "roll", "pitch")
    pose = np.array([[10.0, 20.0, 0.3, 1.5, -0.2, 0.4]])
    states = space.from_render(np.array([[1.0, 2.0, 3.0]]), pose)
    np.testing.assert_allclose(states[0, :6], [10, 20, 0.3, np.log(1.5), -0.2, 0.4])
    angles, back = space.to_render(states)
    np.testing.assert_allclose(back, pose) and np.testing.assert_allclose(angles, [[1, 2, 3]])
    # a similarity pose is a weak-perspective one facing the camera
    np.testing.assert_allclose(space.from_render(angles, pose[:, :4])[0, 4:6], [0.0, 0.0])
    np.testing.assert_allclose(space.state_sigmas(5.0, 2.0, 0.1, 0.03, 0.07)[:6],
                               [2.0, 2.0, 0.1, 0.03, 0.07, 0.07])  # fmt: skip
    similarity = StateSpace.joint_space(names, pose="similarity")
    with pytest.raises(ValueError, match="cannot hold roll/pitch"):
        similarity.from_render(angles, pose)
    with pytest.raises(ValueError, match="sigma_tilt_rad"):
        space.state_sigmas(5.0, 2.0, 0.1, 0.03, 0.0)


def test_fit_with_tilt_recovers_a_hand_turned_out_of_the_image_plane():
    model, angles, _, _ = _truth(pose_name="point")
    pose = np.array([128.0, 128.0, 0.2, 1.0, 0.35, -0.45])
    kp = model_keypoints(model.project(angles, pose))[0]
    flat = np.concatenate([pose[:3] + [3, -2, 0.05], [0.0], named_pose("open")])
    # the pull towards the true posture isolates the tilt (the default pull is towards the
    # open hand)
    _, _, rms_flat = fit_state_to_keypoints(model, kp, flat, rest_angles=angles)
    tilted = np.concatenate([flat[:4], [0.0, 0.0], flat[4:]])
    x, res, rms = fit_state_to_keypoints(model, kp, tilted, rest_angles=angles)
    assert x.shape == (26,) and rms < 1.0 and rms_flat > 3.0
    np.testing.assert_allclose(x[4:6], pose[4:6], atol=0.05)
    with pytest.raises(ValueError, match="4 \\+ 20"):
        fit_state_to_keypoints(model, kp, tilted[:25])


def test_fit_covariance_is_the_inverse_gauss_newton_curvature():
    from hand.tracking.keypoint_fit import fit_covariance

    model, angles, pose, kp = _truth()
    start = np.concatenate([pose[:3], [0.0], angles])
    x, _, _ = fit_state_to_keypoints(model, kp, start)
    cov = fit_covariance(model, kp, x, 2.0)
    assert cov.shape == (24, 24) and np.all(np.linalg.eigvalsh(cov) > 0)
    # a Gaussian error of 2 px per coordinate scales it as sigma^2
    np.testing.assert_allclose(fit_covariance(model, kp, x, 4.0), 4.0 * cov, rtol=1e-12)
    # translation is pinned by 21 points: its variance lies between sigma^2 / 21 (were it
    # the only unknown) and sigma^2 (one point's)
    assert 4.0 / 21 < cov[0, 0] < 4.0
    # fewer points leave the state less certain
    partial = kp.copy()
    partial[[15, 16, 17, 18, 19, 20]] = np.nan  # the little finger
    little = [4 + model.joint_names.index(n) for n in model.joint_names if "little" in n]
    wide = fit_covariance(model, partial, x, 2.0)
    # ... its joints then rest on the pull alone (40 deg, weighted by the 15 points given)
    np.testing.assert_allclose(np.diag(wide)[little], 4.0 * 40.0**2 / 15, rtol=1e-6)
    assert np.all(np.diag(wide)[little] > 3 * np.diag(cov)[little])
    with pytest.raises(ValueError, match="sigma_px"):
        fit_covariance(model, kp, x, 0.0)


def test_laplace_keypoint_importance_draws_and_scores_its_own_gaussian():
    model, angles, pose, kp = _truth()
    space = StateSpace.joint_space(model.joint_names, pose="weak_perspective")
    start = space.from_render(named_pose("open")[None], pose[None])[0]
    imp = KeypointImportance(model, space, start, laplace_sigma_px=3.0, sigma_deg=0.5,
                             sigma_translation_px=0.5, sigma_rotation_rad=0.01,
                             sigma_log_scale=0.005, sigma_tilt_rad=0.01)  # fmt: skip
    obs = Observation(np.zeros((8, 8), bool), np.zeros((8, 8), bool), (8, 8), keypoints=kp)
    rng = np.random.default_rng(2)
    draws = imp.sample(20000, obs, rng)
    fitted = imp.fitted_state(obs)
    cov = np.cov(draws.T)
    _, kernel = imp._fit(obs)
    tol = 5 * np.sqrt(np.diag(kernel.cov) / 2e4)
    assert np.all(np.abs(draws.mean(axis=0) - fitted) < tol)
    np.testing.assert_allclose(np.diag(cov), np.diag(kernel.cov), rtol=0.05)
    # the density is the full-covariance normal
    d = draws[:5] - fitted
    expect = (-0.5 * np.einsum("ni,ij,nj->n", d, np.linalg.inv(kernel.cov), d)
              - 0.5 * np.linalg.slogdet(2 * np.pi * kernel.cov)[1])  # fmt: skip
    np.testing.assert_allclose(imp.log_density(draws[:5], obs), expect, rtol=1e-9)
    # the covariance: the fit's Laplace approximation (joint space: the fit vector is the
    # state) plus the diagonal floor
    from hand.tracking.keypoint_fit import fit_covariance

    x = np.concatenate([fitted[:6], fitted[6:]])
    np.testing.assert_allclose(kernel.cov, fit_covariance(model, kp, x, 3.0) + np.diag(imp.sd**2))


def test_anchored_fit_keeps_what_the_points_leave_open_at_the_belief():
    from hand.tracking.keypoint_fit import fit_covariance

    model, angles, pose, kp = _truth()
    partial = kp.copy()
    partial[[17, 18, 19, 20]] = np.nan  # the little finger's last three joints and tip
    little = [4 + model.joint_names.index(n) for n in model.joint_names
              if n.startswith("little") and "abd" not in n]  # fmt: skip
    start = np.concatenate([pose[:3], [0.0], angles])
    belief = start.copy()
    belief[little] = 30.0  # what the tracker believed of the little finger
    sigmas = np.full(24, 5.0)
    x, _, _ = fit_state_to_keypoints(model, partial, start, anchor=(belief, sigmas), sigma_px=2.0)
    free, _, _ = fit_state_to_keypoints(model, partial, start)
    # unanchored, the weak pull takes the unseen joints towards the open hand; anchored, they
    # stay near the belief (its 5 deg against the pull's 40 deg, weighted by 17 points)
    assert np.all(np.abs(x[little] - 30.0) < 5.0) and np.all(np.abs(free[little]) < 10.0)
    cov = fit_covariance(model, partial, x, 2.0, anchor=(belief, sigmas))
    # an unseen joint's variance: the belief's and the pull's precisions added (degrees^2)
    pip = 4 + model.joint_names.index("little_pip")
    expect = 1.0 / (1.0 / 5.0**2 + 17 / (2.0**2 * 40.0**2))
    assert cov[pip, pip] == pytest.approx(expect, rel=1e-6)
    with pytest.raises(ValueError, match="anchor must be"):
        fit_state_to_keypoints(model, kp, start, anchor=(belief[:5], sigmas))


def test_anchored_importance_follows_the_recentred_set():
    model, angles, pose, kp = _truth()
    space = StateSpace.joint_space(model.joint_names, pose="similarity")
    start = space.from_render(angles[None], pose[None])[0]
    with pytest.raises(ValueError, match="anchored needs laplace_sigma_px"):
        KeypointImportance(model, space, start, anchored=True)
    imp = KeypointImportance(model, space, start, anchored=True, laplace_sigma_px=3.0)
    obs = Observation(np.zeros((8, 8), bool), np.zeros((8, 8), bool), (8, 8), keypoints=kp)

    # a weighted set: every particle at the belief
    belief = np.repeat(start[None] + np.r_[5.0, 0, 0, 0, np.zeros(20)], 4, axis=0)
    imp.recenter(smc.ParticleSet(belief, np.zeros(4)))
    shifted = imp.fitted_state(obs)
    free = KeypointImportance(model, space, start, laplace_sigma_px=3.0).fitted_state(obs)
    # the belief 5 px to the right pulls the fit's translation that way, against the points
    assert 0.0 < shifted[0] - free[0] < 5.0
