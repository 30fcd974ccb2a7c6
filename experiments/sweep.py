"""Sweeps: the product of methods x grid values x seeds, on a local pool or Dask.

A sweep expands into *runs*: one method, one seed, one grid point, each described by a fully
resolved single-run config and keyed by that config's hash (:func:`experiments.loading.
config_hash`). A run's result depends on its config alone (seeds are derived from it, never
from worker state), so the local and the Dask executors give bit-identical results.

Layout of a sweep folder::

    OUT/sweep.yaml                 the base config and the grid
    OUT/runs/<key>/config.yaml     the run's resolved config (reproduces it alone)
    OUT/runs/<key>/frames.csv      per-frame metrics and estimate
    OUT/runs/<key>/trajectory.csv  the estimated joint angles (a trajectory CSV)
    OUT/runs/<key>/result.json     written last: its presence marks the run finished
    OUT/runs/<key>/error.json      a failed run's error and traceback (retried on resume)
    OUT/results.csv, OUT/summary.json, OUT/report.md

A ``result.json`` that cannot be read (a sweep killed while a disk was full, a file
truncated by hand) is reported with a warning and its run is run again.

A run's bits depend on its config alone, not on the runs its worker process ran before it:
each run starts from empty observation caches (a likelihood may compute a value one way or
another depending on what is memoised there), and executes with the BLAS libraries limited
to one thread (:func:`single_blas_thread`; the Dask nanny starts its workers that way, and a
multi-threaded BLAS may sum in another order). So all executors give the same bits.

Grid keys are dotted config paths (``sequence.path``, ``methods.manifold_is.proposal.params.
sigma_s``) or the shorthands ``n_particles`` (every method), ``seed``/``seeds`` and
``method``/``methods`` (select methods).
"""

from __future__ import annotations

import contextlib
import itertools
import multiprocessing
import threading
import time
import traceback
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as futures_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from threadpoolctl import threadpool_limits
from tqdm.auto import tqdm

from experiments import runner
from experiments.config import ExperimentConfig
from experiments.errors import ConfigError
from experiments.io import atomic_write_text, format_csv, read_json, write_json
from experiments.loading import (
    _parse_value,
    config_from_dict,
    config_hash,
    dump_config,
    select_methods,
)
from experiments.records import RunFailure, RunOutcome, RunRecord, RunSummary
from experiments.registry import Registry
from experiments.report import write_sweep_report

__all__ = [
    "RunSpec",
    "SweepResult",
    "parse_grid",
    "expand_runs",
    "execute_run",
    "run_specs",
    "run_sweep",
    "load_finished",
    "write_run",
    "single_blas_thread",
    "EXECUTORS",
]

#: The executors :func:`run_specs` accepts.
EXECUTORS: tuple[str, ...] = ("local", "dask")

_SHORTHAND = {"n_particles": "methods.*.n_particles"}


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes
    ----------
    key
        Hash of the resolved single-run config (the resume key, and the run's folder name).
    method, seed
        The method's name and the seed.
    point
        The grid values of this run (``{}`` outside sweeps).
    config
        The resolved single-run config as a JSON-able mapping.
    """

    key: str
    method: str
    seed: int
    point: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)

    def label(self) -> str:
        """A short human label: ``method seed=S k=v ...``."""
        extra = " ".join(f"{k}={v}" for k, v in self.point.items())
        return f"{self.method} seed={self.seed}" + (f" {extra}" if extra else "")


@dataclass
class SweepResult:
    """What a sweep did: every run's record, and which were skipped as already finished.

    Attributes
    ----------
    out_dir
        The sweep folder.
    records
        Every run's record, in the order of :func:`expand_runs` (the runs finished earlier
        are read back from their ``result.json``: no ``frames``).
    skipped, ran
        The keys of the runs found finished, and of those run now.
    """

    out_dir: Path
    records: list[RunOutcome]
    skipped: list[str]
    ran: list[str]

    @property
    def failed(self) -> list[RunFailure]:
        """The runs that raised."""
        return [r for r in self.records if isinstance(r, RunFailure)]


def parse_grid(items: Iterable[str]) -> dict[str, list[Any]]:
    """``["key=v1,v2", ...]`` -> ``{key: [v1, v2]}`` (values parsed as YAML scalars).

    A value list in brackets is taken whole: ``seeds=[0,1],[2,3]`` is not supported, but
    ``sequence.render.start=[100,120]`` (one value) is.

    Raises
    ------
    ConfigError
        For an item without ``=`` or without values.
    """
    grid: dict[str, list[Any]] = {}
    for item in items:
        key, eq, raw = item.partition("=")
        key = key.strip()
        if not eq or not key or not raw.strip():
            raise ConfigError(
                f"bad --grid {item!r}: expected key=v1,v2,... (e.g. n_particles=50,100)"
            )
        raw = raw.strip()
        parts = [raw] if raw.startswith("[") else [p for p in raw.split(",") if p.strip()]
        grid[key] = [_parse_value(p.strip()) for p in parts]
    return grid


def _grid_points(grid: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    keys = list(grid)
    for k in keys:
        if not isinstance(grid[k], list | tuple) or not grid[k]:
            raise ConfigError(f"grid {k!r}: expected a non-empty list of values, got {grid[k]!r}")
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*grid.values())]


Grid = Mapping[str, Sequence[Any]]


def expand_runs(
    config: ExperimentConfig,
    grid: Grid | Sequence[Grid] | None = None,
    registry: Registry | None = None,
) -> list[RunSpec]:
    """All runs of ``config`` x ``grid`` (grid merged over ``config.grid``), deduplicated by key.

    ``grid`` may also be a list of grids: the union of their runs (a run shared by two
    grids, same resolved config, appears once).

    Raises
    ------
    ConfigError
        When a grid point gives an invalid config (naming the grid values).
    """
    if isinstance(grid, list | tuple):
        out: dict[str, RunSpec] = {}
        for g in grid:
            for spec in expand_runs(config, g, registry):
                out.setdefault(spec.key, spec)
        return list(out.values())
    merged = {**config.grid, **dict(grid or {})}
    base = config.model_dump(mode="json")
    base["grid"] = {}
    specs: list[RunSpec] = []
    seen: set[str] = set()
    for point in _grid_points(merged) if merged else [{}]:
        overrides: list[tuple[str, Any]] = []
        methods: list[str] | None = None
        seeds: list[int] | None = None
        for k, v in point.items():
            if k in ("seed", "seeds"):
                seeds = list(v) if isinstance(v, list) else [v]
            elif k in ("method", "methods"):
                methods = list(v) if isinstance(v, list) else [v]
            else:
                overrides.append((_SHORTHAND.get(k, k), v))
        where = ", ".join(f"{k}={v}" for k, v in point.items()) or "(no grid)"
        cfg = config_from_dict(base, f"grid point {where}", overrides, registry)
        if methods is not None:
            cfg = select_methods(cfg, [str(m) for m in methods])
        for method in cfg.methods:
            for seed in seeds if seeds is not None else cfg.seeds:
                single = cfg.model_copy(update={"methods": [method], "seeds": [int(seed)]})
                data = single.model_dump(mode="json")
                key = config_hash(data)
                if key in seen:
                    continue
                seen.add(key)
                specs.append(RunSpec(key, method.name, int(seed), dict(point), data))
    return specs


def single_blas_thread() -> contextlib.AbstractContextManager:
    """A context limiting the BLAS/OpenMP thread pools to one thread (threadpoolctl)."""
    return threadpool_limits(limits=1)


def execute_run(spec: RunSpec, progress: bool = False, queue: Any = None) -> RunOutcome:
    """Run one spec and return its record; never raises for a failing run.

    A finished run gives a :class:`experiments.records.RunRecord` (with its frames and the
    spec's key and grid point), a run that raised a :class:`experiments.records.RunFailure`.
    Nothing is written here: the caller writes (possibly on another machine; the records
    pickle). ``progress`` shows a bar in this process; ``queue`` (a multiprocessing queue)
    instead receives ``(key, label, frames_done, n_frames)`` messages for the parent's bars.
    The run executes with one BLAS thread (:func:`single_blas_thread`), in every executor.
    """
    t0 = time.perf_counter()
    on_frame = None
    if queue is not None:
        label = spec.label()

        def on_frame(done: int, total: int) -> None:
            if done == total or done % 5 == 0:
                queue.put((spec.key, label, done, total))

    try:
        cfg = config_from_dict(spec.config, f"run {spec.key}")
        with single_blas_thread():
            # not ``label``: on_frame's closure reads that name when the run reports
            bar_label = spec.label() if progress else None
            result = runner.run_single(cfg, progress=bar_label, on_frame=on_frame)
    except Exception as exc:  # recorded, the sweep goes on
        return RunFailure(
            method=spec.method,
            seed=spec.seed,
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(),
            timing={"wall_s": time.perf_counter() - t0},
            key=spec.key,
            point=spec.point,
        )
    return result.replace(key=spec.key, point=spec.point)


def _run_dir(out_dir: Path, key: str) -> Path:
    return out_dir / "runs" / key


def _record_from_json(data: Any, path: Path) -> RunRecord:
    """The record of a ``result.json`` (no frames).

    Raises
    ------
    ValueError
        When it is not a finished run's record.
    """
    if not isinstance(data, dict) or data.get("status") != "ok":
        raise ValueError(f"{path}: not a finished run's record")
    if not isinstance(data.get("summary"), dict):
        raise ValueError(f"{path}: no summary")
    try:
        return RunRecord(
            method=str(data["method"]),
            seed=int(data["seed"]),
            state_space=data.get("state_space"),
            weighting=data.get("weighting"),
            n_particles=int(data["n_particles"]),
            sequence=dict(data.get("sequence") or {}),
            summary=RunSummary.from_dict(data["summary"]),
            log_evidence=data.get("log_evidence"),
            timing=dict(data.get("timing") or {}),
            key=str(data.get("key", path.parent.name)),
            point=dict(data.get("point") or {}),
        )
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{path}: not a finished run's record ({err})") from None


def load_finished(out_dir: str | Path) -> dict[str, RunRecord]:
    """The finished runs (their result.json, without frames) in a sweep folder, by key.

    A ``result.json`` that is not valid JSON, or not a finished run's record, is left out
    with a warning naming it (the sweep runs that run again and overwrites it).
    """
    runs = Path(out_dir) / "runs"
    out = {}
    if runs.is_dir():
        for p in sorted(runs.glob("*/result.json")):
            try:
                record = _record_from_json(read_json(p), p)
            except (OSError, UnicodeDecodeError, ValueError) as err:
                warnings.warn(f"sweep: {err}; running that run again", stacklevel=2)
                continue
            out[p.parent.name] = record
    return out


def _result_json(record: RunRecord) -> dict[str, Any]:
    """The content of a finished run's ``result.json``."""
    doc: dict[str, Any] = {
        "key": record.key,
        "method": record.method,
        "seed": record.seed,
        "point": record.point,
        "status": record.status,
        "state_space": record.state_space,
        "weighting": record.weighting,
        "n_particles": record.n_particles,
        "sequence": record.sequence,
        "summary": record.summary.to_dict(),
        "log_evidence": record.log_evidence,
        "timing": record.timing,
    }
    smoothed = record.frames.smoothed if record.frames is not None else None
    if smoothed is not None:  # kept as the files have always had them
        doc["smoothed_trajectory_csv"] = format_csv(record.frames.smoothed_trajectory_columns())
        doc["smoothed_arrays"] = {"tip_error": smoothed.tip_error,
                                  "joint_error": smoothed.joint_error}  # fmt: skip
    return doc


def _error_json(failure: RunFailure) -> dict[str, Any]:
    """The content of a failed run's ``error.json``."""
    return {
        "key": failure.key,
        "method": failure.method,
        "seed": failure.seed,
        "point": failure.point,
        "status": failure.status,
        "error": failure.error,
        "traceback": failure.traceback,
        "timing": failure.timing,
    }


def write_run(out_dir: Path, spec: RunSpec, outcome: RunOutcome) -> None:
    """Write one run's files atomically; result.json (or error.json) last.

    Raises
    ------
    ValueError
        For a finished run's record without frames (one read back from disk).
    """
    d = _run_dir(out_dir, spec.key)
    atomic_write_text(
        d / "config.yaml", dump_config(config_from_dict(spec.config, f"run {spec.key}"))
    )
    if isinstance(outcome, RunFailure):
        write_json(d / "error.json", _error_json(outcome))
        return
    if outcome.frames is None:
        raise ValueError(f"run {spec.key}: a record without frames cannot be written")
    atomic_write_text(d / "frames.csv", format_csv(outcome.frames.frames_columns()))
    atomic_write_text(d / "trajectory.csv", format_csv(outcome.frames.trajectory_columns()))
    write_json(d / "result.json", _result_json(outcome))
    if (d / "error.json").exists():
        (d / "error.json").unlink()


def _bars_from_queue(queue: Any) -> None:
    """Parent-side progress bars (one per run) fed by the workers' messages."""
    bars: dict[str, Any] = {}
    while True:
        msg = queue.get()
        if msg is None:
            break
        key, label, done, total = msg
        if key not in bars:
            bars[key] = tqdm(total=total, desc=label[:40], unit="frame", leave=False)
        bar = bars[key]
        bar.update(done - bar.n)
        if done >= total:
            bar.close()
    for bar in bars.values():
        bar.close()


def _iter_local(
    specs: list[RunSpec], workers: int, progress: bool
) -> Iterable[tuple[RunSpec, RunOutcome]]:
    if workers <= 1:
        for s in specs:
            yield s, execute_run(s, progress=progress)
        return
    manager = queue = thread = None
    if progress:
        manager = multiprocessing.Manager()
        queue = manager.Queue()
        thread = threading.Thread(target=_bars_from_queue, args=(queue,), daemon=True)
        thread.start()
    # biggest runs first, so the pool's workers finish together
    order = sorted(specs, key=lambda s: -int(s.config["methods"][0]["n_particles"]))
    try:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futs = {pool.submit(execute_run, s, False, queue): s for s in order}
            for f in futures_completed(futs):
                yield futs[f], f.result()
    finally:
        if queue is not None:
            queue.put(None)
            thread.join(timeout=5)
            manager.shutdown()


def _iter_dask(
    specs: list[RunSpec], workers: int, address: str | None, processes: bool
) -> Iterable[tuple[RunSpec, RunOutcome]]:
    # imported here: distributed is slow to import and only the Dask executor needs it
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if address is None:
        cluster = LocalCluster(
            n_workers=max(1, workers),
            threads_per_worker=1,
            processes=processes,
            dashboard_address=None,
        )
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        futs = client.map(execute_run, specs, key=[f"run-{s.key}" for s in specs], pure=False)
        by_key = {f.key: s for f, s in zip(futs, specs, strict=True)}
        for fut in as_completed(futs):
            yield by_key[fut.key], fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_specs(
    specs: Sequence[RunSpec],
    executor: str = "local",
    workers: int = 1,
    address: str | None = None,
    progress: bool = False,
    dask_processes: bool = True,
    on_result: Callable[[RunSpec, RunOutcome], None] | None = None,
) -> list[RunOutcome]:
    """Execute ``specs`` and return their records in the order of ``specs``.

    Parameters
    ----------
    specs
        The runs.
    executor
        ``"local"`` (in-process when ``workers <= 1``, else a process pool) or ``"dask"``
        (a LocalCluster of ``workers`` workers, or the scheduler at ``address``).
    workers
        Parallel workers.
    address
        ``tcp://host:port`` of a running Dask scheduler.
    progress
        Show a progress bar per run (local executor), or one over all runs (Dask).
    dask_processes
        LocalCluster workers as processes (``False``: threads in this process).
    on_result
        Called as each run finishes (the sweep writes its files there).
    """
    if executor not in EXECUTORS:
        raise ConfigError(f"--executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if address is not None and executor != "dask":
        raise ConfigError("--address needs --executor dask")
    specs = list(specs)
    if executor == "dask":
        it = _iter_dask(specs, workers, address, dask_processes)
    else:
        it = _iter_local(specs, workers, progress)
    bar = None
    if progress and executor == "dask" and specs:
        bar = tqdm(total=len(specs), desc="runs", unit="run")
    results: dict[str, RunOutcome] = {}
    try:
        for spec, outcome in it:
            results[spec.key] = outcome
            if on_result is not None:
                on_result(spec, outcome)
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(spec.label()[:40])
    finally:
        if bar is not None:
            bar.close()
    return [results[s.key] for s in specs]


def run_sweep(
    config: ExperimentConfig,
    out_dir: str | Path,
    grid: Grid | Sequence[Grid] | None = None,
    executor: str = "local",
    workers: int = 1,
    address: str | None = None,
    progress: bool = True,
    resume: bool = True,
    dask_processes: bool = True,
    registry: Registry | None = None,
) -> SweepResult:
    """Expand, skip finished runs, run the rest, write every result atomically and report.

    Returns
    -------
    SweepResult
        Records of all runs (finished earlier ones read back from disk, without frames).
    """
    out = Path(out_dir)
    specs = expand_runs(config, grid, registry)
    grids = list(grid) if isinstance(grid, list | tuple) else [grid or {}]
    merged = [{**config.grid, **dict(g)} for g in grids]
    sweep_doc = {
        "config": config.model_dump(mode="json"),
        "grid": merged[0] if len(merged) == 1 else merged,
        "runs": len(specs),
    }
    atomic_write_text(out / "sweep.yaml", yaml.safe_dump(sweep_doc, sort_keys=False))
    finished = load_finished(out) if resume else {}
    todo = [s for s in specs if s.key not in finished]
    skipped = [s.key for s in specs if s.key in finished]

    def write(spec: RunSpec, outcome: RunOutcome) -> None:
        write_run(out, spec, outcome)

    fresh = run_specs(todo, executor, workers, address, progress, dask_processes, write)
    by_key = {r.key: r for r in fresh}
    records = [by_key.get(s.key) or finished[s.key] for s in specs]
    write_sweep_report(out, specs, records, config)
    return SweepResult(out, records, skipped, [s.key for s in todo])
