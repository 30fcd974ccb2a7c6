"""Overlay animations: the estimate drawn over the truth on the frames themselves.

``handsmc run`` writes one GIF for the best and one for the worst method (the first and the
last of :data:`experiments.report.RANKING`: mean fingertip error over all frames), from the
first seed that ran. On each frame the ground truth, when it is known, is a translucent blue
fill and the estimate an outline over it (front faces green, back faces red, as in the
paper), so a drift off the hand shows at a glance. Every frame is shown, or an even
subsample (every k-th frame) when the sequence is longer than ``output.animation_frames``,
at 30 / k frames per second (real time for 30 Hz recordings, at least 8), under a caption
naming the method, the seed, the frame and its fingertip error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from skimage import draw

from experiments.config import ExperimentConfig
from experiments.io import atomic_path
from experiments.records import RunOutcome, RunRecord
from experiments.scene import Scene
from hand.model.overlay import BACK_COLOUR, FRONT_COLOUR, draw_projection, save_gif

__all__ = [
    "overlay_frames",
    "comparison_frames",
    "write_gif",
    "write_overlay_gifs",
    "frame_indices",
    "animation_fps",
    "TRUTH_COLOUR",
    "RECORDING_RATE_HZ",
]

#: Fill of the ground truth in the overlay animations (RGB).
TRUTH_COLOUR: tuple[int, int, int] = (40, 110, 255)
#: The frame rate assumed for a sequence when choosing the animation's rate.
RECORDING_RATE_HZ: float = 30.0


def frame_indices(n_frames: int, max_frames: int) -> np.ndarray:
    """Every frame, or every k-th (k the smallest step giving at most ``max_frames``).

    Examples
    --------
    >>> frame_indices(5, 10).tolist()
    [0, 1, 2, 3, 4]
    >>> frame_indices(10, 4).tolist()
    [0, 3, 6, 9]
    """
    step = max(1, math.ceil(n_frames / max(1, max_frames)))
    return np.arange(0, n_frames, step)


def animation_fps(step: int, fps: float | None = None) -> float:
    """``fps`` if given, else real time for a 30 Hz recording shown every ``step`` frames.

    At least 8 frames per second, so a strongly subsampled sequence does not crawl.
    """
    if fps is not None:
        return float(fps)
    return max(8.0, RECORDING_RATE_HZ / max(1, int(step)))


def overlay_frames(
    model: Any, images: np.ndarray, joint_angles: np.ndarray, poses: np.ndarray
) -> list[np.ndarray]:
    """``images[t]`` with the model at ``joint_angles[t]``, ``poses[t]`` drawn over it."""
    images = np.asarray(images)
    proj = model.project(np.asarray(joint_angles, dtype=float), np.asarray(poses, dtype=float))
    shape = tuple(images.shape[1:3])
    return [
        draw_projection(images[t], proj, t, image_shape=shape, draw_joints=False)
        for t in range(images.shape[0])
    ]


def _outline(out: np.ndarray, proj: Any, t: int, width: int = 2) -> None:
    """Draw the patches' outlines of pose ``t`` (front green, back red) into ``out``."""
    shape = out.shape[:2]
    for link in np.argsort(proj.depth[t], kind="stable"):
        q = proj.quads[t, link]
        col = np.array(FRONT_COLOUR if proj.front[t, link] else BACK_COLOUR, dtype=float)
        for a, b in ((0, 1), (1, 2), (2, 3), (3, 0)):
            for d in range(width):
                rr, cc, val = draw.line_aa(
                    int(round(q[a, 1])) + d, int(round(q[a, 0])),
                    int(round(q[b, 1])) + d, int(round(q[b, 0])),
                )  # fmt: skip
                ok = (rr >= 0) & (rr < shape[0]) & (cc >= 0) & (cc < shape[1])
                rr, cc, val = rr[ok], cc[ok], val[ok, None]
                out[rr, cc] = (1 - val) * out[rr, cc] + val * col


def _fill(out: np.ndarray, proj: Any, t: int, alpha: float = 0.45) -> None:
    """Fill the patches of pose ``t`` with :data:`TRUTH_COLOUR` into ``out``."""
    col = np.array(TRUTH_COLOUR, dtype=float)
    mask = np.zeros(out.shape[:2], dtype=bool)
    for link in range(proj.quads.shape[1]):
        q = proj.quads[t, link]
        rr, cc = draw.polygon(q[:, 1], q[:, 0], shape=out.shape[:2])
        mask[rr, cc] = True
    out[mask] = (1 - alpha) * out[mask] + alpha * col


def comparison_frames(
    model: Any,
    images: np.ndarray,
    est_angles: np.ndarray,
    est_poses: np.ndarray,
    truth_angles: np.ndarray | None = None,
    truth_poses: np.ndarray | None = None,
) -> list[np.ndarray]:
    """Frames with the truth filled (when given) and the estimate outlined over it."""
    images = np.asarray(images)
    est = model.project(np.asarray(est_angles, dtype=float), np.asarray(est_poses, dtype=float))
    truth = None
    if truth_angles is not None and truth_poses is not None:
        truth = model.project(
            np.asarray(truth_angles, dtype=float), np.asarray(truth_poses, dtype=float)
        )
    frames = []
    for t in range(images.shape[0]):
        out = np.asarray(images[t], dtype=float).copy()
        if truth is not None:
            _fill(out, truth, t)
        _outline(out, est, t)
        frames.append(np.clip(np.round(out), 0, 255).astype(np.uint8))
    return frames


def write_gif(path: str | Path, frames: Sequence[np.ndarray], fps: float = 10.0) -> Path:
    """Write ``frames`` as a looping GIF, atomically; returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp:  # the temporary file keeps the .gif suffix
        save_gif(tmp, np.stack(frames), fps=fps)
    return path


def _font(size: int) -> Any:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        return ImageFont.load_default()


def _label(frame: np.ndarray, lines: Sequence[str], size: int = 12) -> np.ndarray:
    """A dark banner with one or more lines of text above the frame."""
    w = frame.shape[1]
    step = size + 4
    banner = Image.new("RGB", (w, step * len(lines) + 4), (24, 24, 24))
    draw = ImageDraw.Draw(banner)
    font = _font(size)
    for i, text in enumerate(lines):
        draw.text((4, 2 + i * step), text, fill=(255, 255, 255), font=font)
    return np.concatenate([np.asarray(banner), frame], axis=0)


def _dots(frame: np.ndarray, points: np.ndarray, radius: float = 2.5) -> np.ndarray:
    """``frame`` with a red dot at every finite ``(u, v)`` of ``points``."""
    out = np.array(frame, copy=True)
    for u, v in np.asarray(points, dtype=float):
        if np.isfinite(u) and np.isfinite(v):
            rr, cc = draw.disk((v, u), radius, shape=out.shape[:2])
            out[rr, cc, :3] = (255, 0, 0)
    return out


def write_overlay_gifs(
    out_dir: Path,
    scene: Scene,
    records: Sequence[RunOutcome],
    picks: Mapping[str, str],
    config: ExperimentConfig | None = None,
) -> list[Path]:
    """Write ``overlay_<kind>_<method>.gif`` for each ``{kind: method}`` in ``picks``.

    The first seed of each method: the truth filled and the estimate outlined over it on the
    same frame, over every frame or an even subsample (``config.output.animation_frames``
    at most), at :func:`animation_fps`.

    Parameters
    ----------
    out_dir
        Where the GIFs go.
    scene
        The experiment's scene (the model and the frames).
    records
        The runs' records (their ``frames``: the estimate and the fingertip error; runs
        without frames are left out).
    picks
        ``{kind: method}``, e.g. ``{"best": "manifold_is"}``.
    config
        The experiment (its ``output`` settings; default: the scene's config).
    """
    config = scene.config if config is None else config
    model = scene.model
    seq = scene.sequence
    idx = frame_indices(seq.n_frames, config.output.animation_frames)
    step = int(idx[1] - idx[0]) if idx.size > 1 else 1
    fps = animation_fps(step, config.output.animation_fps)
    images = seq.images[idx]
    has_truth = seq.truth_angles is not None and seq.truth_pose is not None
    truth_a = seq.truth_angles[idx] if has_truth else None
    truth_p = seq.truth_pose[idx] if has_truth else None
    truth_kp = None if has_truth or seq.truth_keypoints is None else seq.truth_keypoints[idx]
    legend = (
        "fill: truth, outline: estimate" if has_truth
        else "dots: true keypoints, outline: estimate" if truth_kp is not None
        else "outline: estimate (no truth)"
    )  # fmt: skip
    written = []
    for kind, method in picks.items():
        runs = sorted(
            (r for r in records if isinstance(r, RunRecord) and r.method == method
             and r.frames is not None),
            key=lambda r: r.seed,
        )  # fmt: skip
        if not runs:
            continue
        p = runs[0]
        run = p.frames
        frames = comparison_frames(
            model, images, np.asarray(run.estimate_angles)[idx],
            np.asarray(run.estimate_pose)[idx], truth_a, truth_p,
        )  # fmt: skip
        if truth_kp is not None:  # real frames: the keypoint truth as dots
            frames = [_dots(f, kp) for f, kp in zip(frames, truth_kp, strict=True)]
        tip = np.asarray(run.tip_error)[idx]
        labelled = []
        for i, t in enumerate(idx):
            err = f"tip error {tip[i]:.1f} px" if np.isfinite(tip[i]) else "no tip truth"
            labelled.append(_label(frames[i], [
                f"{kind}: {method} (seed {p.seed})",
                f"frame {t + 1}/{seq.n_frames}, {err}",
                legend,
            ], size=max(9, min(13, images.shape[2] // 25))))  # fmt: skip
        written.append(write_gif(out_dir / f"overlay_{kind}_{method}.gif", labelled, fps=fps))
    return written
