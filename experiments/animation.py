"""Overlay animations: the tracked model drawn over the frames (front green, back red).

``handsmc run`` writes one GIF for the best and one for the worst method (ranked by tracked
fraction, then fingertip error), from the first seed that ran: the estimate drawn over the
frames, next to the ground truth when it is known.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.config import ExperimentConfig
from experiments.io import atomic_path

__all__ = ["overlay_frames", "write_gif", "write_overlay_gifs", "frame_indices"]


def frame_indices(n_frames: int, max_frames: int) -> np.ndarray:
    """At most ``max_frames`` evenly spaced frame indices of ``n_frames`` (first and last kept)."""
    if n_frames <= max_frames:
        return np.arange(n_frames)
    return np.unique(np.round(np.linspace(0, n_frames - 1, max_frames)).astype(int))


def overlay_frames(
    model: Any, images: np.ndarray, joint_angles: np.ndarray, poses: np.ndarray
) -> list[np.ndarray]:
    """``images[t]`` with the model at ``joint_angles[t]``, ``poses[t]`` drawn over it."""
    from hand.overlay import draw_projection

    images = np.asarray(images)
    proj = model.project(np.asarray(joint_angles, dtype=float), np.asarray(poses, dtype=float))
    shape = tuple(images.shape[1:3])
    return [
        draw_projection(images[t], proj, t, image_shape=shape, draw_joints=False)
        for t in range(images.shape[0])
    ]


def write_gif(path: str | Path, frames: Sequence[np.ndarray], fps: float = 10.0) -> Path:
    """Write ``frames`` as a looping GIF, atomically; returns the path."""
    from hand.overlay import save_gif

    path = Path(path)
    with atomic_path(path) as tmp:  # the temporary file keeps the .gif suffix
        save_gif(tmp, np.stack(frames), fps=fps)
    return path


def _label(frame: np.ndarray, text: str) -> np.ndarray:
    """A thin dark banner with ``text`` above the frame (Pillow's default bitmap font)."""
    from PIL import Image, ImageDraw

    h, w = frame.shape[:2]
    banner = Image.new("RGB", (w, 14), (32, 32, 32))
    ImageDraw.Draw(banner).text((3, 1), text, fill=(255, 255, 255))
    return np.concatenate([np.asarray(banner), frame], axis=0)


def write_overlay_gifs(
    out_dir: Path,
    config: ExperimentConfig,
    payloads: Sequence[Mapping[str, Any]],
    picks: Mapping[str, str],
) -> list[Path]:
    """Write ``overlay_<kind>_<method>.gif`` for each ``{kind: method}`` in ``picks``.

    The estimate (left) and, when known, the truth (right) over at most
    ``config.output.animation_frames`` frames of the first seed of each method.
    """
    from experiments.runner import _cached_sequence
    from experiments.sequences import build_object

    _, model, _ = build_object(config.object)
    seq = _cached_sequence(config)
    idx = frame_indices(seq.n_frames, config.output.animation_frames)
    images = seq.images[idx]
    truth = None
    if seq.truth_angles is not None and seq.truth_pose is not None:
        truth = overlay_frames(model, images, seq.truth_angles[idx], seq.truth_pose[idx])
    written = []
    for kind, method in picks.items():
        runs = sorted(
            (p for p in payloads if p["method"] == method and p.get("status") == "ok"),
            key=lambda p: p["seed"],
        )
        if not runs:
            continue
        p = runs[0]
        arr = p["arrays"]
        est = overlay_frames(
            model, images, np.asarray(arr["estimate_angles"])[idx],
            np.asarray(arr["estimate_pose"])[idx],
        )  # fmt: skip
        tip = np.asarray(arr["tip_error"])[idx]
        frames = []
        for i, t in enumerate(idx):
            pane = est[i] if truth is None else np.concatenate([est[i], truth[i]], axis=1)
            err = "" if not np.isfinite(tip[i]) else f" tip err {tip[i]:.1f}px"
            side = "" if truth is None else " | right: truth"
            frames.append(_label(pane, f"{kind}: {method} s{p['seed']} f{t}{err}{side}"))
        written.append(write_gif(out_dir / f"overlay_{kind}_{method}.gif", frames))
    return written
