"""Run records: typed, picklable, and the files they write read back to the same bytes."""

import pickle

import numpy as np
import pytest

from experiments.experiment import stack_frames
from experiments.io import format_csv, parse_csv
from experiments.records import RunFailure, RunFrames, RunRecord, RunSummary
from experiments.smoothing import SmoothedEstimate


def _frames(seed: int = 0, smoothed: bool = True, T: int = 5) -> RunFrames:
    rng = np.random.default_rng(seed)
    joints, poses = ("a", "b"), ("tx", "ty", "rotation", "scale")
    tip = rng.normal(size=T)
    tip[1] = np.nan  # no truth on one frame: an empty cell
    sm = None
    if smoothed:
        sm = SmoothedEstimate(
            rng.normal(size=(T, 2)), rng.normal(size=(T, 4)), rng.normal(size=T),
            rng.normal(size=T), 0.5, "backward simulation, M = 4",
        )  # fmt: skip
    ess = rng.uniform(1, 8, size=T)
    return RunFrames(
        joint_names=joints, pose_labels=poses, estimate_angles=rng.normal(size=(T, 2)),
        estimate_pose=rng.normal(size=(T, 4)), joint_error=rng.normal(size=T), tip_error=tip,
        ess=ess, ess_fraction=ess / 8, resampled=rng.uniform(size=T) < 0.5,
        log_evidence_increments=rng.normal(size=T), estimate_std=rng.uniform(size=(T, 2)),
        smoothed=sm,
    )  # fmt: skip


def _summary(**kw) -> RunSummary:
    return RunSummary.from_dict({
        "tracked_fraction": 1.0, "lost_at_frame": None, "mean_joint_error_deg": 2.0,
        "mean_tip_error_px": 3.0, "fps": 10.0, "n_particles": 8, "on_track_fraction": 0.5,
        "recovered_frames": 0, "n_frames": 5, "median_ess": 1.5, "degenerate_fraction": 0.2,
        "evals_per_frame": 8.0, **kw,
    })  # fmt: skip


def test_summary_keeps_the_order_of_summary_json_and_unknown_keys():
    plain = _summary()
    assert list(plain.to_dict()) == list(RunSummary.KEY_ORDER[:-3])
    assert RunSummary.from_dict(plain.to_dict()) == plain
    smooth = _summary(smoothed_mean_joint_error_deg=1.0, smoothed_mean_tip_error_px=None,
                      smoother="fixed lag", keypoint_error_px=4.0)  # fmt: skip
    assert smooth.smoother == "fixed lag" and smooth.extra == {"keypoint_error_px": 4.0}
    assert list(smooth.to_dict())[-4:] == [*RunSummary.KEY_ORDER[-3:], "keypoint_error_px"]
    with pytest.raises(KeyError, match="n_frames"):
        RunSummary.from_dict({"n_particles": 3})


@pytest.mark.parametrize("smoothed", [True, False])
def test_frames_csv_reads_back_to_the_same_bytes(smoothed):
    frames = _frames(smoothed=smoothed)
    text = format_csv(frames.frames_columns())
    back = RunFrames.from_columns(parse_csv(text), smoother="backward simulation, M = 4")
    assert format_csv(back.frames_columns()) == text
    assert back.joint_names == frames.joint_names and back.pose_labels == frames.pose_labels
    assert back.resampled.dtype == bool
    assert (back.smoothed is None) == (not smoothed)
    if smoothed:
        assert back.smoothed.description == "backward simulation, M = 4"
        assert format_csv(back.smoothed_trajectory_columns()) == format_csv(
            frames.smoothed_trajectory_columns()
        )
    assert back.log_evidence == frames.log_evidence


def test_stacked_frames_have_a_seed_column_and_read_back():
    runs = [
        RunRecord("m", seed, "joint", "standard", 8, {"name": "s"}, _summary(), _frames(seed))
        for seed in (3, 1)
    ]
    text = stack_frames(runs)
    assert text.startswith("seed,frame,joint_error_deg,")
    cols = parse_csv(text)
    assert cols["seed"].tolist() == [1] * 5 + [3] * 5
    one = RunFrames.from_columns({k: v[cols["seed"] == 3] for k, v in cols.items()})
    assert format_csv(one.frames_columns()) == format_csv(runs[0].frames.frames_columns())
    with pytest.raises(ValueError, match="with frames"):
        stack_frames([runs[0].replace(frames=None)])


def test_records_pickle_for_worker_processes():
    record = RunRecord(
        "m", 0, "joint", "standard", 8, {"name": "s"}, _summary(), _frames(),
        log_evidence=-3.0, timing={"wall_s": 1.0}, key="abc", point={"n_particles": 8},
    )  # fmt: skip
    back = pickle.loads(pickle.dumps(record))
    assert back.key == "abc" and back.point == {"n_particles": 8} and back.ok
    assert back.summary == record.summary
    np.testing.assert_array_equal(back.frames.estimate_angles, record.frames.estimate_angles)
    failure = RunFailure("m", 1, "ValueError: no", "Traceback ...", {"wall_s": 0.1}, "k", {})
    back = pickle.loads(pickle.dumps(failure))
    assert back == failure and not back.ok and back.status == "failed" and back.sequence is None
    with pytest.raises(AttributeError):
        record.seed = 2  # frozen
