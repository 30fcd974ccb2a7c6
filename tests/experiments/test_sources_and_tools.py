"""Sequence sources (frames folder), and the render / learn / export-trajectories commands."""

import json

import imageio.v3 as iio
import numpy as np
import pytest

from experiments.cli import main
from experiments.errors import SequenceError
from experiments.io import parse_csv
from experiments.sequences import drift_path, read_frames, read_trajectory
from hand.model.joints import JOINT_NAMES
from tests.shared_data import require_shared_data

from .conftest import write_trajectory


@pytest.fixture
def shared_data():
    """The shared CyberGlove folder, or skip (fail on CI)."""
    return require_shared_data()


def test_render_command_writes_frames_overlays_and_truth(tiny_dir, tmp_path):
    out = tmp_path / "rendered"
    code = main([
        "render", str(tiny_dir / "motion.csv"), "--out", str(out), "--png",
        "--set", "sequence.render.width=100", "--set", "sequence.render.height=90",
        "--set", "object.hand_length=60", "--set", "sequence.n_frames=3",
    ])  # fmt: skip
    assert code == 0
    frames = iio.imread(out / "frames.gif")
    assert frames.shape[0] == 3 and frames.shape[1:3] == (90, 100)
    assert iio.imread(out / "overlay.gif").shape[0] == 3
    truth = parse_csv((out / "truth.csv").read_text())
    assert list(truth) == list(JOINT_NAMES) and len(truth[JOINT_NAMES[0]]) == 3
    pose = parse_csv((out / "pose.csv").read_text())
    assert list(pose) == ["frame", "tx", "ty"] and len(pose["frame"]) == 3
    assert len(list(out.glob("frame_*.png"))) == 3
    assert read_frames(out / "frames.gif").shape == (3, 90, 100, 3)  # a video file as frames


def test_frames_source_tracks_a_folder_of_images(tiny_dir, tmp_path):
    # frames rendered once, then tracked as if they were real images
    assert main(["render", str(tiny_dir / "motion.csv"), "--out", str(tmp_path / "r"), "--png",
                 "--set", "sequence.render.width=120", "--set", "sequence.render.height=110",
                 "--set", "object.hand_length=80"]) == 0  # fmt: skip
    folder = tmp_path / "images"
    folder.mkdir()
    for p in sorted((tmp_path / "r").glob("frame_*.png")):
        p.rename(folder / p.name)
    truth = parse_csv((tmp_path / "r" / "truth.csv").read_text())
    pose = parse_csv((tmp_path / "r" / "pose.csv").read_text())
    out = tmp_path / "tracked"
    code = main([
        "run", str(tiny_dir / "tiny.yaml"), "--out", str(out), "--quiet", "--methods", "cond",
        "--set", "sequence.source=frames", "--set", f"sequence.path={folder}",
        "--set", f"sequence.initial_pose.translation=[{pose['tx'][0]}, {pose['ty'][0]}]",
        "--set", f"sequence.initial_pose.joint_angles={[float(truth[j][0]) for j in JOINT_NAMES]}",
        "--set", f"sequence.truth_path={tmp_path / 'r' / 'truth.csv'}",  # render's own truth
    ])  # fmt: skip
    assert code == 0
    frames = parse_csv((out / "cond" / "frames.csv").read_text())
    assert len(frames["frame"]) == 5
    assert np.all(np.isfinite(frames["joint_error_deg"]))  # from the truth CSV
    assert np.all(np.isnan(frames["tip_error_px"]))  # the true translation is unknown
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sequence"]["source"] == "frames"


def test_frames_and_trajectory_errors(tmp_path):
    with pytest.raises(SequenceError, match="no images"):
        read_frames(tmp_path)
    with pytest.raises(SequenceError, match="no such folder"):
        read_frames(tmp_path / "missing")
    bad = tmp_path / "bad.csv"
    write_trajectory(bad)
    bad.write_text(bad.read_text().replace("\n0.000,", "\nabc,", 1))
    with pytest.raises(SequenceError, match=r"line 2, column 'thumb_cmc_rot': 'abc'"):
        read_trajectory(bad, JOINT_NAMES)
    # column order in the file does not matter
    reordered = write_trajectory(tmp_path / "r.csv", columns=JOINT_NAMES[::-1])
    straight = write_trajectory(tmp_path / "s.csv")
    np.testing.assert_array_equal(
        read_trajectory(reordered, JOINT_NAMES)[:, ::-1], read_trajectory(straight, JOINT_NAMES)
    )


def test_drift_is_bounded_seeded_and_starts_at_start():
    a = drift_path(500, (100.0, 80.0), drift_px=2.0, max_offset_px=10.0, seed=3)
    b = drift_path(500, (100.0, 80.0), drift_px=2.0, max_offset_px=10.0, seed=3)
    np.testing.assert_array_equal(a, b)
    assert np.all(a[0] == [100.0, 80.0])
    assert np.hypot(*(a - [100.0, 80.0]).T).max() <= 10.0 + 1e-9
    assert np.ptp(a, axis=0).min() > 5.0  # it does move
    assert not np.array_equal(a, drift_path(500, (100.0, 80.0), 2.0, 10.0, seed=4))


def test_learn_without_data_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("HANDSMC_SHARED_DATA", raising=False)
    code = main(["learn", "--out", str(tmp_path / "m.json")])
    assert code == 2
    assert "HANDSMC_SHARED_DATA" in capsys.readouterr().err


def test_export_trajectories_writes_test_subject_csvs(shared_data, tmp_path):
    out = tmp_path / "traj"
    assert main(["export-trajectories", "--data", str(shared_data), "--out", str(out)]) == 0
    csvs = sorted(out.glob("s*.csv"))
    assert csvs and all(p.name.startswith(("s6_", "s7_")) for p in csvs)
    angles = read_trajectory(csvs[0], JOINT_NAMES)
    assert angles.shape[1] == 20 and angles.shape[0] > 30
