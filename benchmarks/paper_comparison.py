"""The paper's comparison on real test-subject motion, and tracked fraction against N.

Runs ``experiments/configs/paper_comparison.yaml`` (random search and CONDENSATION in 20-D
joint space and in the k-D configuration space, the manifold importance sampler with
N = 100) on every test-subject recording (subjects 6 and 7, exported from the shared
CyberGlove data), >= 3 seeds each, and the curves: the manifold sampler at
N = 25, 50, 100, 200 and CONDENSATION k-D at N = 300, 1000, 3000, 10000. Everything runs as
one resumable sweep (``handsmc sweep`` machinery: interrupted runs are redone, finished ones
are not; the curve points at N = 100 and 3000 are the table's own runs).

Prints the table (mean over sequences and seeds) and writes, unless ``--no-docs``, the
generated part of ``docs/results.md`` (between markers; text around them is kept) and
``docs/images/tracked_vs_n.png``. Speed is reported as each method's frames per second
relative to CONDENSATION 20-D measured in the same run.

Usage::

    python benchmarks/paper_comparison.py --workers 2                # the full comparison
    python benchmarks/paper_comparison.py --max-sequences 8 --frames 150 --workers 2
    python benchmarks/paper_comparison.py --quick --json out.json   # smoke run (seconds)

Data: ``--shared``, else ``$HANDSMC_SHARED_DATA``, else ``../shared/data/real_glove`` beside
the clone (:mod:`experiments.shared_data`); without the data the shipped test-subject excerpts
are used (and the report says so). The generated page names the folder without machine paths
(:func:`experiments.shared_data.display_path`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments.io import atomic_write_text, write_json  # noqa: E402
from experiments.loading import load_config  # noqa: E402
from experiments.records import RunOutcome, RunRecord  # noqa: E402
from experiments.report import format_table, method_summaries  # noqa: E402
from experiments.shared_data import display_path, shared_data_dir  # noqa: E402
from experiments.sweep import run_sweep  # noqa: E402

METHODS = ("random_search_20d", "random_search_kd", "condensation_20d", "condensation_kd",
           "manifold_is")  # fmt: skip
CURVES = {"manifold_is": (25, 50, 100, 200), "condensation_kd": (300, 1000, 3000, 10000)}
QUICK_CURVES = {"manifold_is": (10, 20), "condensation_kd": (20, 40)}
BASELINE = "condensation_20d"
BEGIN, END = "<!-- BEGIN GENERATED: benchmarks/paper_comparison.py -->", "<!-- END GENERATED -->"


def sequences(args: argparse.Namespace, work: Path) -> tuple[list[str], str]:
    """Trajectory CSVs to track and a note on where they came from."""
    from hand.motion.fixtures import list_fixture_trajectories

    shipped = [f"package://hand/data/trajectories/{n}.csv" for n in list_fixture_trajectories()]
    if args.quick:
        return shipped[:1], "one shipped test-subject excerpt (quick run)"
    shared = args.shared or str(shared_data_dir())
    try:
        from hand.motion.glove import export_test_trajectories

        out = work / "trajectories"
        paths = sorted(out.glob("s*.csv")) or export_test_trajectories(out, shared)
        note = f"all test-subject recordings ({len(paths)}) exported from {display_path(shared)}"
        paths = [str(p) for p in sorted(paths)]
    except FileNotFoundError:
        paths, note = shipped, "the shipped test-subject excerpts (no shared data found)"
    if args.max_sequences and args.max_sequences < len(paths):
        # evenly spaced over the sorted names, so both test subjects and several objects appear
        picks = np.linspace(0, len(paths) - 1, args.max_sequences).round().astype(int)
        paths = [paths[i] for i in picks]
        note += f", {len(paths)} evenly spaced over them used: " + ", ".join(
            Path(p).stem for p in paths
        )
    return paths, note


def rows_by(records: list[RunOutcome]) -> dict[tuple[str, int], list[RunRecord]]:
    """Finished runs grouped by (method, N)."""
    out: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for p in records:
        if isinstance(p, RunRecord):
            out.setdefault((p.method, int(p.summary.n_particles)), []).append(p)
    return out


def curve_plot(curves: dict[str, dict[int, tuple[float, float]]], path: Path) -> None:
    """Tracked fraction (mean +- std over sequences and seeds) against N, log x."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for method, pts in curves.items():
        ns = sorted(pts)
        ax.errorbar(ns, [pts[n][0] for n in ns], yerr=[pts[n][1] for n in ns], marker="o",
                    capsize=3, label=method)  # fmt: skip
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("number of particles N")
    ax.set_ylabel("tracked fraction")
    ax.grid(alpha=0.3)
    ax.legend()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def write_docs(docs: Path, section: str, begin: str = BEGIN, end: str = END) -> Path:
    """Replace a generated section of docs/results.md (append it, or create the file)."""
    path = docs / "results.md"
    block = f"{begin}\n{section}\n{end}"
    text = path.read_text() if path.exists() else "# Results\n"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        new = head + block + rest.split(end, 1)[1]
    else:
        new = text.rstrip() + "\n\n" + block + "\n"
    atomic_write_text(path, new)
    return path


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="write the figures here")
    ap.add_argument("--quick", action="store_true", help="a smoke run: 1 sequence, few frames")
    ap.add_argument("--shared", help="the real_glove data folder")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "out" / "paper_comparison",
                    help="sweep folder (resumable)")  # fmt: skip
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--executor", choices=("local", "dask"), default="local")
    ap.add_argument("--address", default=None, help="Dask scheduler tcp://host:port")
    ap.add_argument("--max-sequences", type=int, default=None)
    ap.add_argument("--frames", type=int, default=None, help="truncate every sequence")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per sequence (>= 3 for docs)")
    ap.add_argument("--docs", type=Path, default=ROOT / "docs")
    ap.add_argument("--no-docs", action="store_true", help="do not touch docs/")
    ap.add_argument("--set", action="append", default=[], dest="sets", metavar="KEY=VALUE",
                    help="config override passed to every run (repeatable)")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    quick = args.quick
    out = args.out
    if quick and out == ap.get_default("out"):
        out = out.with_name("paper_comparison_quick")
    paths, seq_note = sequences(args, out)
    seeds = list(range(1 if quick else args.seeds))
    frames = 6 if quick and args.frames is None else args.frames
    overrides = [f"seeds={seeds}", "output.plots=false", "output.animation=false"]
    if frames:
        overrides.append(f"sequence.n_frames={frames}")
    overrides += args.sets
    if quick:  # tiny N and images so the smoke run takes seconds
        overrides += ["methods.*.n_particles=20", "sequence.render.supersample=1"]
    cfg = load_config("paper_comparison", overrides)
    curves_n = QUICK_CURVES if quick else CURVES

    # one sweep: the table's methods at their N, plus the curve points of two methods
    grids = [{"sequence.path": paths}]
    grids += [{"sequence.path": paths, "method": [m], "n_particles": list(ns)}
              for m, ns in curves_n.items()]  # fmt: skip
    res = run_sweep(cfg, out, grids, executor=args.executor, workers=args.workers,
                    address=args.address, progress=not quick)  # fmt: skip
    records = res.records
    n_runs = len(res.ran)
    by = rows_by(records)
    failed = res.failed

    def at_table_n(p: RunRecord) -> bool:
        return p.summary.n_particles == cfg.method(p.method).n_particles

    table_runs = [p for p in records if isinstance(p, RunRecord) and at_table_n(p)]
    summaries = method_summaries(table_runs)
    summaries = {m: summaries[m] for m in METHODS if m in summaries}
    base_fps = (summaries.get(BASELINE, {}).get("aggregate") or {}).get("fps")
    speed = {m: (s["aggregate"]["fps"] / base_fps if base_fps and s["aggregate"] else None)
             for m, s in summaries.items()}  # fmt: skip
    curves: dict[str, dict[int, tuple[float, float]]] = {}
    for m, ns in curves_n.items():
        curves[m] = {}
        for n in ns:
            tf = [p.summary.tracked_fraction for p in by.get((m, n), [])]
            if tf:
                curves[m][n] = (float(np.mean(tf)), float(np.std(tf)))

    table = format_table(summaries)
    print(f"sequences: {seq_note}; seeds {seeds}; frames {frames or 'all'}")
    print(table, end="")
    print("speed (fps) relative to", BASELINE, ":",
          ", ".join(f"{m} {v:.2f}x" for m, v in speed.items() if v is not None))  # fmt: skip
    for m, pts in curves.items():
        print(f"tracked fraction vs N, {m}: " + ", ".join(
            f"N={n}: {mu:.2f} ± {sd:.2f}" for n, (mu, sd) in sorted(pts.items())))  # fmt: skip
    if failed:
        print(f"{len(failed)} runs failed, e.g. {failed[0].error}")
    wall = time.perf_counter() - t0
    print(f"{n_runs} runs executed now ({len(records)} in all), {wall:.0f} s; sweep in {out}")

    figures = {
        "sequences": len(paths),
        "sequence_source": seq_note,
        "seeds": seeds,
        "frames": frames,
        "table": {m: s["aggregate"] for m, s in summaries.items()},
        "speed_ratio_vs_condensation_20d": speed,
        "tracked_fraction_vs_n": {
            m: {str(n): v[0] for n, v in pts.items()} for m, pts in curves.items()
        },  # fmt: skip
        "failed_runs": len(failed),
        "wall_s": wall,
    }
    if args.json:
        write_json(args.json, figures)
    if not args.no_docs and not quick:
        img = args.docs / "images" / "tracked_vs_n.png"
        curve_plot(curves, img)
        section = "\n".join([
            "## The table (generated)", "",
            f"Sequences: {seq_note}; {len(seeds)} seeds each; "
            f"{frames or 'all'} frames; settings: `experiments/configs/paper_comparison.yaml`. "
            "Means ± std over sequences and seeds; lost = >= 10 frames with fingertip error "
            "above 10 % of the hand length.", "",
            table,
            "Speed relative to CONDENSATION 20-D (same run): " + ", ".join(
                f"{m} {v:.2f}x" for m, v in speed.items() if v is not None) + ".", "",
            "![tracked fraction against N](images/tracked_vs_n.png)", "",
            "Tracked fraction against N: " + "; ".join(
                f"{m}: " + ", ".join(f"{n}: {mu:.2f}" for n, (mu, _) in sorted(p.items()))
                for m, p in curves.items()) + ".",
        ])  # fmt: skip
        print(f"wrote {write_docs(args.docs, section)} and {img}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
