"""Short real test-subject trajectories shipped with the package.

A few excerpts (300 frames, 10 s at 30 Hz) of the test subjects (6 and 7) of the West & Hogan
CyberGlove recordings, cleaned like the training data: ground-truth motion for examples,
tests and the demo. Provenance and citation: ``hand/data/README.md``.

Examples
--------
>>> from hand import DEMO_FIXTURE, list_fixture_trajectories, load_fixture_trajectory
>>> DEMO_FIXTURE in list_fixture_trajectories()
True
>>> load_fixture_trajectory(DEMO_FIXTURE).angles.shape
(300, 20)
"""

from __future__ import annotations

import importlib.resources
from collections.abc import Sequence
from pathlib import Path

from hand.motion.trajectory import JointTrajectory, load_csv_trajectory, write_trajectory_csv

__all__ = [
    "FIXTURE_RATE_HZ",
    "FIXTURE_FRAMES",
    "FIXTURE_TRIALS",
    "DEMO_FIXTURE",
    "list_fixture_trajectories",
    "load_fixture_trajectory",
    "write_fixture_trajectories",
]

#: Frame rate of the shipped trajectory excerpts.
FIXTURE_RATE_HZ = 30.0
#: Number of frames of each shipped excerpt.
FIXTURE_FRAMES = 300
#: (subject, object, repetition) of the shipped excerpts (test subjects only).
FIXTURE_TRIALS: tuple[tuple[int, str, int], ...] = (
    (6, "scissors", 1),
    (6, "harness_tied", 1),
    (7, "zip_tie", 1),
    (7, "screwdriver", 2),
)
#: Name of the excerpt the demo tracks.
DEMO_FIXTURE = "s6_harness_tied_t1"
_SUBDIR = "trajectories"


def _fixture_dir():  # importlib.resources Traversable
    return importlib.resources.files("hand") / "data" / _SUBDIR


def list_fixture_trajectories() -> tuple[str, ...]:
    """Names of the shipped trajectories (sorted), e.g. ``"s6_scissors_t1"``."""
    return tuple(sorted(p.name[:-4] for p in _fixture_dir().iterdir() if p.name.endswith(".csv")))


def load_fixture_trajectory(name: str) -> JointTrajectory:
    """Load a shipped trajectory by name.

    Parameters
    ----------
    name
        One of :func:`list_fixture_trajectories`.

    Returns
    -------
    JointTrajectory
        ``(300, 20)`` degrees at 30 Hz, with subject, object and repetition filled in.
    """
    names = list_fixture_trajectories()
    if name not in names:
        raise KeyError(f"unknown fixture trajectory {name!r}; available: {', '.join(names)}")
    res = _fixture_dir() / f"{name}.csv"
    with importlib.resources.as_file(res) as path:
        traj = load_csv_trajectory(path, rate_hz=FIXTURE_RATE_HZ)
    subject, rest = name[1:].split("_", 1)
    obj, trial = rest.rsplit("_t", 1)
    return JointTrajectory(
        angles=traj.angles,
        rate_hz=FIXTURE_RATE_HZ,
        subject=int(subject),
        obj=obj,
        trial=int(trial),
        source=f"hand/data/{_SUBDIR}/{name}.csv",
    )


def write_fixture_trajectories(
    shared_dir: str | Path | None,
    out_dir: str | Path,
    trials: Sequence[tuple[int, str, int]] = FIXTURE_TRIALS,
    n_frames: int = FIXTURE_FRAMES,
) -> list[Path]:
    """Re-create the shipped excerpts from the shared recordings.

    Parameters
    ----------
    shared_dir
        The ``real_glove`` folder (see :func:`hand.motion.glove.resolve_glove_dir`).
    out_dir
        Output folder (``hand/data/trajectories`` to refresh the package's copies).
    trials
        ``(subject, object, repetition)`` to excerpt.
    n_frames
        Frames kept from the start of each repetition.

    Returns
    -------
    list of pathlib.Path
    """
    from hand.motion.glove import load_r2g  # local: only needed to rebuild

    subjects = sorted({s for s, _, _ in trials})
    trajectories, _ = load_r2g(shared_dir, subjects, rate_hz=FIXTURE_RATE_HZ, limits="clip")
    by_key = {(t.subject, t.obj, t.trial): t for t in trajectories}
    paths = []
    for key in trials:
        if key not in by_key:
            raise KeyError(f"trials: no repetition {key} in the recordings")
        t = by_key[key]
        if t.n_frames < n_frames:
            raise ValueError(f"trials: {t.name} has {t.n_frames} < {n_frames} frames")
        paths.append(write_trajectory_csv(Path(out_dir) / f"{t.name}.csv", t.angles[:n_frames]))
    return paths
