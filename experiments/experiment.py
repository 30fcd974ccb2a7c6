"""``handsmc run``: every method x seed of one experiment, and its output folder.

Layout of the output folder::

    DIR/config.yaml            the fully resolved config (``handsmc run DIR/config.yaml``
                               reproduces every frames.csv bit for bit)
    DIR/<method>/frames.csv    per-frame metrics and estimate, all seeds stacked
    DIR/<method>/error_seed<S>.txt   the traceback of a run that failed
    DIR/summary.json           per method: the metrics per seed and aggregated
    DIR/report.md              the table, the plots, the animations
    DIR/error_vs_frame.png, DIR/joint_error_vs_frame.png, DIR/ess_per_frame.png
    DIR/overlay_best_<method>.gif, DIR/overlay_worst_<method>.gif
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from experiments.config import ExperimentConfig
from experiments.io import atomic_write_text
from experiments.loading import config_hash, dump_config
from experiments.report import method_summaries, rank_methods, write_run_report
from experiments.sweep import expand_runs, run_specs

__all__ = ["ExperimentResult", "run_experiment", "default_out_dir", "stack_frames"]


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` produced."""

    out_dir: Path
    summary: dict[str, Any]
    table: str
    payloads: list[dict[str, Any]]
    wall_s: float
    notes: list[str] = field(default_factory=list)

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


def run_experiment(
    config: ExperimentConfig,
    out_dir: str | Path | None = None,
    workers: int = 1,
    progress: bool = True,
    executor: str = "local",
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

    Returns
    -------
    ExperimentResult
    """
    t0 = time.perf_counter()
    config = config.model_copy(update={"grid": {}})
    out = Path(out_dir) if out_dir is not None else default_out_dir(config)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "config.yaml", dump_config(config))
    specs = expand_runs(config)
    if executor == "local" and workers > 1 and config.methods:
        # build the sequence once here: the forked pool workers inherit it (and the overlay
        # animations below need it in this process anyway)
        from experiments.runner import _cached_sequence

        _cached_sequence(config)
    payloads = run_specs(specs, executor=executor, workers=workers, progress=progress)
    for m in config.methods:
        ok = [p for p in payloads if p["method"] == m.name and p.get("status") == "ok"]
        if ok:
            atomic_write_text(out / m.name / "frames.csv", stack_frames(ok))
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
    if config.output.animation:
        methods = method_summaries(payloads)
        ranked = [m for m in rank_methods(methods) if methods[m]["aggregate"]]
        if ranked:
            from experiments.animation import write_overlay_gifs

            picks = {"best": ranked[0]}
            if len(ranked) > 1:
                picks["worst"] = ranked[-1]
            write_overlay_gifs(out, config, payloads, picks)
    summary, table = write_run_report(out, payloads, info, plots=config.output.plots, notes=notes)
    return ExperimentResult(out, summary, table, payloads, time.perf_counter() - t0, notes)
