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
import time
import traceback
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from experiments import runner
from experiments.config import ExperimentConfig
from experiments.errors import ConfigError
from experiments.io import atomic_write_text, read_json, write_json
from experiments.loading import (
    _parse_value,
    config_from_dict,
    config_hash,
    dump_config,
    select_methods,
)
from experiments.registry import Registry

__all__ = [
    "RunSpec",
    "SweepResult",
    "parse_grid",
    "expand_runs",
    "execute_run",
    "run_specs",
    "run_sweep",
    "load_finished",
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
    """What a sweep did: every run's payload, and which were skipped as already finished."""

    out_dir: Path
    payloads: list[dict[str, Any]]
    skipped: list[str]
    ran: list[str]

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Payloads of the runs that raised."""
        return [p for p in self.payloads if p.get("status") != "ok"]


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
    """A context limiting the BLAS/OpenMP thread pools to one thread (threadpoolctl).

    Without ``threadpoolctl`` installed this does nothing.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a declared dependency
        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


def execute_run(spec: RunSpec, progress: bool = False, queue: Any = None) -> dict[str, Any]:
    """Run one spec and return its payload; never raises for a failing run.

    The payload holds ``status`` (``"ok"`` or ``"failed"``), the spec's fields, and either
    ``summary``, ``frames_csv`` (text), ``arrays`` and ``timing``, or ``error`` and
    ``traceback``. Nothing is written here: the caller writes (possibly on another machine).
    ``progress`` shows a bar in this process; ``queue`` (a multiprocessing queue) instead
    receives ``(key, label, frames_done, n_frames)`` messages for the parent's bars. The run
    executes with one BLAS thread (:func:`single_blas_thread`), in every executor.
    """
    head = {"key": spec.key, "method": spec.method, "seed": spec.seed, "point": spec.point}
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
            label = spec.label() if progress else None
            result = runner.run_single(cfg, progress=label, on_frame=on_frame)
    except Exception as exc:  # recorded, the sweep goes on
        return {
            **head,
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
            "timing": {"wall_s": time.perf_counter() - t0},
        }
    return {**head, "status": "ok", **result.to_payload()}


def _run_dir(out_dir: Path, key: str) -> Path:
    return out_dir / "runs" / key


def load_finished(out_dir: str | Path) -> dict[str, dict[str, Any]]:
    """Payload summaries (result.json) of the finished runs in a sweep folder, by key.

    A ``result.json`` that is not valid JSON, or not a finished run's record, is left out
    with a warning naming it (the sweep runs that run again and overwrites it).
    """
    runs = Path(out_dir) / "runs"
    out = {}
    if runs.is_dir():
        for p in sorted(runs.glob("*/result.json")):
            try:
                record = read_json(p)
                if not isinstance(record, dict) or record.get("status") != "ok":
                    raise ValueError(f"{p}: not a finished run's record")
                if not isinstance(record.get("summary"), dict):
                    raise ValueError(f"{p}: no summary")
            except (OSError, UnicodeDecodeError, ValueError) as err:
                warnings.warn(f"sweep: {err}; running that run again", stacklevel=2)
                continue
            out[p.parent.name] = record
    return out


def write_run(out_dir: Path, spec: RunSpec, payload: Mapping[str, Any]) -> None:
    """Write one run's files atomically; result.json (or error.json) last."""
    d = _run_dir(out_dir, spec.key)
    atomic_write_text(
        d / "config.yaml", dump_config(config_from_dict(spec.config, f"run {spec.key}"))
    )
    if payload.get("status") == "ok":
        atomic_write_text(d / "frames.csv", payload["frames_csv"])
        if "trajectory_csv" in payload:
            atomic_write_text(d / "trajectory.csv", payload["trajectory_csv"])
        record = {
            k: v for k, v in payload.items() if k not in ("frames_csv", "trajectory_csv", "arrays")
        }
        write_json(d / "result.json", record)
        if (d / "error.json").exists():
            (d / "error.json").unlink()
    else:
        write_json(d / "error.json", dict(payload))


def _bars_from_queue(queue: Any) -> None:
    """Parent-side progress bars (one per run) fed by the workers' messages."""
    from tqdm.auto import tqdm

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
) -> Iterable[tuple[RunSpec, dict[str, Any]]]:
    if workers <= 1:
        for s in specs:
            yield s, execute_run(s, progress=progress)
        return
    import multiprocessing
    import threading
    from concurrent.futures import ProcessPoolExecutor, as_completed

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
            for f in as_completed(futs):
                yield futs[f], f.result()
    finally:
        if queue is not None:
            queue.put(None)
            thread.join(timeout=5)
            manager.shutdown()


def _iter_dask(
    specs: list[RunSpec], workers: int, address: str | None, processes: bool
) -> Iterable[tuple[RunSpec, dict[str, Any]]]:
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
    on_result: Callable[[RunSpec, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Execute ``specs`` and return their payloads in the order of ``specs``.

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
        from tqdm.auto import tqdm

        bar = tqdm(total=len(specs), desc="runs", unit="run")
    results: dict[str, dict[str, Any]] = {}
    try:
        for spec, payload in it:
            results[spec.key] = payload
            if on_result is not None:
                on_result(spec, payload)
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
        Payloads of all runs (finished earlier ones read back from disk, without arrays).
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

    def write(spec: RunSpec, payload: dict[str, Any]) -> None:
        write_run(out, spec, payload)

    fresh = run_specs(todo, executor, workers, address, progress, dask_processes, write)
    by_key = {p["key"]: p for p in fresh}
    payloads = [by_key.get(s.key) or finished[s.key] for s in specs]
    from experiments.report import write_sweep_report

    write_sweep_report(out, specs, payloads, config)
    return SweepResult(out, payloads, skipped, [s.key for s in todo])
