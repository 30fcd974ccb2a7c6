"""The library calls behind ``handsmc learn`` and ``handsmc render`` (no re-implementation)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import imageio.v3 as iio
import numpy as np

from experiments.animation import overlay_frames, write_gif
from experiments.errors import ConfigError
from experiments.io import atomic_path, atomic_write_text, format_csv
from experiments.loading import config_from_dict
from experiments.scene import build_scene

__all__ = ["learn_model", "render_trajectory"]


def learn_model(
    data: str | Path | None,
    out: str | Path,
    *,
    variance: float | None = None,
    n_components: int | None = None,
    n_bases: int | None = None,
    basis_method: str | None = None,
    graph: str | None = None,
    seed: int | None = None,
) -> Any:
    """Learn the natural-motion model from the glove recordings and save it to ``out``.

    With no option given this is :func:`hand.motion.natural_motion.rebuild_default`, which
    reproduces the shipped model file exactly; any option re-learns from the training subjects
    with the shipped settings changed accordingly (:func:`hand.motion.natural_motion.learn`).

    Parameters
    ----------
    data
        The ``real_glove`` folder (``None``: the environment variable ``HANDSMC_SHARED_DATA``).
    out
        Model file to write (JSON, reloads with ``NaturalMotionModel.load``).
    variance, n_components, n_bases, basis_method, graph, seed
        Overrides of the shipped settings.

    Returns
    -------
    hand.NaturalMotionModel
    """
    from hand.motion import natural_motion as mm

    Path(out).parent.mkdir(parents=True, exist_ok=True)
    options = {
        "variance": variance,
        "n_components": n_components,
        "n_bases": n_bases,
        "basis_method": basis_method,
        "graph": graph,
        "seed": seed,
    }
    if all(v is None for v in options.values()):
        return mm.rebuild_default(data, out)
    from hand.motion.glove import load_r2g

    s = dict(mm.DEFAULT_SETTINGS)
    trajectories, report = load_r2g(
        data, tuple(s["subjects"]), rate_hz=s["rate_hz"], limits=s["limits"]
    )
    settings = {**s, **{k: v for k, v in options.items() if v is not None}}
    model = mm.learn(
        trajectories,
        rng=np.random.default_rng(settings["seed"]),
        n_components=settings.get("n_components"),
        variance=settings["variance"],
        n_bases=settings["n_bases"],
        basis_method=settings["basis_method"],
        graph=settings["graph"],
        min_count=settings["min_count"],
        n_init=settings["n_init"],
        info={"settings": settings, "cleaning": report.model_dump()},
    )
    model.save(out)
    return model


def _trajectory_path(trajectory: str | Path) -> str:
    """``package://`` paths pass through (the loader expands them); others become absolute."""
    text = str(trajectory)
    return text if text.startswith("package://") else str(Path(text).resolve())


def render_trajectory(
    trajectory: str | Path,
    out: str | Path,
    overrides: Sequence[str] = (),
    png: bool = False,
) -> list[Path]:
    """Render a trajectory CSV to frames, exactly as an experiment would see them.

    Writes ``frames.gif`` (the synthetic frames), ``overlay.gif`` (the true model drawn over
    them, front faces green, back faces red), ``truth.csv`` (the true joint angles per frame:
    a plain trajectory, usable as ``sequence.truth_path``), ``pose.csv`` (frame and the
    drifting translation ``tx, ty``) and, with ``png``, every frame as a PNG
    (``frame_0000.png``, ``frame_0001.png``, ...).

    Parameters
    ----------
    trajectory
        CSV with a header of the object's joint names (degrees).
    out
        Output folder.
    overrides
        ``"key=value"`` settings of the sequence/object (``sequence.render.clutter=1``,
        ``sequence.n_frames=50``, ``object.hand_length=140``, ...).
    png
        Also write one PNG per frame.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    base = {
        "name": "render",
        "sequence": {"source": "trajectory", "path": _trajectory_path(trajectory)},
        "methods": [
            {"name": "none", "state_space": "joint", "prior": "gaussian_ax",
             "likelihood": "edge", "n_particles": 1}
        ],
    }  # fmt: skip
    bad = [o for o in overrides if not o.split("=", 1)[0].startswith(("sequence.", "object."))]
    if bad:
        raise ConfigError(f"render --set accepts sequence.* and object.* keys only, got {bad}")
    cfg = config_from_dict(base, "handsmc render", overrides)
    scene = build_scene(cfg)
    model, seq = scene.model, scene.sequence
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = [write_gif(out / "frames.gif", list(seq.images))]
    over = overlay_frames(model, seq.images, seq.truth_angles, seq.truth_pose)
    written.append(write_gif(out / "overlay.gif", over))
    # truth.csv is a plain trajectory (usable as sequence.truth_path of a frames run);
    # the drifting global pose goes to its own file so neither loses data
    cols: dict[str, Any] = {n: seq.truth_angles[:, i] for i, n in enumerate(model.joint_names)}
    written.append(atomic_write_text(out / "truth.csv", format_csv(cols)))
    tx, ty = seq.truth_pose[:, 0], seq.truth_pose[:, 1]
    pose = {"frame": np.arange(seq.n_frames), "tx": tx, "ty": ty}
    written.append(atomic_write_text(out / "pose.csv", format_csv(pose)))
    if png:
        for t, im in enumerate(seq.images):
            p = out / f"frame_{t:04d}.png"
            with atomic_path(p) as tmp:
                iio.imwrite(tmp, im, extension=".png")
            written.append(p)
    return written
