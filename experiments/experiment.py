"""``handsmc run``: every method x seed of one experiment, and its output folder.

Layout of the output folder::

    DIR/config.yaml            the fully resolved config (``handsmc run DIR/config.yaml``
                               reproduces every frames.csv bit for bit)
    DIR/<method>/frames.csv    per-frame metrics and estimate, all seeds stacked
    DIR/<method>/trajectory_seed<S>.csv   the estimated joint angles (a trajectory CSV)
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
from experiments.report import method_summaries, ranked_methods, write_run_report
from experiments.scene import cached_scene
from experiments.sweep import expand_runs, run_specs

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
_METHOD_FILES = ("frames.csv", "trajectory_seed*.csv", "error_seed*.txt")
_MARKERS = ("config.yaml", "summary.json", "report.md")


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` produced."""

    out_dir: Path
    summary: dict[str, Any]
    table: str
    payloads: list[dict[str, Any]]
    wall_s: float
    notes: list[str] = field(default_factory=list)
    outcome: list[str] = field(default_factory=list)
    resumed: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Payloads of runs that raised."""
        return [p for p in self.payloads if p.get("status") != "ok"]


def default_out_dir(config: ExperimentConfig) -> Path:
    """``config.output.dir``, else ``runs/<name>-<hash8>``."""
    if config.output.dir:
        return Path(config.output.dir)
    return Path("runs") / f"{config.name}-{config_hash(config)[:8]}"


def stack_frames(payloads: Sequence[dict[str, Any]]) -> str:
    """One CSV of several seeds' frames.csv texts, with a leading ``seed`` column."""
    lines: list[str] = []
    for p in sorted(payloads, key=lambda p: p["seed"]):
        rows = p["frames_csv"].splitlines()
        if not lines:
            lines.append("seed," + rows[0])
        lines += [f"{p['seed']},{r}" for r in rows[1:]]
    return "\n".join(lines) + "\n"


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


def _finished_payloads(out: Path, config: ExperimentConfig) -> dict[tuple[str, int], dict]:
    """Payloads of the runs a previous run of the same config left in ``out``, by (method, seed).

    Rebuilt from ``summary.json`` and ``<method>/frames.csv`` (which hold every number the
    report needs, written exactly).
    """
    try:
        summary = read_json(out / "summary.json")
    except (OSError, ValueError):
        return {}
    found: dict[tuple[str, int], dict] = {}
    seq = summary.get("sequence") or {}
    for m in config.methods:
        entry = (summary.get("methods") or {}).get(m.name) or {}
        path = out / m.name / "frames.csv"
        if not entry.get("per_seed") or not path.is_file():
            continue
        text = path.read_text(encoding="utf-8")
        try:
            cols = parse_csv(text)
        except ValueError:
            continue
        header, *rows = text.splitlines()
        names = header.split(",")[1:]
        for key, summ in entry["per_seed"].items():
            seed = int(key)
            sel = cols["seed"] == seed
            if not sel.any():
                continue
            frames_csv = (
                ",".join(names)
                + "\n"
                + "".join(
                    r.split(",", 1)[1] + "\n" for r in rows if r.split(",", 1)[0] == str(seed)
                )
            )
            joints = [n[4:] for n in names if n.startswith("est_") and n[4:] not in
                      ("tx", "ty", "rotation", "scale")]  # fmt: skip
            poses = [n for n in ("tx", "ty", "rotation", "scale") if f"est_{n}" in cols]
            angles = np.stack([cols[f"est_{j}"][sel] for j in joints], axis=1)
            found[(m.name, seed)] = {
                "method": m.name, "seed": seed, "status": "ok", "point": {},
                "state_space": entry.get("state_space"), "weighting": entry.get("weighting"),
                "n_particles": summ.get("n_particles"), "sequence": seq, "summary": summ,
                "frames_csv": frames_csv,
                "trajectory_csv": format_csv({j: angles[:, i] for i, j in enumerate(joints)}),
                "arrays": {
                    "tip_error": cols["tip_error_px"][sel],
                    "joint_error": cols["joint_error_deg"][sel],
                    "ess_fraction": cols["ess_fraction"][sel],
                    "estimate_angles": angles,
                    "estimate_pose": np.stack([cols[f"est_{n}"][sel] for n in poses], axis=1),
                },
            }  # fmt: skip
    return found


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
    finished = _finished_payloads(out, config) if mode == "resume" else {}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "config.yaml", dump_config(config))
    specs = expand_runs(config)
    todo = [s for s in specs if (s.method, s.seed) not in finished]
    fresh = run_specs(todo, executor=executor, workers=workers, progress=progress)
    by_run = {**finished, **{(p["method"], p["seed"]): p for p in fresh}}
    payloads = [by_run[(s.method, s.seed)] for s in specs]
    for m in config.methods:
        ok = [p for p in payloads if p["method"] == m.name and p.get("status") == "ok"]
        if ok:
            atomic_write_text(out / m.name / "frames.csv", stack_frames(ok))
        for p in ok:
            atomic_write_text(out / m.name / f"trajectory_seed{p['seed']}.csv",
                              p["trajectory_csv"])  # fmt: skip
            if p.get("smoothed_trajectory_csv"):  # methods[i].smoother
                atomic_write_text(out / m.name / f"smoothed_trajectory_seed{p['seed']}.csv",
                                  p["smoothed_trajectory_csv"])  # fmt: skip
        for p in payloads:
            if p["method"] == m.name and p.get("status") != "ok":
                atomic_write_text(out / m.name / f"error_seed{p['seed']}.txt", p["traceback"])
    notes = [
        f"{p['method']} seed {p['seed']} failed: {p['error']}"
        for p in payloads
        if p.get("status") != "ok"
    ]
    info = {
        "experiment": config.name,
        "description": config.description,
        "config_hash": config_hash(config),
        "seeds": config.seeds,
    }
    overlays: dict[str, str] = {}
    if config.output.animation:
        methods = method_summaries(payloads)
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
        for kind, gif in zip(picks, write_overlay_gifs(out, scene, payloads, picks, config),
                             strict=False):  # fmt: skip
            m = picks[kind]
            err = (methods[m]["aggregate"] or {}).get("mean_tip_error_px")
            extra = f", {err:.1f} px" if err is not None else ""
            overlays[gif.name] = (
                f"{captions[kind]}: `{m}`{extra}. Fill: truth; outline: estimate "
                "(front faces green, back red)."
            )
    summary, table = write_run_report(
        out, payloads, info, plots=config.output.plots, notes=notes, overlays=overlays
    )
    return ExperimentResult(
        out, summary, table, payloads, time.perf_counter() - t0, notes,
        outcome=list(summary.get("outcome", [])),
        resumed=[f"{m} seed {s}" for m, s in finished],
    )  # fmt: skip
