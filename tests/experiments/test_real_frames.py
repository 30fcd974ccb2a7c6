"""Real camera frames: the frames/ + keypoints_2d.csv layout, the keypoint start, the keypoint
metrics and files of a run, the shared real video and the optional MediaPipe detector."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from experiments.config import ExperimentConfig
from experiments.errors import ExperimentError, SequenceError
from experiments.experiment import _without_missing_detector, run_experiment
from experiments.io import parse_csv
from experiments.loading import config_from_dict
from experiments.metrics import jitter_px, keypoint_errors_px
from experiments.real_frames import frames_layout, read_keypoints_csv
from experiments.scene import build_scene
from experiments.sequences import load_sequence
from hand import (
    KEYPOINT_NAMES,
    ArticulatedModel,
    SyntheticRenderer,
    cardboard_hand,
    keypoint_columns,
    model_keypoints,
    named_pose,
)
from hand.model.detector import MISSING_DETECTOR, MediaPipeHands, detector_available
from hand.model.joints import JOINT_LIMITS, JOINT_NAMES
from hand.model.keypoints import TIP_KEYPOINTS
from hand.model.synthetic import clutter_background
from tests.shared_data import require_real_video

HL, HB = 100.0, 48.0  # the rendered left hand's length and breadth, pixels
T = 5
SHAPE = (160, 160)


def _left_hand_clip() -> tuple[np.ndarray, np.ndarray]:
    """``(T, H, W, 3)`` frames of a left hand (HL 100 px) and its ``(T, 21, 2)`` keypoints."""
    spec = cardboard_hand(HL, HB, handedness="left")
    s = np.linspace(0.0, 0.4, T)[:, None]
    angles = (1 - s) * named_pose("open") + s * named_pose("pinch")
    poses = np.array([[80.0 + 2 * t, 90.0 + t, 0.2, 1.0] for t in range(T)])
    rng = np.random.default_rng(0)
    background = clutter_background(SHAPE, rng, n_shapes=0)
    renderer = SyntheticRenderer(
        spec, SHAPE, rng=rng, background=background, noise_sigma=2.0, supersample=1
    )
    images = renderer.render_sequence(angles, poses, np.random.default_rng(1)).images
    return images, model_keypoints(ArticulatedModel(spec).project(angles, poses))


def _write_keypoints(path: Path, rows: list[tuple[dict[str, str], np.ndarray | None]]) -> Path:
    """A keypoints CSV: each row its leading cells (``frame``, maybe ``image``) and 21 points."""
    lead = list(rows[0][0])
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*lead, *keypoint_columns()])
        for cells, kp in rows:
            values = [""] * 42 if kp is None else [repr(float(v)) for v in np.ravel(kp)]
            w.writerow([*(cells[k] for k in lead), *values])
    return path


def _write_folder(root: Path, images: np.ndarray, names: list[str]) -> Path:
    (root / "frames").mkdir(parents=True)
    for name, im in zip(names, images, strict=True):
        iio.imwrite(root / "frames" / name, im)
    return root


@pytest.fixture(scope="module")
def clip():
    return _left_hand_clip()


@pytest.fixture(scope="module")
def clip_dir(tmp_path_factory, clip):
    """``<dir>/frames/00000.png..`` and ``<dir>/keypoints_2d.csv`` of frames 0, 1, 2, 4."""
    images, kp = clip
    root = _write_folder(
        tmp_path_factory.mktemp("clip"), images, [f"{t:05d}.png" for t in range(T)]
    )
    _write_keypoints(root / "keypoints_2d.csv",
                     [({"frame": str(t)}, kp[t]) for t in (0, 1, 2, 4)])  # fmt: skip
    return root


def _config(path: Path, **extra) -> dict:
    method = {
        "name": "edges",
        "state_space": "joint",
        "pose": "similarity",
        "prior": {"name": "gaussian_ax", "params": {"sigma_deg": 2.0, "sigma_translation_px": 2.0}},
        "likelihood": "edge_silhouette",
        "n_particles": 30,
    }
    data = {
        "name": "clip",
        "object": {"kind": "hand", "handedness": "auto"},
        "sequence": {
            "source": "frames",
            "path": str(path),
            "init": "keypoints",
            "observation": {"segmentation": "learned"},
        },
        "seeds": [0],
        "output": {"plots": False, "animation": False},
        "methods": [method],
    }
    for key, value in extra.items():
        data[key] = value
    return data


# -- 1. the folder layout and the keypoint truth ------------------------------------------


def test_frames_layout_and_truth_of_a_subset_of_frames(clip_dir, clip):
    layout = frames_layout(config_from_dict(_config(clip_dir)).sequence)
    assert layout.images == clip_dir / "frames"
    assert layout.keypoints == clip_dir / "keypoints_2d.csv"
    seq = load_sequence(config_from_dict(_config(clip_dir)))
    images, kp = clip
    assert seq.n_frames == T and seq.images.shape == (T, *SHAPE, 3)
    np.testing.assert_array_equal(seq.images, images)  # PNG is lossless
    assert seq.truth_keypoints.shape == (T, 21, 2)
    np.testing.assert_array_equal(seq.truth_keypoints[[0, 1, 2, 4]], kp[[0, 1, 2, 4]])
    assert np.isnan(seq.truth_keypoints[3]).all()  # no row for frame 3
    np.testing.assert_array_equal(seq.frame_numbers, np.arange(T))


def test_start_frame_and_stride_select_the_truth_too(clip_dir, clip):
    data = _config(clip_dir)
    data["sequence"].update(start_frame=1, stride=2)  # frames 1, 3
    data["object"]["handedness"] = "left"
    data["sequence"]["init"] = "pose"
    data["sequence"]["initial_pose"] = {"translation": [80, 90]}
    data["methods"][0]["pose"] = "translation"
    data["sequence"]["observation"] = {}
    seq = load_sequence(config_from_dict(data))
    np.testing.assert_array_equal(seq.frame_numbers, [1, 3])
    np.testing.assert_array_equal(seq.truth_keypoints[0], clip[1][1])
    assert np.isnan(seq.truth_keypoints[1]).all()


def test_rows_find_their_frame_by_file_number(tmp_path, clip):
    images, kp = clip
    names = [f"{t:05d}.png" for t in range(10, 10 + T)]  # files 00010.png .. 00014.png
    root = _write_folder(tmp_path, images, names)
    _write_keypoints(root / "keypoints_2d.csv",
                     [({"frame": str(f)}, kp[f - 10]) for f in (14, 10, 12)])  # fmt: skip
    seq = load_sequence(config_from_dict(_config(root)))
    np.testing.assert_array_equal(seq.truth_keypoints[[0, 2, 4]], kp[[0, 2, 4]])
    assert np.isnan(seq.truth_keypoints[[1, 3]]).all()
    # frame 1 is the second file by position, but no file is numbered 1
    path = _write_keypoints(tmp_path / "one.csv", [({"frame": "1"}, kp[1])])
    with pytest.raises(SequenceError, match=r"one\.csv line 2: frame 1 matches no image"):
        read_keypoints_csv(path, names)


def test_rows_find_their_frame_by_image_name_first(tmp_path, clip):
    kp = clip[1]
    names = ["b_10.png", "a_11.png", "c_12.png"]
    path = _write_keypoints(tmp_path / "kp.csv", [
        ({"frame": "0", "image": "frames/c_12.png"}, kp[0]),  # the frame column is ignored
        ({"frame": "0", "image": "b_10.png"}, kp[1]),
    ])  # fmt: skip
    out = read_keypoints_csv(path, names)
    np.testing.assert_array_equal(out[2], kp[0])
    np.testing.assert_array_equal(out[0], kp[1])
    assert np.isnan(out[1]).all()
    bad = _write_keypoints(tmp_path / "bad.csv", [({"frame": "0", "image": "zz.png"}, kp[0])])
    with pytest.raises(SequenceError, match=r"bad\.csv line 2: image 'zz\.png' matches no image"):
        read_keypoints_csv(bad, names)


def test_rows_find_their_frame_by_position_without_numbers(tmp_path, clip):
    kp = clip[1]
    names = ["left.png", "right.png", "up.png"]  # no numbers: the frame-th file by name
    path = _write_keypoints(tmp_path / "kp.csv", [({"frame": "2"}, kp[0]), ({"frame": "0"}, kp[1])])
    out = read_keypoints_csv(path, names)
    np.testing.assert_array_equal(out[2], kp[0])
    np.testing.assert_array_equal(out[0], kp[1])
    assert np.isnan(out[1]).all()
    # numbers that repeat (a_1, b_1) cannot identify frames: position again
    out = read_keypoints_csv(path, ["a_1.png", "b_1.png", "c_7.png"])
    np.testing.assert_array_equal(out[2], kp[0])
    far = _write_keypoints(tmp_path / "far.csv", [({"frame": "3"}, kp[0])])
    with pytest.raises(SequenceError, match=r"far\.csv line 2: frame 3 matches no image"):
        read_keypoints_csv(far, names)


def test_missing_points_are_nan(tmp_path, clip):
    kp = clip[1][0].copy()
    path = _write_keypoints(tmp_path / "kp.csv", [({"frame": "0"}, kp)])
    text = path.read_text().splitlines()
    cells = text[1].split(",")
    cells[1 + 2 * 4] = ""  # thumb_tip_u empty
    cells[2 + 2 * 7] = "nan"  # index_dip_v
    path.write_text("\n".join([text[0], ",".join(cells)]) + "\n")
    out = read_keypoints_csv(path, ["0.png"])
    assert np.isnan(out[0, 4, 0]) and out[0, 4, 1] == kp[4, 1]
    assert np.isnan(out[0, 7, 1]) and out[0, 7, 0] == kp[7, 0]
    assert np.isfinite(out).sum() == 42 - 2


def test_bad_keypoint_files_name_the_file_line_and_column(tmp_path, clip):
    kp = clip[1]
    names = [f"{t:05d}.png" for t in range(T)]
    good = _write_keypoints(tmp_path / "good.csv", [({"frame": "0"}, kp[0])])
    header, row = good.read_text().splitlines()

    no_col = tmp_path / "no_col.csv"
    no_col.write_text(header.replace(",ring_tip_v", "") + "\n" + row.rsplit(",", 1)[0] + "\n")
    with pytest.raises(SequenceError, match=r"no_col\.csv: missing columns ring_tip_v$"):
        read_keypoints_csv(no_col, names)
    no_frame = tmp_path / "no_frame.csv"
    no_frame.write_text(header.replace("frame,", "") + "\n" + row.split(",", 1)[1] + "\n")
    with pytest.raises(SequenceError, match=r"no_frame\.csv: missing columns frame$"):
        read_keypoints_csv(no_frame, names)

    word = tmp_path / "word.csv"
    cells = row.split(",")
    cells[1 + KEYPOINT_NAMES.index("middle_pip") * 2] = "abc"
    word.write_text(f"{header}\n{row}\n" + ",".join(["1", *cells[1:]]) + "\n")
    with pytest.raises(
        SequenceError, match=r"word\.csv line 3: column middle_pip_u = 'abc' is not a number"
    ):
        read_keypoints_csv(word, names)

    frame_word = tmp_path / "frame_word.csv"
    frame_word.write_text(f"{header}\n" + ",".join(["x1", *cells[1:]]) + "\n")
    with pytest.raises(
        SequenceError, match=r"frame_word\.csv line 2: frame 'x1' is not an integer"
    ):
        read_keypoints_csv(frame_word, names)

    far = _write_keypoints(tmp_path / "far.csv", [({"frame": "0"}, kp[0]), ({"frame": "9"}, kp[1])])
    with pytest.raises(SequenceError, match=r"far\.csv line 3: frame 9 matches no image"):
        read_keypoints_csv(far, names)

    twice = _write_keypoints(tmp_path / "twice.csv", [
        ({"frame": "1"}, kp[1]), ({"frame": "2"}, kp[2]), ({"frame": "1"}, kp[3]),
    ])  # fmt: skip
    with pytest.raises(
        SequenceError, match=r"twice\.csv line 4: frame 1 was already given on line 2"
    ):
        read_keypoints_csv(twice, names)

    empty = tmp_path / "empty.csv"
    empty.write_text(header + "\n")
    with pytest.raises(SequenceError, match=r"empty\.csv: no rows"):
        read_keypoints_csv(empty, names)


def test_a_bad_keypoints_file_fails_the_sequence(clip_dir, tmp_path):
    data = _config(clip_dir)
    data["sequence"]["keypoints_path"] = str(tmp_path / "absent.csv")
    with pytest.raises(SequenceError, match=r"keypoints_path .*absent\.csv: no such file"):
        load_sequence(config_from_dict(data))


# -- 2. init: keypoints ------------------------------------------------------------------


def test_init_keypoints_fits_a_left_hand(clip_dir, clip):
    scene = build_scene(config_from_dict(_config(clip_dir)))
    fit = scene.sequence.fit
    assert fit.handedness == "left"
    assert abs(fit.hand_length - HL) < 0.03 * HL
    assert abs(scene.hand_length - HL) < 0.03 * HL
    assert fit.rms_px < 2.0
    # the scene's model is the fitted hand (left, HL 100), not the configured one (right, 160)
    kp0 = clip[1][0]
    start = model_keypoints(scene.model.project(scene.sequence.initial_angles[None],
                                                scene.sequence.initial_pose[None]))[0]  # fmt: skip
    assert np.sqrt(np.mean(np.sum((start - kp0) ** 2, axis=1))) < 2.0
    np.testing.assert_allclose(scene.sequence.initial_pose, fit.pose)
    default = ArticulatedModel(cardboard_hand(160.0))
    other = model_keypoints(default.project(fit.joint_angles[None], fit.pose[None]))[0]
    assert np.sqrt(np.mean(np.sum((other - kp0) ** 2, axis=1))) > 10.0
    assert any("left hand, HL 100 px" in n for n in scene.sequence.notes)


def test_init_keypoints_needs_similarity_methods():
    data = _config(Path("/nonexistent"))
    data["methods"][0]["name"] = "shifty"
    data["methods"][0]["pose"] = "translation"
    with pytest.raises(Exception, match=r"(?s)shifty.*pose: similarity"):
        config_from_dict(data)
    with pytest.raises(ValueError, match=r"methods shifty need pose: similarity"):
        ExperimentConfig.model_validate(data)


def test_auto_handedness_needs_init_keypoints():
    data = _config(Path("/nonexistent"))
    data["sequence"]["init"] = "pose"
    data["sequence"]["initial_pose"] = {"translation": [80, 90]}
    with pytest.raises(ValueError, match=r"handedness 'auto' needs sequence.init: keypoints"):
        ExperimentConfig.model_validate(data)


def test_init_keypoints_without_first_frame_keypoints(tmp_path, clip):
    images, kp = clip
    root = _write_folder(tmp_path, images, [f"{t:05d}.png" for t in range(T)])
    _write_keypoints(root / "keypoints_2d.csv", [({"frame": "1"}, kp[1])])
    with pytest.raises(SequenceError, match="the first frame has no keypoints"):
        load_sequence(config_from_dict(_config(root)))


# -- 3. a whole run without a detector ------------------------------------------------------


def test_run_skips_keypoint_methods_and_scores_keypoints(clip_dir, tmp_path):
    data = _config(clip_dir)
    edges = data["methods"][0]
    data["methods"] = [
        edges,
        {**edges, "name": "driven", "proposal": {"name": "keypoint_driven"}},
        {**edges, "name": "fused", "likelihood": {"name": "edge_silhouette",
                                                    "params": {"keypoints": 1.0}}},
    ]  # fmt: skip
    out = tmp_path / "out"
    result = run_experiment(config_from_dict(data), out, progress=False)
    for name in ("driven", "fused"):
        note = (f"method {name} skipped: it uses detected keypoints, but the sequence has no "
                "sequence.detector")  # fmt: skip
        assert note in result.notes
        assert note in (out / "report.md").read_text()
        assert not (out / name).exists()
    assert list(result.summary["methods"]) == ["edges"]

    kp = parse_csv((out / "edges" / "keypoints_2d.csv").read_text())
    assert list(kp) == ["seed", "frame", *keypoint_columns()]
    assert [c for c in kp][2:4] == ["wrist_u", "wrist_v"] and list(kp)[-1] == "little_tip_v"
    np.testing.assert_array_equal(kp["seed"], np.zeros(T))
    np.testing.assert_array_equal(kp["frame"], np.arange(T))
    est = np.stack([np.stack([kp[f"{n}_u"], kp[f"{n}_v"]], axis=-1) for n in KEYPOINT_NAMES], 1)
    truth = load_sequence(config_from_dict(data)).truth_keypoints
    dist = np.linalg.norm(est - truth, axis=-1)  # (T, 21), NaN at frame 3
    tip_by_hand = dist[:, list(TIP_KEYPOINTS)].mean(axis=1)
    every_by_hand = dist.mean(axis=1)

    frames = parse_csv((out / "edges" / "frames.csv").read_text())
    assert "keypoint_error_px" in frames
    np.testing.assert_allclose(frames["keypoint_error_px"], every_by_hand, rtol=1e-9)
    np.testing.assert_allclose(frames["tip_error_px"], tip_by_hand, rtol=1e-9)
    assert np.isnan(frames["tip_error_px"][3]) and np.isnan(frames["keypoint_error_px"][3])
    seed0 = result.summary["methods"]["edges"]["per_seed"]["0"]
    assert seed0["mean_tip_error_px"] == pytest.approx(np.nanmean(tip_by_hand), rel=1e-9)
    assert seed0["mean_keypoint_error_px"] == pytest.approx(np.nanmean(every_by_hand), rel=1e-9)
    steps = np.linalg.norm(np.diff(est - truth, axis=0), axis=-1)
    assert seed0["keypoint_jitter_px"] == pytest.approx(np.nanmean(steps), rel=1e-9)
    assert seed0["mean_tip_error_px"] < 15.0  # a start at the truth, little motion


def test_resume_keeps_the_keypoints_of_the_runs_it_keeps(clip_dir, tmp_path):
    data = _config(clip_dir, seeds=[0, 1])
    data["methods"][0]["n_particles"] = 12
    config = config_from_dict(data)
    out = tmp_path / "out"
    run_experiment(config, out, progress=False)
    before = (out / "edges" / "keypoints_2d.csv").read_text()
    # seed 1 as if it had not finished (a failed run is not in summary.json's per_seed)
    summary = json.loads((out / "summary.json").read_text())
    del summary["methods"]["edges"]["per_seed"]["1"]
    (out / "summary.json").write_text(json.dumps(summary))
    result = run_experiment(config, out, progress=False, mode="resume")
    assert result.resumed == ["edges seed 0"]
    after = parse_csv((out / "edges" / "keypoints_2d.csv").read_text())
    np.testing.assert_array_equal(after["seed"], [0] * T + [1] * T)
    assert (out / "edges" / "keypoints_2d.csv").read_text() == before


def test_a_missing_detector_skips_with_the_install_hint(clip_dir, monkeypatch):
    import experiments.experiment as experiment_module
    import experiments.real_frames as real_frames_module

    monkeypatch.setattr(real_frames_module, "detector_available", lambda: False)
    monkeypatch.setattr(experiment_module, "detector_available", lambda: False)
    data = _config(clip_dir)
    data["sequence"]["detector"] = {"name": "mediapipe"}
    data["sequence"]["observation"] = {}
    edges = data["methods"][0]
    data["methods"] = [edges, {**edges, "name": "driven", "proposal": "keypoint_driven"}]
    config = config_from_dict(data)
    scene = build_scene(config)
    assert scene.sequence.detected_keypoints is None
    assert any(MISSING_DETECTOR in n for n in scene.sequence.notes)
    kept, notes = _without_missing_detector(config, scene)
    assert [m.name for m in kept.methods] == ["edges"]
    assert notes == [f"method driven skipped: it uses detected keypoints, but {MISSING_DETECTOR}"]
    only = config.model_copy(update={"methods": config.methods[1:]})
    with pytest.raises(ExperimentError, match="every method needs detected keypoints"):
        _without_missing_detector(only, scene)


# -- 4. the keypoint metrics ----------------------------------------------------------------


def test_keypoint_errors_against_hand_computed_values():
    truth = np.array([
        [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]],
        [[0.0, 0.0], [np.nan, np.nan], [5.0, 5.0]],
        [[np.nan, np.nan], [np.nan, np.nan], [np.nan, np.nan]],
        [[1.0, np.nan], [0.0, 0.0], [0.0, 0.0]],
    ])  # fmt: skip
    est = np.array([
        [[3.0, 4.0], [10.0, 1.0], [6.0, 18.0]],
        [[0.0, 2.0], [7.0, 7.0], [5.0, 5.0]],
        [[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]],
        [[1.0, 1.0], [0.0, 3.0], [4.0, 3.0]],
    ])  # fmt: skip
    every, tip = keypoint_errors_px(est, truth, (1, 2))
    np.testing.assert_allclose(every[[0, 1, 3]], [(5 + 1 + 10) / 3, (2 + 0) / 2, (3 + 5) / 2])
    np.testing.assert_allclose(tip[[0, 1, 3]], [(1 + 10) / 2, 0.0, 4.0])
    assert np.isnan(every[2]) and np.isnan(tip[2])
    # no tip given in a frame: its tip error is NaN, its keypoint error is not
    every, tip = keypoint_errors_px(est[1:2], truth[1:2], (1,))
    assert every[0] == 1.0 and np.isnan(tip[0])
    with pytest.raises(ValueError, match="equal shapes"):
        keypoint_errors_px(est, truth[:, :2], (0,))
    with pytest.raises(ValueError, match=r"\(T, K, 2\)"):
        keypoint_errors_px(est[0], truth[0], (0,))


def test_jitter_against_hand_computed_values():
    truth = np.zeros((4, 2, 2))
    est = np.zeros((4, 2, 2))
    est[1, 0] = [3.0, 4.0]  # point 0 errs by (3, 4) at frame 1 only
    est[:, 1] = [[0, 0], [1, 0], [1, 0], [1, 2]]
    # steps of point 0: 5, 5, 0; of point 1: 1, 0, 2
    assert jitter_px(est, truth) == pytest.approx((5 + 5 + 0 + 1 + 0 + 2) / 6)
    # a bias that does not move is no jitter
    assert jitter_px(est + 7.0, truth) == pytest.approx(jitter_px(est, truth))
    assert jitter_px(np.full((3, 2, 2), 9.0), np.zeros((3, 2, 2))) == 0.0
    gap = truth.copy()
    gap[2, 1] = np.nan  # point 1 at frame 2 unknown: its steps 1->2 and 2->3 drop out
    assert jitter_px(est, gap) == pytest.approx((5 + 5 + 0 + 1) / 4)
    assert jitter_px(est[:1], truth[:1]) is None
    assert jitter_px(est, np.full_like(truth, np.nan)) is None


# -- 5, 6. the shared real video and the detector --------------------------------------------


def _csv_truth(path: Path, n: int) -> np.ndarray:
    with (path / "keypoints_2d.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    by_frame = {int(r["frame"]): r for r in rows}
    return np.array([[[float(by_frame[t][f"{k}_u"]), float(by_frame[t][f"{k}_v"])]
                      for k in KEYPOINT_NAMES] for t in range(n)])  # fmt: skip


def test_shared_real_video_loads_and_fits():
    path = require_real_video()
    data = _config(path)
    data["sequence"].update(n_frames=3, observation={})
    seq = load_sequence(config_from_dict(data))
    assert seq.n_frames == 3 and seq.images.shape[0] == 3
    assert seq.truth_keypoints.shape == (3, 21, 2)
    np.testing.assert_array_equal(seq.truth_keypoints, _csv_truth(path, 3))
    assert seq.fit.rms_px < 6.0


@pytest.mark.skipif(not detector_available(), reason=MISSING_DETECTOR)
def test_mediapipe_finds_the_real_hand():
    path = require_real_video()
    frames = [iio.imread(path / "frames" / f"{t:05d}.jpg") for t in range(3)]
    detected = MediaPipeHands().detect(frames)
    assert detected.shape == (3, 21, 2)
    error = np.linalg.norm(detected - _csv_truth(path, 3), axis=-1)
    assert np.isfinite(error).all(), "MediaPipe found no hand in a frame"
    assert error.max() < 25.0, f"worst keypoint {error.max():.1f} px from the truth"


# -- the search start and the silhouette-driven proposal ------------------------------------


def test_init_search_finds_the_hand_without_keypoints(clip_dir, clip):
    data = _config(clip_dir)
    data["sequence"].update(init="search", observation={"segmentation": "skin"})
    data["object"] = {"kind": "hand", "hand_length": HL, "handedness": "auto"}
    scene = build_scene(config_from_dict(data))
    seq = scene.sequence
    start = model_keypoints(scene.model.project(seq.initial_angles[None],
                                                seq.initial_pose[None]))[0]  # fmt: skip
    tips = np.linalg.norm(start - clip[1][0], axis=1)[list(TIP_KEYPOINTS)].mean()
    # the place, side and orientation are found; the posture only roughly (a search over
    # the basis configurations, refined by the likelihood)
    assert tips < 0.2 * HL
    assert np.hypot(*(seq.initial_pose[:2] - [80.0, 90.0])) < 0.1 * HL
    assert abs(seq.initial_pose[2] - 0.2) < 0.15 and abs(np.log(seq.initial_pose[3])) < 0.2
    assert any("start found by search" in n and "left hand" in n for n in seq.notes)
    # the same seed finds the same start
    again = build_scene(config_from_dict(data)).sequence
    np.testing.assert_array_equal(again.initial_pose, seq.initial_pose)


def test_silhouette_driven_proposal_runs_in_a_config(clip_dir, tmp_path):
    data = _config(clip_dir)
    data["methods"][0]["proposal"] = {"name": "silhouette_driven", "params": {"fraction": 0.2}}
    result = run_experiment(config_from_dict(data), tmp_path / "out", progress=False)
    record = result.records[0]
    assert record.ok and record.summary.mean_tip_error_px < 0.1 * HL


def test_a_spreadsheet_bom_is_read(tmp_path, clip):
    names = [f"{t:05d}.png" for t in range(T)]
    path = _write_keypoints(tmp_path / "kp.csv", [({"frame": "0"}, clip[1][0])])
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    np.testing.assert_allclose(read_keypoints_csv(path, names)[0], clip[1][0])
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SequenceError, match=r"kp\.csv: cannot read"):
        read_keypoints_csv(path, names)


def test_image_driven_proposals_need_similarity_and_no_partitions():
    data = _config(Path("/nonexistent"))
    data["sequence"].update(init="pose", initial_pose={"translation": [80, 90]})
    data["object"] = {"kind": "hand"}
    method = data["methods"][0]
    method.update(name="recover", pose="translation",
                  proposal={"name": "silhouette_driven"})  # fmt: skip
    with pytest.raises(ValueError, match=r"recover.*need pose: similarity"):
        ExperimentConfig.model_validate(data)
    method.update(pose="similarity", update={"name": "partitioned",
                                             "params": {"partitions": "branches"}})  # fmt: skip
    with pytest.raises(ValueError, match=r"recover.*does not factorise"):
        ExperimentConfig.model_validate(data)


def test_weak_perspective_method_runs_and_writes_its_tilt(clip_dir, tmp_path):
    data = _config(clip_dir)
    method = data["methods"][0]
    method.update(name="tilted", pose="weak_perspective",
                  proposal={"name": "silhouette_driven", "params": {"fraction": 0.2}})  # fmt: skip
    method["prior"]["params"]["sigma_tilt_rad"] = 0.02
    result = run_experiment(config_from_dict(data), tmp_path / "out", progress=False)
    record = result.records[0]
    assert record.ok and record.summary.mean_tip_error_px < 0.1 * HL
    frames = parse_csv((tmp_path / "out" / "tilted" / "frames.csv").read_text())
    roll, pitch = (np.asarray(frames[c]) for c in ("est_roll", "est_pitch"))
    # the rendered clip faces the camera: the tilt stays near the start's zero, yet moves
    assert np.all(np.abs(roll) < 0.3) and np.all(np.abs(pitch) < 0.3)
    assert np.abs(roll).max() > 0 and np.abs(pitch).max() > 0


def test_joint_limits_keep_the_estimated_angles_anatomical(clip_dir, tmp_path):
    """A wide random walk leaves the joint limits; with ``joint_limits`` no estimate does."""
    data = _config(clip_dir)
    wide = {"name": "gaussian_ax", "params": {"sigma_deg": 8.0, "sigma_translation_px": 2.0}}
    free = {**data["methods"][0], "name": "free", "prior": wide, "n_particles": 200}
    limits = {"name": "edge_silhouette", "params": {"joint_limits": True}}
    held = {**free, "name": "held", "likelihood": limits}
    data["methods"] = [free, held]
    result = run_experiment(config_from_dict(data), tmp_path / "out", progress=False)
    assert all(r.ok for r in result.records), [getattr(r, "error", r) for r in result.records]
    lo, hi = (np.array([JOINT_LIMITS[j][k] for j in JOINT_NAMES]) for k in (0, 1))

    def outside(method: str) -> np.ndarray:
        frames = parse_csv((tmp_path / "out" / method / "frames.csv").read_text())
        angles = np.column_stack([np.asarray(frames[f"est_{j}"], float) for j in JOINT_NAMES])
        return (angles < lo - 1e-9) | (angles > hi + 1e-9)

    assert outside("free").any()
    assert not outside("held").any()


def test_object_distal_ratio_fixes_what_the_keypoint_start_would_fit(clip_dir):
    fitted = build_scene(config_from_dict(_config(clip_dir)))
    assert "distal segments" not in fitted.spec.description  # the rendered clip: the table
    data = _config(clip_dir)
    data["object"]["distal_ratio"] = 1.3
    fixed = build_scene(config_from_dict(data))
    assert "finger distal segments x 1.3" in fixed.spec.description
    assert any("distal segments x 1.3" in note for note in fixed.sequence.notes)
