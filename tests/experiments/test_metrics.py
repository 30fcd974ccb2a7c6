"""Metrics on hand-made cases."""

import numpy as np
import pytest

from experiments.metrics import (
    aggregate_runs,
    fingertip_error_px,
    joint_angle_error_deg,
    loss_threshold_px,
    lost_at_frame,
    summarise_run,
    tracked_fraction,
)
from experiments.records import RunRecord, RunSummary


def test_joint_error_is_rms_over_joints():
    truth = np.zeros((2, 20))
    est = np.zeros((2, 20))
    est[0, :5] = 4.0  # rms = sqrt(5 * 16 / 20) = 2
    est[1] = -3.0
    np.testing.assert_allclose(joint_angle_error_deg(est, truth), [2.0, 3.0])


def test_joint_error_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="same shape"):
        joint_angle_error_deg(np.zeros((3, 20)), np.zeros((3, 19)))


def test_fingertip_error_is_mean_distance():
    truth = np.zeros((1, 5, 2))
    est = np.zeros((1, 5, 2))
    est[0, 0] = [3.0, 4.0]  # 5 px on one tip, 0 on the others
    est[0, 1] = [0.0, 10.0]
    np.testing.assert_allclose(fingertip_error_px(est, truth), [3.0])


def test_lost_needs_a_full_run_above_threshold():
    thr = loss_threshold_px(200.0, 0.1)
    assert thr == pytest.approx(20.0)
    # a run of 9 bad frames is not a loss; the later run of 10 is, from its first frame
    err = np.r_[np.zeros(3), np.full(9, 25.0), np.zeros(2), np.full(10, 25.0), np.zeros(4)]
    assert lost_at_frame(err, thr, run=10) == 14
    assert lost_at_frame(np.full(30, 19.9), thr, run=10) is None
    # exactly at the threshold is not above it
    assert lost_at_frame(np.full(30, 20.0), thr, run=10) is None
    # a loss from frame 0
    assert lost_at_frame(np.full(10, 50.0), thr, run=10) == 0
    # shorter than the run length: never lost
    assert lost_at_frame(np.full(5, 50.0), thr, run=10) is None


def test_nan_frames_never_count_as_bad():
    err = np.full(20, 50.0)
    err[5] = np.nan
    assert lost_at_frame(err, 20.0, run=10) == 6


def test_tracked_fraction():
    assert tracked_fraction(None, 50) == 1.0
    assert tracked_fraction(0, 50) == 0.0
    assert tracked_fraction(25, 100) == 0.25
    with pytest.raises(ValueError):
        tracked_fraction(None, 0)


def test_summary_and_aggregate():
    tip = np.r_[np.zeros(10), np.full(10, 100.0)]
    s = summarise_run(np.full(20, 2.0), tip, seconds=4.0, n_particles=100, hand_length_px=180.0)
    assert s["lost_at_frame"] == 10
    assert s["tracked_fraction"] == 0.5
    assert s["mean_tip_error_px"] == pytest.approx(50.0)
    assert s["mean_joint_error_deg"] == pytest.approx(2.0)
    assert s["fps"] == pytest.approx(5.0)
    never = dict(s, lost_at_frame=None, tracked_fraction=1.0)
    agg = aggregate_runs({"0": s, "1": never})
    assert agg["tracked_fraction"] == pytest.approx(0.75)
    assert agg["lost_at_frame"] == 10.0 and agg["n_lost"] == 1 and agg["n_seeds"] == 2
    assert aggregate_runs([never])["lost_at_frame"] is None


def _payload(seq: str, seed: int, tracked: float) -> RunRecord:
    summary = RunSummary(tracked_fraction=tracked, lost_at_frame=None, mean_joint_error_deg=1.0,
                         mean_tip_error_px=2.0, fps=10.0, n_particles=10, n_frames=20)
    return RunRecord(method="m", seed=seed, state_space="joint", weighting="standard",
                     n_particles=10, sequence={"name": seq}, summary=summary)


def test_method_summaries_keep_runs_of_different_sequences_apart():
    from experiments.report import method_summaries

    runs = [_payload("a", 0, 1.0), _payload("a", 1, 0.5), _payload("b", 0, 0.0),
            _payload("b", 1, 0.5)]  # fmt: skip
    m = method_summaries(runs)["m"]
    assert sorted(m["per_seed"]) == ["a/0", "a/1", "b/0", "b/1"]
    assert m["aggregate"]["n_seeds"] == 4
    assert m["aggregate"]["tracked_fraction"] == pytest.approx(0.5)
    # one sequence: runs are keyed by seed alone
    assert sorted(method_summaries(runs[:2])["m"]["per_seed"]) == ["0", "1"]
