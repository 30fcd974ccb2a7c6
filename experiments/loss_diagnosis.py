"""Why a run lost the hand: did the search miss the truth, or does the target prefer the loss?

A filter targets, frame by frame, the method's likelihood: the image terms (tempered) plus
the state potentials it carries (the natural prior, the joint limits). When a run is lost
(:func:`experiments.metrics.lost_at_frame`), compare that per-frame target at the truth
with the target at the run's estimate over the frames that define the loss:

* the truth scores higher: the target would have held the hand and the **search** did not
  find it (more or better-placed particles, moves or proposals can help);
* the estimate scores higher, although the image terms alone prefer the truth: the
  **prior** (the potentials) outweighs the image;
* the image terms prefer the estimate in the method's state space, but the *exact* truth
  (all joints, scored in the joint space) beats it on the image: the state space cannot
  **represent** the pose (its projection of the truth fits the image worse);
* the image terms prefer the estimate even over the exact truth: the **image** model
  itself prefers the wrong pose, and no search or prior tuning of this target can hold it.

In the configuration space the "truth" is the true pose projected orthogonally into the
space (:meth:`hand.tracking.state_space.StateSpace.from_render`). The transition density is
left out: the comparison is the per-frame target, so a loss in a fast burst that the
dynamics penalise reads as a search failure.

A potential that adapts to the track (``natural_prior_adapt``,
:class:`hand.tracking.adaptive_prior.SubjectAdaptivePrior`) is replayed on the run's
recorded estimates, so frame ``t`` is scored with the prior the filter used there.

Examples
--------
>>> import numpy as np
>>> verdict(target_gap=np.array([3.0]), image_gap=np.array([5.0]),
...         exact_image_gap=np.array([5.0]))
'search'
>>> verdict(np.array([-3.0]), np.array([-1.0]), np.array([4.0]))
'representation'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

import smc
from experiments.config import ExperimentConfig
from experiments.errors import ExperimentError
from experiments.io import parse_csv, read_json
from experiments.loading import load_config
from experiments.metrics import lost_at_frame
from experiments.records import RunFrames
from experiments.runner import build_likelihood
from experiments.scene import Scene, cached_scene, scene_key
from smc.interfaces import recenter_parts

__all__ = [
    "LossDiagnosis",
    "VERDICTS",
    "diagnose_folder",
    "diagnose_loss",
    "format_diagnoses",
    "verdict",
]

#: The verdicts, in the order :func:`verdict` tests them.
VERDICTS = ("search", "prior", "representation", "image")


@dataclass(frozen=True)
class LossDiagnosis:
    """The per-frame target at the truth against the estimate over a run's loss window.

    Gaps are *truth minus estimate*, in nats of the method's target (positive: the truth
    scores higher), one value per frame of ``frames``.

    Attributes
    ----------
    method, seed, sequence
        The run.
    lost_at
        The first frame of the loss.
    frames
        The frames compared (the loss window: ``lost_at`` and the next ``lost_run - 1``).
    target_gap
        The whole target (image terms and potentials).
    image_gap
        The image terms alone (tempered as the method tempers them).
    exact_image_gap
        The image terms at the exact truth (all joints, the joint space) minus the estimate's.
    verdict
        One of :data:`VERDICTS`, from the gaps' medians over the window.
    """

    method: str
    seed: int
    sequence: str
    lost_at: int
    frames: np.ndarray
    target_gap: np.ndarray
    image_gap: np.ndarray
    exact_image_gap: np.ndarray
    verdict: str

    @property
    def prior_gap(self) -> np.ndarray:
        """The potentials' share of :attr:`target_gap`."""
        return self.target_gap - self.image_gap

    def summary(self) -> dict[str, Any]:
        """JSON-ready: the run, the verdict and the gaps' medians over the window."""
        out = {k: v for k, v in asdict(self).items() if not isinstance(v, np.ndarray)}
        for name in ("target_gap", "image_gap", "prior_gap", "exact_image_gap"):
            out[f"median_{name}"] = float(np.median(getattr(self, name)))
        out["frames"] = [int(self.frames[0]), int(self.frames[-1])]
        return out


def verdict(target_gap: np.ndarray, image_gap: np.ndarray, exact_image_gap: np.ndarray) -> str:
    """The failure's kind from the gaps' medians (see the module docstring)."""
    if np.median(target_gap) > 0:
        return "search"
    if np.median(image_gap) > 0:
        return "prior"
    if np.median(exact_image_gap) > 0:
        return "representation"
    return "image"


def _potentials(likelihood: Any, states: np.ndarray) -> np.ndarray:
    """The state potentials a likelihood adds to its image terms (0 without)."""
    prior = getattr(likelihood, "prior", None)
    if prior is None:
        return np.zeros(len(states))
    return np.asarray(prior.log_density(states), dtype=float)


def _estimate_set(space: Any, angles: np.ndarray, pose: np.ndarray, t: int) -> Any:
    """Frame ``t``'s recorded estimate as a one-particle weighted set of ``space``'s states."""
    return smc.ParticleSet(space.from_render(angles[t : t + 1], pose[t : t + 1]), np.zeros(1))


def diagnose_loss(
    config: ExperimentConfig,
    method: str,
    seed: int,
    estimate_angles: np.ndarray,
    estimate_pose: np.ndarray,
    lost_at: int,
    scene: Scene | None = None,
) -> LossDiagnosis:
    """Compare the method's target at the truth and at a lost run's estimate.

    Parameters
    ----------
    config
        The experiment (its scene and the method named ``method``).
    method
        The method's name.
    seed
        The run's seed (reported only: the target does not depend on it).
    estimate_angles, estimate_pose
        The run's estimate, ``(T, J)`` degrees and ``(T, P)``, as ``frames.csv`` has them.
    lost_at
        The first frame of the loss.
    scene
        The experiment's scene (default: :func:`experiments.scene.cached_scene`).

    Raises
    ------
    ExperimentError
        The method is not in the config, its likelihood refuses its parameters, the sequence
        has no truth, or ``lost_at`` lies outside the estimate.
    """
    found = [m for m in config.methods if m.name == method]
    if not found:
        raise ExperimentError(f"diagnose: no method {method!r} in {config.name!r}")
    spec = found[0]
    scene = cached_scene(config) if scene is None else scene
    seq = scene.sequence
    if seq.truth_angles is None or seq.truth_pose is None:
        raise ExperimentError(f"diagnose: sequence {seq.name!r} has no true joint angles")
    angles = np.asarray(estimate_angles, dtype=float)
    pose = np.asarray(estimate_pose, dtype=float)
    if not 0 <= lost_at < len(angles):
        raise ExperimentError(f"diagnose: lost_at {lost_at} outside the {len(angles)} frames")
    frames = np.arange(lost_at, min(lost_at + config.metrics.lost_run, len(angles)))
    try:
        own, space = build_likelihood(scene, spec)
        exact, joint = (own, space) if space.kind == "joint" else build_likelihood(
            scene, spec.model_copy(update={"state_space": "joint"})
        )  # fmt: skip
    except (ValueError, TypeError, KeyError) as err:  # a plug-in refused its parameters
        raise ExperimentError(f"diagnose: method {method!r}: {err}") from None
    # a potential that adapts to the track (smc.interfaces.Recentred) sees the run's
    # estimates of the frames before, as it did in the filter
    followers = [(own, space)] if exact is own else [(own, space), (exact, joint)]
    gaps = np.empty((3, len(frames)))
    for t, obs in enumerate(seq.run_observations()):  # each frame with its own memo
        if t > frames[-1]:
            break
        for lik, sp in followers:
            recenter_parts([lik], None if t == 0 else _estimate_set(sp, angles, pose, t - 1))
        if t < frames[0]:
            continue
        both = np.stack([seq.truth_angles[t], angles[t]]), np.stack([seq.truth_pose[t], pose[t]])
        x = space.from_render(*both)
        total = np.asarray(own.log_likelihood(x, obs), dtype=float)
        image = total - _potentials(own, x)
        xj = joint.from_render(*both)
        image_j = np.asarray(exact.log_likelihood(xj, obs), dtype=float) - _potentials(exact, xj)
        gaps[:, t - frames[0]] = total[0] - total[1], image[0] - image[1], image_j[0] - image_j[1]
    return LossDiagnosis(
        method=method,
        seed=int(seed),
        sequence=seq.name,
        lost_at=int(lost_at),
        frames=frames,
        target_gap=gaps[0],
        image_gap=gaps[1],
        exact_image_gap=gaps[2],
        verdict=verdict(*gaps),
    )


def _recorded_threshold(path: Path) -> float | None:
    """The loss threshold (pixels) a run's ``result.json`` records, if it does."""
    if not path.is_file():
        return None
    try:
        value = read_json(path).get("sequence", {}).get("threshold_px")
    except (ValueError, AttributeError):  # malformed: the scene gives the threshold
        return None
    return float(value) if isinstance(value, (int, float)) else None


def _check_joints(path: Path, frames: RunFrames, joints: tuple[str, ...]) -> None:
    if frames.joint_names != joints:
        raise ExperimentError(
            f"diagnose: {path} estimates the joints {frames.joint_names[:3]}..., the "
            f"config's object has {joints[:3]}..."
        )


def _runs_of(path: Path) -> dict[int, RunFrames]:
    """The runs stacked in a ``frames.csv``, by seed (``-1``: a file without a seed column)."""
    columns = parse_csv(path.read_text())
    seeds = columns["seed"].astype(int) if "seed" in columns else None
    out = {}
    for seed in [-1] if seeds is None else dict.fromkeys(seeds.tolist()):
        rows = slice(None) if seeds is None else seeds == seed
        try:
            frames = RunFrames.from_columns({k: v[rows] for k, v in columns.items()})
        except KeyError as err:
            raise ExperimentError(f"diagnose: {path} lacks the column {err}") from None
        out[seed] = frames
    return out


def diagnose_folder(
    folder: str | Path,
    methods: Sequence[str] | None = None,
    overrides: Sequence[str | tuple[str, Any]] = (),
) -> list[LossDiagnosis]:
    """Diagnose every lost run in an output folder.

    A ``handsmc run`` folder (``config.yaml``, ``<method>/frames.csv`` with a ``seed``
    column), one run of a ``handsmc sweep`` (``runs/<key>/``: a one-method ``config.yaml``
    and its ``frames.csv``) or a whole sweep folder (its ``runs/``, in key order). A run is
    lost where its fingertip errors stay above the config's threshold
    (:func:`experiments.metrics.lost_at_frame`), as the report says.

    Parameters
    ----------
    folder
        The output folder.
    methods
        Only these methods (default: all in the config).
    overrides
        ``--set``-style overrides applied to each run's config before its target is
        scored, e.g. ``methods.*.likelihood.params.edge.exclusion=2``: would another model
        have preferred the truth over the estimates the runs actually made? The losses are
        still found from the recorded errors (and the recorded threshold where there is
        one).

    Raises
    ------
    ExperimentError
        A file is missing or lacks the estimate's columns, or a method is not in the config.
    """
    folder = Path(folder)
    runs = folder / "runs"
    if not (folder / "config.yaml").is_file() and runs.is_dir():  # a sweep folder
        found = {run: load_config(run / "config.yaml")
                 for run in sorted(p.parent for p in runs.glob("*/config.yaml"))}  # fmt: skip
        unknown = sorted(set(methods or ()) - {c.methods[0].name for c in found.values()})
        if unknown:
            raise ExperimentError(f"diagnose: no run of method {unknown[0]!r} in {runs}")
        todo = [run for run, c in found.items() if (run / "frames.csv").is_file()
                and (not methods or c.methods[0].name in methods)]  # fmt: skip
        # runs of one sequence in a row, so that each scene is rendered once
        per_run = {run: diagnose_folder(run, overrides=overrides)
                   for run in sorted(todo, key=lambda r: (scene_key(found[r]), r))}  # fmt: skip
        return [d for run in todo for d in per_run[run]]  # in key order, as documented
    if not (folder / "config.yaml").is_file():
        raise ExperimentError(f"diagnose: {folder / 'config.yaml'} does not exist")
    config = load_config(folder / "config.yaml", overrides)
    names = [m.name for m in config.methods]
    unknown = [m for m in methods or () if m not in names]
    if unknown:
        raise ExperimentError(f"diagnose: no method {unknown[0]!r} in {folder / 'config.yaml'}")
    # the loss threshold as the run recorded it (a sweep run's result.json), so that runs
    # that were not lost need no scene; else from the scene
    threshold = _recorded_threshold(folder / "result.json")
    scene = None
    if threshold is None:
        scene = cached_scene(config)
        threshold = scene.sequence_info(config)["threshold_px"]
    out = []
    for name in methods or names:
        path = folder / name / "frames.csv"
        if not path.is_file() and len(names) == 1:
            path = folder / "frames.csv"
        if not path.is_file():
            raise ExperimentError(f"diagnose: {path} does not exist")
        for seed, run in _runs_of(path).items():
            lost = lost_at_frame(run.tip_error, threshold, config.metrics.lost_run)
            if lost is not None:
                scene = cached_scene(config) if scene is None else scene
                _check_joints(path, run, tuple(scene.joint_names))
                seed = config.seeds[0] if seed == -1 else seed
                out.append(diagnose_loss(
                    config, name, seed, run.estimate_angles, run.estimate_pose, lost, scene
                ))  # fmt: skip
    return out


def format_diagnoses(rows: Sequence[LossDiagnosis | Mapping[str, Any]]) -> str:
    """Markdown: one row per diagnosed run (a :class:`LossDiagnosis` or its
    :meth:`~LossDiagnosis.summary`), then the verdicts' counts."""
    lines = [
        "| method | sequence | seed | lost at | target | image terms | prior "
        "| image, exact truth | verdict |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    rows = [r.summary() if isinstance(r, LossDiagnosis) else r for r in rows]
    for d in rows:
        lines.append(
            f"| {d['method']} | {d['sequence']} | {d['seed']} | {d['lost_at']} | "
            f"{d['median_target_gap']:+.1f} | {d['median_image_gap']:+.1f} | "
            f"{d['median_prior_gap']:+.1f} | {d['median_exact_image_gap']:+.1f} | "
            f"{d['verdict']} |"
        )
    counts = ", ".join(f"{v} {sum(d['verdict'] == v for d in rows)}" for v in VERDICTS)
    return "\n".join(lines) + f"\n\nVerdicts: {counts}.\n"
