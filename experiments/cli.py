"""The ``handsmc`` command line.

Commands
--------
``handsmc run CONFIG [--out DIR] [--methods a,b] [--set key=value ...] [--workers N]``
    run an experiment file (or a built-in config name); writes config.yaml, <method>/frames.csv,
    <method>/trajectory_seed<S>.csv, summary.json, report.md, plots and overlay animations.
    A folder that already holds results needs ``--overwrite`` or ``--resume``.
``handsmc demo [--out DIR]``
    the paper's comparison on a shipped real-motion sequence (the embedded ``demo`` config).
``handsmc sweep CONFIG --grid key=v1,v2 ... [--executor local|dask] [--address URL]``
    the product of methods x grid values x seeds, resumable, on a process pool or Dask.
``handsmc validate CONFIG [--set ...]``
    check a file (and that its sequence exists and parses) and print the resolved config.
``handsmc diagnose FOLDER [--methods a,b] [--set key=value ...]``
    why each lost run of a ``handsmc run`` or ``sweep`` folder was lost: the target at
    the truth against the estimate (:mod:`experiments.loss_diagnosis`).
``handsmc plugins``
    list the registered plug-ins and their parameters.
``handsmc learn``, ``handsmc render``, ``handsmc export-trajectories``
    rebuild the natural-motion model; render a trajectory to frames and overlays; export the
    test subjects' recorded motion as trajectory CSVs.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from experiments.errors import ExperimentError
from experiments.experiment import ExperimentResult, run_experiment
from experiments.io import read_json
from experiments.loading import config_hash, dump_config, load_config, select_methods
from experiments.loss_diagnosis import diagnose_folder, format_diagnoses
from experiments.records import RunFailure
from experiments.registry import default_registry
from experiments.report import format_table
from experiments.sequences import check_sequence
from experiments.sweep import parse_grid, run_sweep
from experiments.tools import learn_model, render_trajectory
from hand.motion.glove import export_test_trajectories
from hand.motion.trajectory import GloveDataError

__all__ = ["build_parser", "main"]


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help="experiment YAML file, or a built-in name (demo, ...)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field by dotted path, e.g. --set sequence.n_frames=50 (repeatable)",
    )
    p.add_argument("--methods", default=None, help="comma-separated subset of the methods")


def _add_out_mode(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--overwrite", action="store_true", help="replace the results in --out")
    g.add_argument(
        "--resume", action="store_true", help="keep the runs finished in --out; run the rest"
    )


def _version() -> str:
    try:
        return version("handsmc")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``handsmc`` command."""
    parser = argparse.ArgumentParser(
        prog="handsmc",
        description="Sequential Monte Carlo tracking of natural hand articulation.",
    )
    parser.add_argument("--version", action="version", version=f"handsmc {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("run", help="run an experiment file")
    _add_config_args(p)
    p.add_argument("--out", default=None, help="output folder (default: runs/<name>-<hash>)")
    p.add_argument("--workers", type=int, default=1, help="parallel runs (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_out_mode(p)

    p = sub.add_parser("demo", help="the paper's comparison on a shipped real-motion sequence")
    p.add_argument("--out", default="handsmc-demo", help="output folder (default handsmc-demo)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--workers", type=int, default=None, help="parallel runs (default: 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_out_mode(p)

    p = sub.add_parser("sweep", help="run a grid of runs (resumable; local pool or Dask)")
    _add_config_args(p)
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="a sweep axis: dotted key (or n_particles, seed, method) and its values",
    )
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--address", default=None, help="Dask scheduler, tcp://host:port")
    p.add_argument("--workers", type=int, default=1, help="local processes / LocalCluster workers")
    p.add_argument("--out", default=None, help="sweep folder (default: sweeps/<name>)")
    p.add_argument("--no-resume", action="store_true", help="redo runs already finished")
    p.add_argument("--quiet", action="store_true", help="no progress bars")

    p = sub.add_parser("validate", help="validate a config and print it fully resolved")
    _add_config_args(p)

    p = sub.add_parser("diagnose", help="why the lost runs of an output folder were lost")
    p.add_argument("folder", help="a handsmc run or sweep folder, or one sweep run (runs/<key>)")
    p.add_argument("--methods", default=None, help="comma-separated subset of the methods")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="score the targets with a changed config, e.g. --set "
                   "methods.*.likelihood.params.edge.exclusion=2 (repeatable)")  # fmt: skip

    sub.add_parser("plugins", help="list registered plug-ins and their parameters")

    p = sub.add_parser("learn", help="learn the natural-motion model from glove recordings")
    p.add_argument("--data", default=None, help="real_glove folder (default $HANDSMC_SHARED_DATA)")
    p.add_argument("--out", required=True, help="model file to write (JSON)")
    p.add_argument("--variance", type=float, default=None, help="explained-variance target")
    p.add_argument("--n-components", type=int, default=None, help="PCA dimension k")
    p.add_argument("--n-bases", type=int, default=None, help="basis configurations M")
    p.add_argument("--basis-method", choices=("kmeans", "finger_state"), default=None)
    p.add_argument("--graph", choices=("learned", "complete"), default=None)
    p.add_argument("--seed", type=int, default=None)

    p = sub.add_parser("render", help="render a trajectory CSV to frames and model overlays")
    p.add_argument("trajectory", help="CSV with a header of the 20 joint names (degrees)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="sequence/render fields, e.g. --set sequence.render.clutter=1")  # fmt: skip
    p.add_argument("--png", action="store_true", help="also write every frame as PNG")

    p = sub.add_parser(
        "export-trajectories", help="export the test subjects' recorded motion as CSVs"
    )
    p.add_argument("--data", default=None, help="real_glove folder (default $HANDSMC_SHARED_DATA)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--rate", type=float, default=30.0, help="frame rate, Hz")
    return parser


def _methods(arg: str | None) -> list[str] | None:
    return None if arg is None else [m for m in arg.split(",") if m.strip()]


def _mode(args: argparse.Namespace) -> str:
    return "overwrite" if args.overwrite else "resume" if args.resume else "new"


def _print_result(result: ExperimentResult) -> None:
    print(result.table, end="")
    if result.resumed:
        print(f"kept {len(result.resumed)} finished runs: {', '.join(result.resumed)}")
    if result.outcome:
        print("What happened:")
        for line in result.outcome:
            print(f"  - {line.replace('**', '').replace('`', '')}")
    for note in result.notes:
        print(f"note: {note}")


def _cmd_run(args: argparse.Namespace) -> int:
    cfg = select_methods(load_config(args.config, args.overrides), _methods(args.methods))
    result = run_experiment(
        cfg, args.out, workers=args.workers, progress=not args.quiet, mode=_mode(args)
    )
    _print_result(result)
    print(f"report: {Path(result.out_dir) / 'report.md'}")
    _report_failures(result.failed)
    return 1 if result.failed else 0


def _report_failures(failed: Sequence[RunFailure]) -> None:
    for f in failed:
        print(f"FAILED {f.method} seed={f.seed}: {f.error}", file=sys.stderr)


def _cmd_demo(args: argparse.Namespace) -> int:
    cfg = load_config("demo", args.overrides)
    workers = 2 if args.workers is None else args.workers
    result = run_experiment(
        cfg, args.out, workers=workers, progress=not args.quiet, mode=_mode(args)
    )
    _print_result(result)
    print(f"report: {Path(result.out_dir) / 'report.md'} ({result.wall_s:.0f} s)")
    _report_failures(result.failed)
    return 1 if result.failed else 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    cfg = select_methods(load_config(args.config, args.overrides), _methods(args.methods))
    out = args.out or str(Path("sweeps") / cfg.name)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        res = run_sweep(
            cfg,
            out,
            parse_grid(args.grid),
            executor=args.executor,
            workers=args.workers,
            address=args.address,
            progress=not args.quiet,
            resume=not args.no_resume,
        )
    for w in caught:  # e.g. a damaged result.json, run again
        print(f"warning: {w.message}", file=sys.stderr)

    summary = read_json(Path(out) / "summary.json")
    print(format_table(summary["groups"]), end="")
    print(
        f"{len(res.records)} runs: {len(res.ran)} ran, {len(res.skipped)} already done, "
        f"{len(res.failed)} failed; results in {out}"
    )
    for f in res.failed:
        print(f"FAILED {f.method} seed={f.seed} {f.point}: {f.error}", file=sys.stderr)
    return 1 if res.failed else 0


def _cmd_validate(args: argparse.Namespace) -> int:
    cfg = select_methods(load_config(args.config, args.overrides), _methods(args.methods))
    what = check_sequence(cfg)
    print(dump_config(cfg), end="")
    print(f"# sequence: {what}")
    print(f"# valid; config hash {config_hash(cfg)}")
    return 0


def _cmd_diagnose(args: argparse.Namespace) -> int:
    found = diagnose_folder(args.folder, _methods(args.methods), args.overrides)
    if not found:
        print(f"no lost runs in {args.folder}")
        return 0
    print("The per-frame target at the truth minus at the estimate (nats, median over the "
          "frames that define the loss; positive: the truth scores higher):")  # fmt: skip
    print(format_diagnoses(found), end="")
    print("search: the sampler missed a truth the target prefers; prior: the potentials "
          "outweigh an image that prefers the truth; representation: only the exact truth "
          "beats the estimate on the image; image: the image terms prefer the wrong "
          "pose.")  # fmt: skip
    return 0


def _cmd_plugins(args: argparse.Namespace) -> int:
    for role, rows in default_registry().describe().items():
        print(f"{role}:")
        for r in rows:
            params = ", ".join(f"{k}={v!r}" for k, v in r["params"].items())
            print(f"  {r['name']}({params})")
            if r["doc"]:
                print(f"      {r['doc']}")
    return 0


def _cmd_learn(args: argparse.Namespace) -> int:
    model = learn_model(
        args.data,
        args.out,
        variance=args.variance,
        n_components=args.n_components,
        n_bases=args.n_bases,
        basis_method=args.basis_method,
        graph=args.graph,
        seed=args.seed,
    )
    print(f"wrote {args.out}: {model!r}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    written = render_trajectory(args.trajectory, args.out, args.overrides, png=args.png)
    for p in written:
        print(p)
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    paths = export_test_trajectories(args.out, args.data, rate_hz=args.rate)
    print(f"wrote {len(paths)} trajectories to {args.out}")
    return 0


_COMMANDS = {
    "run": _cmd_run,
    "demo": _cmd_demo,
    "sweep": _cmd_sweep,
    "validate": _cmd_validate,
    "diagnose": _cmd_diagnose,
    "plugins": _cmd_plugins,
    "learn": _cmd_learn,
    "render": _cmd_render,
    "export-trajectories": _cmd_export,
}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``handsmc`` console script; returns the exit status.

    Errors in the user's input (a bad config, a missing file, a malformed trajectory or
    glove file) are printed as one readable message with exit status 2, without a traceback.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return _COMMANDS[args.command](args)
    except (ExperimentError, GloveDataError, FileNotFoundError) as err:
        print(f"handsmc {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"handsmc {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader closed the pipe (e.g. `handsmc validate ... | head`): not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
