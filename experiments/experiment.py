"""``handsmc run``: every method x seed of one experiment, and its output folder.

Layout of the output folder::

    DIR/config.yaml            the fully resolved config (``handsmc run DIR/config.yaml``
                               reproduces every frames.csv bit for bit)
    DIR/<method>/frames.csv    per-frame metrics and estimate, all seeds stacked
    DIR/<method>/trajectory_seed<S>.csv   the estimated joint angles (a trajectory CSV)
    DIR/<method>/keypoints_2d.csv   the estimate's 21 keypoints per seed and frame (the hand)
    DIR/<method>/error_seed<S>.txt   the traceback of a run that failed
    DIR/summary.json           per method: the metrics per seed and aggregated
    DIR/report.md              the table, the plots, the animations
    DIR/error_vs_frame.png, DIR/joint_error_vs_frame.png, DIR/ess_per_frame.png
    DIR/overlay_best_<method>.gif, DIR/overlay_worst_<method>.gif

The sequence is read before anything is written: a sequence that cannot be read fails once,
with the reader's message, and leaves no folder. A folder that already holds results is
refused unless ``mode`` is ``"overwrite"`` (the previous results are removed first, so stale
method folders or GIFs never mix with new ones) or ``"resume"`` (the runs already finished
with the same config are kept; the others run).
"""

from __future__ import annotations

import dataclasses
import fnmatch
import shutil
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from experiments.animation import write_overlay_gifs
from experiments.config import ExperimentConfig
from experiments.errors import ExperimentError
from experiments.io import atomic_write_text, format_csv, parse_csv, read_json
from experiments.loading import config_hash, dump_config, load_config
from experiments.real_frames import uses_keypoints
from experiments.records import RunFailure, RunFrames, RunOutcome, RunRecord, RunSummary
from experiments.report import method_summaries, ranked_methods, write_run_report
from experiments.scene import Scene, cached_scene
from experiments.sweep import expand_runs, run_specs
from hand.model.detector import MISSING_DETECTOR, detector_available
from hand.model.keypoints import model_keypoints

__all__ = [
    "ExperimentResult",
    "run_experiment",
    "default_out_dir",
    "stack_frames",
    "prepare_out_dir",
    "OUT_MODES",
]

#: What :func:`run_experiment` does with a folder that already holds results.
OUT_MODES: tuple[str, ...] = ("new", "overwrite", "resume")

# the files a run writes (and --overwrite removes): top level, and inside method folders
_TOP_FILES = ("config.yaml", "summary.json", "report.md", "*.png", "overlay_*.gif")
_METHOD_FILES = (
    "frames.csv",
    "keypoints_2d.csv",
    "trajectory_seed*.csv",
    "smoothed_trajectory_seed*.csv",
    "error_seed*.txt",
)
_MARKERS = ("config.yaml", "summary.json", "report.md")


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` produced.

    Attributes
    ----------
    out_dir
        The output folder.
    summary
        What ``summary.json`` holds.
    table
        The Markdown table of the methods.
    records
        Every run's record (method x seed, in the config's order), with its frames.
    wall_s
        Seconds of the whole experiment.
    notes
        The failed runs' errors, one line each.
    outcome
        The sentences of :func:`experiments.report.describe_outcomes`.
    resumed
        ``"<method> seed <S>"`` of the runs kept from an earlier run (``mode="resume"``).
    """

    out_dir: Path
    summary: dict[str, Any]
    table: str
    records: list[RunOutcome]
    wall_s: float
    notes: list[str] = field(default_factory=list)
    outcome: list[str] = field(default_factory=list)
    resumed: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[RunFailure]:
        """The runs that raised."""
        return [r for r in self.records if isinstance(r, RunFailure)]


def default_out_dir(config: ExperimentConfig) -> Path:
    """``config.output.dir``, else ``runs/<name>-<hash8>``."""
    if config.output.dir:
        return Path(config.output.dir)
    return Path("runs") / f"{config.name}-{config_hash(config)[:8]}"


def stack_frames(records: Sequence[RunRecord]) -> str:
    """The CSV text of several seeds' frames (one method), with a leading ``seed`` column.

    Raises
    ------
    ValueError
        When a record has no frames, or the records' columns differ.
    """
    runs = sorted(records, key=lambda r: r.seed)
    if not runs or any(r.frames is None for r in runs):
        raise ValueError("stack_frames needs at least one record, each with frames")
    per_run = [r.frames.frames_columns() for r in runs]  # type: ignore[union-attr]
    names = list(per_run[0])
    if any(list(cols) != names for cols in per_run):
        raise ValueError("stack_frames: the runs' frames have different columns")
    seeds = [
        np.full(len(cols["frame"]), r.seed, dtype=int)
        for r, cols in zip(runs, per_run, strict=True)
    ]
    columns = {"seed": np.concatenate(seeds)}
    columns.update({name: np.concatenate([cols[name] for cols in per_run]) for name in names})
    return format_csv(columns)


def _ours(name: str, patterns: Sequence[str]) -> bool:
    return any(fnmatch.fnmatch(name, pat) for pat in patterns)


def _remove_results(out: Path, methods: Sequence[str] = ()) -> None:
    """Remove what a run wrote in ``out`` (its files only; a user's other files stay)."""
    for f in out.iterdir():
        if f.is_file() and _ours(f.name, _TOP_FILES):
            f.unlink()
        elif f.is_dir() and (f.name in methods or (f / "frames.csv").is_file() or any(
                _ours(g.name, _METHOD_FILES) for g in f.iterdir())):  # fmt: skip
            for g in f.iterdir():
                if g.is_file() and _ours(g.name, _METHOD_FILES):
                    g.unlink()
            if not any(f.iterdir()):
                shutil.rmtree(f)


def prepare_out_dir(out: Path, config: ExperimentConfig, mode: str = "new") -> None:
    """Refuse, clear or accept an output folder that already holds results (see the module).

    Raises
    ------
    ExperimentError
        When ``out`` holds results and ``mode`` is ``"new"``, or when resuming a folder
        whose results come from another config (naming both hashes).
    """
    if mode not in OUT_MODES:
        raise ExperimentError(f"mode must be one of {', '.join(OUT_MODES)}, got {mode!r}")
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"--out {out}: exists and is not a folder")
    if not out.is_dir() or not any((out / m).exists() for m in _MARKERS):
        return
    if mode == "new":
        raise ExperimentError(
            f"--out {out} already holds results (config.yaml, report.md, ...); pass "
            "--overwrite to replace them, --resume to keep the runs already finished with "
            "the same config, or choose another --out"
        )
    if mode == "overwrite":
        _remove_results(out, [m.name for m in config.methods])
        return
    for gif in out.glob("overlay_*.gif"):  # the picks are redone from all runs
        gif.unlink()
    old = out / "config.yaml"
    try:
        old_hash = config_hash(load_config(old)) if old.is_file() else None
    except ExperimentError as err:
        raise ExperimentError(f"--resume {out}: cannot read {old} ({err})") from None
    if old_hash != config_hash(config):
        raise ExperimentError(
            f"--resume {out}: the folder holds results of another config (hash {old_hash}, "
            f"this one {config_hash(config)}); pass --overwrite to replace them or choose "
            "another --out"
        )


def _finished_records(
    out: Path, config: ExperimentConfig, scene: Scene | None = None
) -> dict[tuple[str, int], RunRecord]:
    """The runs a previous run of the same config left in ``out``, by (method, seed).

    Rebuilt from ``summary.json`` and ``<method>/frames.csv`` (which hold every number the
    report needs, written exactly, so the files written again are the same bytes); the
    hand's keypoints, which frames.csv does not hold, are recomputed from the estimate there
    with the scene's model.
    """
    try:
        summary = read_json(out / "summary.json")
    except (OSError, ValueError):
        return {}
    found: dict[tuple[str, int], RunRecord] = {}
    seq = summary.get("sequence") or {}
    for m in config.methods:
        entry = (summary.get("methods") or {}).get(m.name) or {}
        path = out / m.name / "frames.csv"
        if not entry.get("per_seed") or not path.is_file():
            continue
        try:
            cols = parse_csv(path.read_text(encoding="utf-8"))
        except ValueError:
            continue
        if "seed" not in cols:
            continue
        for key, summ in entry["per_seed"].items():
            seed = int(key)
            sel = cols["seed"] == seed
            if not sel.any():
                continue
            try:
                run_summary = RunSummary.from_dict(summ)
                frames = RunFrames.from_columns(
                    {k: v[sel] for k, v in cols.items()}, smoother=run_summary.smoother
                )
            except (KeyError, TypeError, ValueError):
                continue
            if scene is not None and config.object.kind == "hand":
                frames = dataclasses.replace(
                    frames,
                    keypoints=model_keypoints(
                        scene.model.project(frames.estimate_angles, frames.estimate_pose)
                    ),
                    frame_numbers=scene.sequence.frame_numbers,
                )
            found[(m.name, seed)] = RunRecord(
                method=m.name,
                seed=seed,
                state_space=entry.get("state_space"),
                weighting=entry.get("weighting"),
                n_particles=run_summary.n_particles,
                sequence=seq,
                summary=run_summary,
                frames=frames,
                log_evidence=frames.log_evidence,
            )
    return found


def _write_method_files(folder: Path, records: Sequence[RunOutcome]) -> None:
    """One method's files: frames.csv (all seeds), the trajectories, the errors."""
    ok = [r for r in records if isinstance(r, RunRecord) and r.frames is not None]
    if ok:
        atomic_write_text(folder / "frames.csv", stack_frames(ok))
    kp_runs: list[dict[str, np.ndarray]] = []
    for r in sorted(ok, key=lambda r: r.seed):
        frames = r.frames
        atomic_write_text(folder / f"trajectory_seed{r.seed}.csv",
                          format_csv(frames.trajectory_columns()))  # fmt: skip
        keypoints = frames.keypoints_columns(r.seed)
        if keypoints is not None:
            kp_runs.append(keypoints)
        smoothed = frames.smoothed_trajectory_columns()  # methods[i].smoother
        if smoothed is not None:
            atomic_write_text(folder / f"smoothed_trajectory_seed{r.seed}.csv",
                              format_csv(smoothed))  # fmt: skip
    if kp_runs:  # the estimate's 21 keypoints, all seeds stacked (hand.model.keypoints)
        stacked = {k: np.concatenate([cols[k] for cols in kp_runs]) for k in kp_runs[0]}
        atomic_write_text(folder / "keypoints_2d.csv", format_csv(stacked))
    for r in records:
        if isinstance(r, RunFailure):
            atomic_write_text(folder / f"error_seed{r.seed}.txt", r.traceback)


def _without_missing_detector(
    config: ExperimentConfig, scene: Scene
) -> tuple[ExperimentConfig, list[str]]:
    """The config without the methods that need a detector the sequence could not run."""
    if scene.sequence.detected_keypoints is not None:
        return config, []
    skip = [m.name for m in config.methods if uses_keypoints(m)]
    if not skip:
        return config, []
    why = (
        MISSING_DETECTOR
        if config.sequence.detector is not None and not detector_available()
        else "the sequence has no sequence.detector"
    )
    if len(skip) == len(config.methods):
        raise ExperimentError(f"every method needs detected keypoints, but {why}")
    kept = [m for m in config.methods if m.name not in skip]
    return config.model_copy(update={"methods": kept}), [
        f"method {name} skipped: it uses detected keypoints, but {why}" for name in skip
    ]


def run_experiment(
    config: ExperimentConfig,
    out_dir: str | Path | None = None,
    workers: int = 1,
    progress: bool = True,
    executor: str = "local",
    mode: str = "new",
) -> ExperimentResult:
    """Run all methods x seeds of ``config`` and write the output folder.

    Parameters
    ----------
    config
        A validated experiment (its ``grid`` is ignored here; see ``handsmc sweep``).
    out_dir
        Output folder (default :func:`default_out_dir`).
    workers
        Parallel runs (1: in this process, with a progress bar per method and seed).
    progress
        Show progress bars.
    executor
        ``"local"`` or ``"dask"`` (see :func:`experiments.sweep.run_specs`).
    mode
        ``"new"`` (refuse a folder that holds results), ``"overwrite"`` or ``"resume"``.

    Returns
    -------
    ExperimentResult

    Raises
    ------
    ExperimentError
        When the sequence cannot be read (nothing is written then), or the folder holds
        results and ``mode`` does not allow it.
    """
    t0 = time.perf_counter()
    config = config.model_copy(update={"grid": {}})
    out = Path(out_dir) if out_dir is not None else default_out_dir(config)
    prepare_out_dir(out, config, mode)
    # read the sequence once, before anything is written: a sequence that cannot be read
    # fails here, once, with the reader's message (the forked pool workers inherit it, and
    # the overlay animations need it in this process anyway)
    scene = cached_scene(config)
    resolved = config
    config, skipped = _without_missing_detector(config, scene)
    finished = _finished_records(out, config, scene) if mode == "resume" else {}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "config.yaml", dump_config(resolved))
    specs = expand_runs(config)
    todo = [s for s in specs if (s.method, s.seed) not in finished]
    fresh = run_specs(todo, executor=executor, workers=workers, progress=progress)
    by_run: dict[tuple[str, int], RunOutcome] = {**finished}
    by_run.update({(r.method, r.seed): r for r in fresh})
    records = [by_run[(s.method, s.seed)] for s in specs]
    for m in config.methods:
        _write_method_files(out / m.name, [r for r in records if r.method == m.name])
    notes = skipped + [f"{r.method} seed {r.seed} failed: {r.error}"
                       for r in records if isinstance(r, RunFailure)]  # fmt: skip
    info = {
        "experiment": config.name,
        "description": config.description,
        "config_hash": config_hash(config),
        "seeds": config.seeds,
    }
    overlays: dict[str, str] = {}
    seq = scene.sequence
    truth_legend = (
        "Fill: truth" if seq.truth_angles is not None and seq.truth_pose is not None
        else "Red dots: true keypoints" if seq.truth_keypoints is not None
        else "No truth"
    )  # fmt: skip
    if config.output.animation:
        methods = method_summaries(records)
        ranked = ranked_methods(methods)
        captions = {}
        if ranked:
            picks = {"best": ranked[0]}
            captions["best"] = "Best by the ranking (lowest mean fingertip error)"
            if len(ranked) > 1:
                picks["worst"] = ranked[-1]
                captions["worst"] = "Worst by the ranking (highest mean fingertip error)"
        else:  # no truth: nothing to rank, show the first methods' estimates
            ok = [m for m in methods if methods[m].get("aggregate")][:2]
            picks = {f"estimate-{i + 1}": m for i, m in enumerate(ok)}
            captions = {k: "Estimate (no ground truth to rank by)" for k in picks}
        for kind, gif in zip(picks, write_overlay_gifs(out, scene, records, picks, config),
                             strict=False):  # fmt: skip
            m = picks[kind]
            err = (methods[m]["aggregate"] or {}).get("mean_tip_error_px")
            extra = f", {err:.1f} px" if err is not None else ""
            overlays[gif.name] = (
                f"{captions[kind]}: `{m}`{extra}. {truth_legend}; outline: estimate "
                "(front faces green, back red)."
            )
    summary, table = write_run_report(
        out, records, info, plots=config.output.plots, notes=notes, overlays=overlays
    )
    return ExperimentResult(
        out, summary, table, records, time.perf_counter() - t0, notes,
        outcome=list(summary.get("outcome", [])),
        resumed=[f"{m} seed {s}" for m, s in finished],
    )  # fmt: skip
