"""Tracking that holds: the robust trackers of ``robust_tracking.yaml`` on real test motion.

Runs ``experiments/configs/robust_tracking.yaml`` (the paper's five methods as faithful
baselines, the tempered, partitioned and annealed variants, the manifold variants and the
method named ``recommended``) on eight test-subject recordings (both test subjects, all
five objects), at their full length up to 300 frames, three seeds each, as one resumable
sweep (the ``handsmc sweep`` machinery). Prints and, unless ``--no-docs``, writes into the
generated section of ``docs/results.md``:

* the table (mean over recordings and seeds; likelihood evaluations per frame, MCMC moves
  and partial likelihoods counted, are the budget the methods are compared at);
* per recording, each method's tracked fraction (mean over seeds) and its lost runs;
* ``docs/images/tracked_vs_evals.png``: tracked fraction against evaluations per frame;
* the held-out check: ``--holdout-methods`` (default ``recommended`` and
  ``manifold_parallel``, the tracker and the manifold-proposal variant with targets) on every other
  test-subject recording (all but the eight and the four shipped excerpts: 28), with
  ``--holdout-seeds`` seeds (default 2), unchanged settings; a table and its per-recording
  tracked fractions. Settings are chosen on the eight, so this is what says whether they
  carry over to recordings nobody looked at;
* why each lost run of ``--diagnose`` (default: ``recommended`` and ``partitioned_20d``, the
  best trackers in the configuration and the joint space) was lost
  (:mod:`experiments.loss_diagnosis`): over the ten frames that define the loss, the
  method's per-frame target at the truth against its estimate, and a verdict: ``search``
  (the truth scores higher: the sampler missed it), ``prior`` (the image terms prefer the
  truth, the potentials outweigh them), ``representation`` (only the exact 20-joint truth
  beats the estimate on the image) or ``image`` (the image terms prefer the wrong pose even
  over the exact truth).

Usage::

    python benchmarks/robust_tracking.py --workers 2                  # the full comparison
    python benchmarks/robust_tracking.py --methods recommended,condensation_kd --workers 2
    python benchmarks/robust_tracking.py --quick --json out.json      # smoke run (seconds)

Data: ``--shared``, else ``$HANDSMC_SHARED_DATA``, else ``../shared/data/real_glove`` beside
the repository; without it the run stops, unless ``--allow-fixtures`` (then the four
shipped test-subject excerpts are tracked and the report says so).

``--json`` keys: ``recordings``, ``seeds``, ``frames``, ``table`` (per method:
the aggregate summary incl. ``evals_per_frame``, ``tracked_fraction``,
``min_tracked_fraction``, ``mean_tip_error_px``, ``tip_error_hl``), ``per_recording``,
``failed_runs``, ``wall_s``, ``loss_diagnosis`` (per diagnosed lost run: ``method``,
``seed``, ``sequence``, ``lost_at``, ``frames``, ``verdict`` and the medians
``median_target_gap``, ``median_image_gap``, ``median_prior_gap``,
``median_exact_image_gap``, nats, truth minus estimate), ``holdout`` (``recordings``,
``seeds``, ``table``, ``per_recording``; absent with ``--holdout-methods ''``, ``--quick``
or without the shared data).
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

from benchmarks.paper_comparison import write_docs as _write_section  # noqa: E402
from experiments.io import write_json  # noqa: E402
from experiments.loading import load_config  # noqa: E402
from experiments.loss_diagnosis import diagnose_folder, format_diagnoses  # noqa: E402
from experiments.records import RunOutcome, RunRecord  # noqa: E402
from experiments.report import format_table, method_summaries  # noqa: E402
from experiments.shared_data import display_path, shared_data_dir  # noqa: E402
from experiments.sweep import run_sweep  # noqa: E402

#: Eight test-subject recordings: both subjects, every object, none of them shipped as a
#: fixture (the fixtures were used while designing the trackers).
RECORDINGS = (
    "s6_harness_tied_t2", "s6_harness_untied_t2", "s6_scissors_t2", "s6_zip_tie_t1",
    "s7_harness_untied_t1", "s7_scissors_t1", "s7_screwdriver_t3", "s7_zip_tie_t2",
)  # fmt: skip
#: The methods whose lost runs are diagnosed by default.
DIAGNOSED = ("recommended", "partitioned_20d")
BEGIN = "<!-- BEGIN GENERATED: benchmarks/robust_tracking.py -->"
END = "<!-- END GENERATED: benchmarks/robust_tracking.py -->"


def recordings(args: argparse.Namespace, work: Path) -> tuple[list[str], str]:
    """Trajectory CSVs to track and a note on where they came from."""
    from hand.motion.fixtures import list_fixture_trajectories

    shipped = [f"package://hand/data/trajectories/{n}.csv" for n in list_fixture_trajectories()]
    if args.quick:
        return shipped[:1], "one shipped test-subject excerpt (quick run)"
    from hand.motion.glove import export_test_trajectories

    out = work / "trajectories"
    if not sorted(out.glob("s*.csv")):
        folder = Path(args.shared) if args.shared else shared_data_dir()
        try:
            export_test_trajectories(out, folder)
        except FileNotFoundError as err:
            if not args.allow_fixtures:
                raise SystemExit(
                    f"no CyberGlove recordings at {display_path(folder)} ({err}); give "
                    "--shared or $HANDSMC_SHARED_DATA, or --allow-fixtures to track the "
                    "four shipped excerpts instead"
                ) from None
            return shipped, "the four shipped test-subject excerpts (no shared data found)"
    paths = [str(out / f"{n}.csv") for n in RECORDINGS]
    return paths, f"{len(paths)} test-subject recordings: " + ", ".join(RECORDINGS)


def heldout_recordings(work: Path) -> list[str]:
    """The exported test recordings that neither the eight nor the shipped excerpts are."""
    from hand.motion.fixtures import list_fixture_trajectories

    skip = set(RECORDINGS) | set(list_fixture_trajectories())
    return [str(p) for p in sorted((work / "trajectories").glob("s*.csv")) if p.stem not in skip]


def summarise(ok: list[RunRecord], order: list[str]) -> tuple[dict, dict, dict, list[str]]:
    """Per-method summaries (in ``order``), their aggregates with the worst recording's
    tracked fraction and the tip error in hand lengths, per-recording figures and the
    recordings."""
    summaries = method_summaries(ok)
    summaries = {m: summaries[m] for m in order if m in summaries}
    per = per_recording(ok)
    table: dict[str, dict[str, Any]] = {}
    for m, s in summaries.items():
        a = dict(s.get("aggregate") or {})
        a["min_tracked_fraction"] = min((c["tracked"] for c in per.get(m, {}).values()),
                                        default=None)  # fmt: skip
        hl = np.mean([p.sequence["hand_length_px"] for p in ok if p.method == m])
        tip = a.get("mean_tip_error_px")
        a["tip_error_hl"] = None if tip is None else float(tip / hl)
        table[m] = a
    return summaries, table, per, sorted({p.sequence["name"] for p in ok})


def per_recording(records: list[RunOutcome]) -> dict[str, dict[str, dict[str, Any]]]:
    """``{method: {recording: {tracked (mean over seeds), lost (runs), runs}}}``."""
    out: dict[str, dict[str, list[RunRecord]]] = {}
    for p in records:
        if isinstance(p, RunRecord):
            out.setdefault(p.method, {}).setdefault(p.sequence["name"], []).append(p)
    return {
        m: {
            r: {
                "tracked": float(np.mean([p.summary.tracked_fraction for p in ps])),
                "lost": sum(p.summary.lost_at_frame is not None for p in ps),
                "runs": len(ps),
            }
            for r, ps in sorted(recs.items())
        }
        for m, recs in out.items()
    }


def evals_plot(table: dict[str, dict[str, Any]], path: Path) -> None:
    """Tracked fraction against likelihood evaluations per frame, one point per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for m, a in table.items():
        x, y = a.get("evals_per_frame"), a.get("tracked_fraction")
        if x and y is not None:
            ax.errorbar(x, y, yerr=a.get("tracked_fraction_std") or 0, marker="o", capsize=3,
                        color="C3" if m == "recommended" else None)  # fmt: skip
            ax.annotate(m, (x, y), fontsize=7, xytext=(4, 3), textcoords="offset points")
    ax.axvline(3000, color="grey", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.05)
    ax.set_xlabel("likelihood evaluations per frame")
    ax.set_ylabel("tracked fraction (mean over recordings and seeds)")
    ax.set_title("Tracked fraction against the likelihood budget")
    ax.grid(alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _cell(c: dict[str, Any] | None) -> str:
    """One recording's cell: tracked fraction (lost runs), or ``-`` where it did not run."""
    if c is None:
        return "-"
    return f"{100 * c['tracked']:.0f} %" + (f" ({c['lost']}/{c['runs']} lost)" if c["lost"] else "")


def recording_table(per: dict[str, dict[str, dict[str, Any]]], names: list[str]) -> str:
    """Markdown: rows = methods, columns = recordings, cells = tracked (lost runs)."""
    lines = ["| method | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for m, recs in per.items():
        lines.append(f"| {m} | " + " | ".join(_cell(recs.get(r)) for r in names) + " |")
    return "\n".join(lines) + "\n"


def recording_rows(per: dict[str, dict[str, dict[str, Any]]], names: list[str]) -> str:
    """Markdown: rows = recordings, columns = methods (for many recordings, few methods)."""
    methods = list(per)
    lines = ["| recording | " + " | ".join(methods) + " |", "|---" * (len(methods) + 1) + "|"]
    for r in names:
        lines.append(f"| {r} | " + " | ".join(_cell(per[m].get(r)) for m in methods) + " |")
    return "\n".join(lines) + "\n"


def diagnose(records: list[RunRecord], out: Path, methods: list[str]) -> list[dict[str, Any]]:
    """:func:`experiments.loss_diagnosis.diagnose_folder` for the lost runs of ``methods``."""
    found = []
    for r in sorted(records, key=lambda r: (r.method, r.sequence["name"], r.seed)):
        if r.method in methods and r.summary.lost_at_frame is not None:
            found += [d.summary() for d in diagnose_folder(out / "runs" / r.key)]
    return found


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="write the figures here")
    ap.add_argument("--quick", action="store_true", help="a smoke run: 1 sequence, few frames")
    ap.add_argument("--shared", help="the real_glove data folder")
    ap.add_argument("--allow-fixtures", action="store_true",
                    help="without the shared data, track the shipped excerpts")  # fmt: skip
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "out" / "robust_tracking",
                    help="sweep folder (resumable)")  # fmt: skip
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--executor", choices=("local", "dask"), default="local")
    ap.add_argument("--address", default=None, help="Dask scheduler tcp://host:port")
    ap.add_argument("--methods", default=None, help="comma-separated subset of the methods")
    ap.add_argument("--frames", type=int, default=None, help="truncate every sequence")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per recording (>= 3 for docs)")
    ap.add_argument("--docs", type=Path, default=ROOT / "docs")
    ap.add_argument("--no-docs", action="store_true", help="do not touch docs/")
    ap.add_argument("--diagnose", default=None,
                    help="comma-separated methods whose lost runs are diagnosed ('': none; "
                         "default: recommended and partitioned_20d, where they run)")  # fmt: skip
    ap.add_argument("--holdout-methods", default="recommended,manifold_parallel",
                    help="comma-separated methods also run on the 28 held-out recordings "
                         "('': none)")  # fmt: skip
    ap.add_argument("--holdout-seeds", type=int, default=2, help="seeds per held-out recording")
    ap.add_argument("--set", action="append", default=[], dest="sets", metavar="KEY=VALUE",
                    help="config override passed to every run (repeatable)")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    out = args.out
    if args.quick and out == ap.get_default("out"):
        out = out.with_name("robust_tracking_quick")
    paths, note = recordings(args, out)
    seeds = list(range(1 if args.quick else args.seeds))
    frames = 5 if args.quick and args.frames is None else args.frames
    overrides = [f"seeds={seeds}", "output.plots=false", "output.animation=false"]
    if frames:
        overrides.append(f"sequence.n_frames={frames}")
    overrides += args.sets
    if args.quick:
        overrides += ["methods.*.n_particles=12", "sequence.render.supersample=1"]
    cfg = load_config("robust_tracking", overrides)
    if args.methods:
        from experiments.loading import select_methods

        cfg = select_methods(cfg, [m.strip() for m in args.methods.split(",")])
    res = run_sweep(cfg, out, [{"sequence.path": paths}], executor=args.executor,
                    workers=args.workers, address=args.address,
                    progress=not args.quick)  # fmt: skip
    records = res.records
    ok = [p for p in records if isinstance(p, RunRecord)]
    failed = res.failed
    summaries, table, per, names = summarise(ok, [m.name for m in cfg.methods])
    text = format_table(summaries)
    print(f"recordings: {note}; seeds {seeds}; frames {frames or 'all (<= 300)'}")
    print(text, end="")
    print(recording_table(per, names), end="")
    for m, a in table.items():
        print(f"{m}: min tracked over recordings {a['min_tracked_fraction']}, "
              f"tip error {a['tip_error_hl']} of the hand length")  # fmt: skip
    if args.diagnose is None:  # the default: the best tracker of each space, where they ran
        diag_methods = [m for m in DIAGNOSED if m in summaries]
    else:
        diag_methods = [m.strip() for m in args.diagnose.split(",") if m.strip()]
    unknown = [m for m in diag_methods if m not in summaries]
    if unknown:
        raise SystemExit(f"--diagnose: no method {unknown[0]!r} ran; ran: {', '.join(summaries)}")
    diagnosis = diagnose(ok, out, diag_methods)
    if diagnosis:
        print("Lost runs: the per-frame target at the truth minus at the estimate (nats, "
              "median over the loss's frames)")  # fmt: skip
        print(format_diagnoses(diagnosis), end="")
    holdout = None
    held_methods = [m.strip() for m in args.holdout_methods.split(",") if m.strip()]
    held_paths = [] if args.quick else heldout_recordings(out)
    if held_methods and held_paths:
        from experiments.loading import select_methods

        held_seeds = list(range(args.holdout_seeds))
        held_cfg = select_methods(
            load_config("robust_tracking", [*overrides, f"seeds={held_seeds}"]), held_methods
        )
        held = run_sweep(held_cfg, out / "holdout", [{"sequence.path": held_paths}],
                         executor=args.executor, workers=args.workers, address=args.address,
                         progress=True)  # fmt: skip
        held_ok = [p for p in held.records if isinstance(p, RunRecord)]
        failed = [*failed, *held.failed]
        h_sum, h_table, h_per, h_names = summarise(held_ok, held_methods)
        holdout = {"recordings": h_names, "seeds": held_seeds, "table": h_table,
                   "per_recording": h_per, "text": format_table(h_sum),
                   "ran": len(held.ran), "runs": len(held.records)}  # fmt: skip
        print(f"held out: {len(h_names)} recordings, seeds {held_seeds}")
        print(holdout["text"], end="")
        print(recording_rows(h_per, h_names), end="")
    if failed:
        print(f"{len(failed)} runs failed, e.g. {failed[0].error}")
    wall = time.perf_counter() - t0
    ran, total = len(res.ran), len(records)
    if holdout is not None:
        ran, total = ran + holdout["ran"], total + holdout["runs"]
    print(f"{ran} runs executed now ({total} in all), {wall:.0f} s; sweep in {out}")
    figures = {"recordings": names, "source": note, "seeds": seeds, "frames": frames,
               "table": table, "per_recording": per, "failed_runs": len(failed),
               "wall_s": wall, "loss_diagnosis": diagnosis}  # fmt: skip
    if holdout is not None:
        figures["holdout"] = {k: holdout[k] for k in ("recordings", "seeds", "table",
                                                      "per_recording")}  # fmt: skip
    if args.json:
        write_json(args.json, figures)
    if not args.no_docs and not args.quick:
        img = args.docs / "images" / "tracked_vs_evals.png"
        evals_plot(table, img)
        section = "\n".join([
            "## Robust tracking (generated)", "",
            f"Recordings: {note}; {len(seeds)} seeds each; {frames or 'full length (<= 300)'} "
            "frames; settings: `experiments/configs/robust_tracking.yaml`; command: "
            "`python benchmarks/robust_tracking.py --workers 2`. Means ± std over recordings "
            "and seeds; *evals/frame* counts every likelihood evaluation (MCMC moves and "
            "partial likelihoods included); lost = 10 frames in a row with the mean fingertip "
            "error above 10 % of the hand length; *tracked* = frames before the loss.", "",
            text,
            "Per recording: tracked fraction, mean over seeds (lost runs).", "",
            recording_table(per, names),
            "Worst recording and tip error relative to the hand length: " + "; ".join(
                f"{m} {100 * (a['min_tracked_fraction'] or 0):.0f} %, "
                f"{100 * (a['tip_error_hl'] or float('nan')):.1f} %"
                for m, a in table.items()) + ".", "",
            "![tracked fraction against evaluations per frame](images/tracked_vs_evals.png)",
            *([] if not diagnosis else [
                "", "Why the lost runs of " + ", ".join(f"`{m}`" for m in diag_methods)
                + " were lost (`experiments.loss_diagnosis`): over the frames that define "
                "the loss, the method's per-frame target (image terms and potentials) at "
                "the truth minus at its estimate, median in nats (positive: the truth "
                "scores higher); *image terms* alone; *prior* the potentials' share; "
                "*image, exact truth* the image terms at the exact 20-joint truth in the "
                "joint space. Verdict: `search` the truth scores higher, so the sampler "
                "missed it; `prior` the image prefers the truth and the potentials outweigh "
                "it; `representation` only the exact truth beats the estimate on the image; "
                "`image` the image terms prefer the wrong pose even over the exact truth.",
                "", format_diagnoses(diagnosis).rstrip("\n")]),
            *([] if holdout is None else [
                "", f"**Held out.** {', '.join(f'`{m}`' for m in held_methods)} with the same "
                f"settings on the {len(holdout['recordings'])} other test-subject recordings "
                "(every one but the eight above and the four shipped excerpts, which were "
                f"used while designing the trackers), {len(holdout['seeds'])} seeds each "
                "(`--holdout-methods`, `--holdout-seeds`):", "",
                holdout["text"].rstrip("\n"), "",
                "Per held-out recording: tracked fraction, mean over seeds (lost runs).", "",
                recording_rows(holdout["per_recording"], holdout["recordings"]).rstrip("\n"),
            ]),
        ])  # fmt: skip
        print(f"wrote {_write_section(args.docs, section, BEGIN, END)} and {img}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
