"""Frames in which no hand is found are reported as such (issue 13)."""

import imageio.v3 as iio
import numpy as np

from experiments.cli import main
from experiments.io import parse_csv
from experiments.sequences import NO_HAND_FRACTION, frames_without_hand
from hand.model.joints import JOINT_NAMES
from hand.model.observation import Observation


def _obs(n_on, shape=(100, 100)):
    sil = np.zeros(shape, dtype=bool)
    sil.flat[:n_on] = True
    return Observation(edges=np.zeros(shape, bool), silhouette=sil, image_shape=shape)


def test_frames_without_hand_by_silhouette_area():
    limit = int(NO_HAND_FRACTION * 100 * 100)
    obs = [_obs(500), _obs(0), _obs(limit - 1), _obs(limit)]
    assert frames_without_hand(obs, "skin") == [1, 2]
    assert frames_without_hand(obs, "none") == []  # edge-only tracking: empty by design


def test_a_run_reports_the_frames_with_no_hand(tiny_dir, tmp_path, capsys):
    assert main(["render", str(tiny_dir / "motion.csv"), "--out", str(tmp_path / "r"), "--png",
                 "--set", "sequence.render.width=120", "--set", "sequence.render.height=110",
                 "--set", "object.hand_length=80"]) == 0  # fmt: skip
    folder = tmp_path / "images"
    folder.mkdir()
    for i, p in enumerate(sorted((tmp_path / "r").glob("frame_*.png"))):
        image = iio.imread(p)
        if i in (1, 3):  # the hand leaves the view
            image = np.full_like(image, 128)
        iio.imwrite(folder / p.name, image)
    truth = parse_csv((tmp_path / "r" / "truth.csv").read_text())
    pose = parse_csv((tmp_path / "r" / "pose.csv").read_text())
    out = tmp_path / "tracked"
    code = main([
        "run", str(tiny_dir / "tiny.yaml"), "--out", str(out), "--quiet", "--methods", "cond",
        "--set", "sequence.source=frames", "--set", f"sequence.path={folder}",
        "--set", f"sequence.initial_pose.translation=[{pose['tx'][0]}, {pose['ty'][0]}]",
        "--set", f"sequence.initial_pose.joint_angles={[float(truth[j][0]) for j in JOINT_NAMES]}",
        "--set", "output.plots=false", "--set", "output.animation=false",
    ])  # fmt: skip
    assert code == 0
    report = (out / "report.md").read_text()
    assert "no hand found in 2 of 5 frames" in report and "frames 1, 3;" in report
