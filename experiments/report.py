"""Summaries, tables and plots of runs and sweeps.

``summary.json`` holds, per method, the :data:`experiments.metrics.SUMMARY_KEYS` per seed and
aggregated over seeds; ``report.md`` holds what happened (which methods held the track, which
lost it and at which frame, whether they recovered, whether the weights degenerated), the
ranking, the table; plots show the fingertip error and the ESS per frame of every method,
and (in sweeps over N) the tracked fraction against N.
"""

from __future__ import annotations

import csv
import io
import math
import warnings
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.io import atomic_path, atomic_write_text, write_json
from experiments.metrics import DEGENERATE_ESS, aggregate_runs, is_degenerate, rank_key
from experiments.records import RunFailure, RunOutcome, RunRecord

__all__ = [
    "method_summaries",
    "format_table",
    "format_smoothing_table",
    "write_run_report",
    "plot_per_frame",
    "write_sweep_report",
    "plot_tracked_vs_n",
    "rank_methods",
    "ranked_methods",
    "describe_outcomes",
    "RANKING",
    "WHY_PAGE",
]

#: The one criterion that orders methods (and picks the "best" and "worst" overlays).
RANKING = (
    "methods are ranked by the mean fingertip error over all frames with truth, lower first "
    "(the area under each curve of error_vs_frame.png), then by the mean joint-angle error"
)

#: Where the documentation explains why trackers lose the hand.
WHY_PAGE = "the Results page of the documentation (docs/results.md, section 'Why')"
#: How to ask why a run was lost (experiments.loss_diagnosis).
DIAGNOSE_HINT = (
    "`handsmc diagnose` on this folder tells, per lost run, whether the search or the target "
    "failed"
)


def _fmt(v: Any, spec: str = ".2f", pct: bool = False) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if pct:
        return f"{100.0 * v:.1f} %"
    return format(v, spec) if isinstance(v, int | float) else str(v)


def method_summaries(records: Sequence[RunOutcome]) -> dict[str, dict[str, Any]]:
    """``{method: {"per_seed": {run: summary}, "aggregate": {...}, ...}}`` from run records.

    A run is keyed by its seed (``"0"``) when all records share one sequence, and by
    sequence and seed (``"s6_scissors_t1/0"``) when they span several, so that runs of
    different sequences never overwrite each other; the aggregate is over all of them.
    Failed runs appear under ``"failed"`` with their error; they are left out of the
    aggregate.
    """
    # a failed run's sequence is not known (None): with failures, runs are keyed by both
    names = {(r.sequence or {}).get("name") for r in records}

    def run_key(r: RunOutcome) -> str:
        if len(names) <= 1:
            return str(r.seed)
        return f"{(r.sequence or {}).get('name')}/{r.seed}"

    out: dict[str, dict[str, Any]] = {}
    for r in records:
        m = out.setdefault(r.method, {"per_seed": {}, "failed": {}})
        key = run_key(r)
        if key in m["per_seed"] or key in m["failed"]:
            raise ValueError(f"two runs of method {r.method!r} share the key {key!r}")
        if isinstance(r, RunRecord):
            m["per_seed"][key] = r.summary.to_dict()
            m.setdefault("state_space", r.state_space)
            m.setdefault("weighting", r.weighting)
        else:
            m["failed"][key] = r.error
    for m in out.values():
        m["aggregate"] = aggregate_runs(m["per_seed"]) if m["per_seed"] else None
        if not m["failed"]:
            del m["failed"]
    return out


def rank_methods(summaries: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Methods from best to worst by :data:`RANKING` (:func:`experiments.metrics.rank_key`).

    Methods without any error measured (no truth, or every run failed) come last, in their
    given order.
    """
    return sorted(summaries, key=lambda name: rank_key(summaries[name].get("aggregate")))


def ranked_methods(summaries: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """:func:`rank_methods` restricted to the methods with an error measured."""
    unmeasured = (math.inf, math.inf)
    return [m for m in rank_methods(summaries)
            if rank_key(summaries[m].get("aggregate")) != unmeasured]  # fmt: skip


def _frames_list(frames: Sequence[Any]) -> str:
    return ", ".join(str(int(f)) for f in frames)


def describe_outcomes(
    summaries: Mapping[str, Mapping[str, Any]], sequence: Mapping[str, Any] | None = None
) -> list[str]:
    """Plain sentences saying what happened to each method, then an overall line.

    Which methods held the track and which lost it (at which frame, in how many runs), how
    many frames came back within the threshold after the loss, and whether the weights
    degenerated (ESS below 2 on most frames: a greedy search).
    """
    seq = sequence or {}
    thr = seq.get("threshold_px")
    lines: list[str] = []
    held, lost_at, unmeasured = [], {}, []
    for name, m in summaries.items():
        a = m.get("aggregate")
        if a is None:
            lines.append(f"`{name}` failed in every run (see below).")
            continue
        n_runs, T = a["n_seeds"], a.get("n_frames")
        runs_txt = "" if n_runs == 1 else f" in {{k}} of {n_runs} runs"
        if not a.get("measured"):
            unmeasured.append(name)
            what = (
                "joint-angle error only"
                if a.get("mean_joint_error_deg") is not None
                else ("no error")
            )
            lines.append(
                f"`{name}`: no fingertip ground truth, so tracking was not measured ({what})."
            )
        elif a["n_lost"] == 0:
            held.append(name)
            on = a.get("on_track_fraction")
            lines.append(
                f"`{name}` held the track on all {T} frames" + runs_txt.format(k=n_runs)
                + (f" (fingertip error within {thr:.1f} px on {100 * on:.0f} % of frames)."
                   if on is not None and thr is not None else ".")
            )  # fmt: skip
        else:
            frames = [f for f in a.get("lost_frames") or [] if f is not None]
            lost_at[name] = min(frames) if frames else a.get("lost_at_frame")
            rec = a.get("recovered_frames")
            where = (
                f"frame {_frames_list(frames)}"
                if len(frames) == 1
                else (f"frames {_frames_list(frames)}")
            )
            text = f"`{name}` lost the track at {where} of {T}" + runs_txt.format(k=a["n_lost"])
            if rec is not None:
                text += (
                    f"; afterwards {rec:.0f} frames came back within the threshold"
                    if rec >= 0.5
                    else "; it did not recover"
                ) + (" (mean over runs)" if n_runs > 1 and rec >= 0.5 else "")
            lines.append(text + ".")
        if is_degenerate(a):
            lines.append(
                f"`{name}`: ESS below {DEGENERATE_ESS:g} on "
                f"{100 * a['degenerate_fraction']:.0f} % of frames (median ESS "
                f"{_fmt(a.get('median_ess'), '.1f')} of N = {a['n_particles']}): the filter has "
                "degenerated to a greedy search around one hypothesis."
            )
    measured = [n for n in summaries if n not in unmeasured and summaries[n].get("aggregate")]
    if measured:
        if not held:
            last = max(lost_at.values()) if lost_at else None
            lines.append(
                "**Every method lost the track**"
                + (f" (all by frame {int(last)})." if last is not None else ".")
                + f" Why this happens is explained on {WHY_PAGE}; {DIAGNOSE_HINT}."
            )
        elif lost_at:
            lost_txt = ", ".join(f"{n} (frame {int(f)})" for n, f in lost_at.items())
            lines.append(
                f"**Held the track:** {', '.join(held)}. **Lost it:** {lost_txt}. "
                f"Why trackers lose the hand: {WHY_PAGE}; {DIAGNOSE_HINT}."
            )
        else:
            lines.append(f"**Every method held the track:** {', '.join(held)}.")
    return lines


_COLUMNS = (
    ("method", "method"),
    ("space", "state space"),
    ("N", "N"),
    ("evals", "evals/frame"),
    ("tracked", "tracked"),
    ("lost", "lost at frame"),
    ("on", "on track"),
    ("joint", "joint err (deg)"),
    ("tip", "tip err (px)"),
    ("ess", "median ESS"),
    ("fps", "fps"),
    ("seeds", "runs (lost)"),
)


def format_table(
    summaries: Mapping[str, Mapping[str, Any]], extra: Mapping[str, Mapping[str, Any]] | None = None
) -> str:
    """A Markdown table of aggregated method summaries (mean +- std over seeds).

    ``tracked`` is the fraction of frames before the loss, ``on track`` the fraction of
    frames within the threshold (after a loss too); both are ``-`` without truth.
    """
    header = "| " + " | ".join(h for _, h in _COLUMNS) + " |"
    rule = "|" + "|".join("---" for _ in _COLUMNS) + "|"
    lines = [header, rule]
    for name, m in summaries.items():
        a = m.get("aggregate")
        if a is None:
            err = next(iter((m.get("failed") or {"?": "failed"}).values()))
            lines.append(f"| {name} | failed: {str(err)[:60]} |" + " |" * (len(_COLUMNS) - 2))
            continue

        def pm(key: str, spec: str = ".2f", a: Mapping[str, Any] = a) -> str:
            v, s = a.get(key), a.get(f"{key}_std")
            if v is None:
                return "-"
            return _fmt(v, spec) + (f" ± {_fmt(s, spec)}" if s and a["n_seeds"] > 1 else "")

        tracked = a.get("tracked_fraction")
        tstd = a.get("tracked_fraction_std")
        tracked_txt = _fmt(tracked, pct=True) + (
            f" ± {100 * tstd:.1f}" if tstd and a["n_seeds"] > 1 else ""
        )
        row = [
            name,
            str(m.get("state_space") or "-"),
            str(a.get("n_particles")),
            _fmt(a.get("evals_per_frame"), ".0f"),
            tracked_txt,
            _fmt(a.get("lost_at_frame"), ".0f"),
            _fmt(a.get("on_track_fraction"), pct=True),
            pm("mean_joint_error_deg"),
            pm("mean_tip_error_px"),
            _fmt(a.get("median_ess"), ".1f") + (" (degenerate)" if is_degenerate(a) else ""),
            pm("fps", ".1f"),
            f"{a['n_seeds']} ({a['n_lost']})",
        ]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def format_smoothing_table(summaries: Mapping[str, Mapping[str, Any]]) -> str:
    """The filtered and the smoothed errors of the methods with a ``smoother`` (Markdown).

    Empty when no method has one. Errors are means over frames and runs (``-`` without
    truth); the smoothed estimate of frame ``t`` uses the frames after it too.
    """
    rows = []
    for name, m in summaries.items():
        a = m.get("aggregate") or {}
        kinds = {s.get("smoother") for s in (m.get("per_seed") or {}).values()} - {None}
        if not kinds:
            continue
        rows.append(
            "| " + " | ".join([
                name, ", ".join(sorted(kinds)),
                _fmt(a.get("mean_joint_error_deg")), _fmt(a.get("smoothed_mean_joint_error_deg")),
                _fmt(a.get("mean_tip_error_px")), _fmt(a.get("smoothed_mean_tip_error_px")),
            ]) + " |"
        )  # fmt: skip
    if not rows:
        return ""
    head = (
        "| method | smoother | joint err filtered (deg) | joint err smoothed (deg) "
        "| tip err filtered (px) | tip err smoothed (px) |\n|---|---|---|---|---|---|"
    )
    return "\n".join([head, *rows]) + "\n"


def _savefig(fig: Any, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip("."), dpi=110, bbox_inches="tight")


def _pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend.

    Imported here, not at the top: the backend must be chosen before pyplot is imported,
    and only the plots need it (a process that imports this module for its tables should
    not have its backend changed).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_per_frame(
    records: Sequence[RunOutcome], out_dir: Path, threshold_px: float | None
) -> list[Path]:
    """Fingertip error, joint error and ESS/N per frame, one line per method (mean over seeds).

    Runs without frames (failed, or read back from a sweep's ``result.json``) are left out.
    A plot with nothing to show (no truth: no error) is not written. Returns the written PNG
    paths.
    """
    plt = _pyplot()
    series: dict[str, dict[str, list[np.ndarray]]] = defaultdict(lambda: defaultdict(list))
    for r in records:
        if not isinstance(r, RunRecord) or r.frames is None:
            continue
        for k in ("tip_error", "joint_error", "ess_fraction"):
            series[r.method][k].append(np.asarray(getattr(r.frames, k), dtype=float))
    written = []
    specs = (
        ("tip_error", "fingertip error (px)", "error_vs_frame.png",
         "Fingertip error per frame (mean over runs; lower is better)"),
        ("joint_error", "joint-angle error (deg, RMS)", "joint_error_vs_frame.png",
         "Joint-angle error per frame (RMS over joints, mean over runs)"),
        ("ess_fraction", "ESS / N", "ess_per_frame.png",
         "Effective sample size per frame, as a fraction of N (1/N: one particle)"),
    )  # fmt: skip
    for key, ylabel, fname, title in specs:
        has_data = any(np.isfinite(np.concatenate(d[key])).any() for d in series.values() if d[key])
        if not has_data:
            continue
        fig, ax = plt.subplots(figsize=(8, 3.6))
        ax.set_title(title, fontsize=10)
        for method, d in series.items():
            runs = d[key]
            n = min(len(r) for r in runs)
            stack = np.stack([r[:n] for r in runs])
            if not np.isfinite(stack).any():  # e.g. no truth for real frames
                continue
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # frames where every seed is NaN
                mean = np.nanmean(stack, axis=0)
            ax.plot(np.arange(n), mean, label=method, lw=1.2)
        if key == "tip_error" and threshold_px is not None:
            ax.axhline(threshold_px, color="k", ls="--", lw=0.8, label="lost threshold")
        if key == "ess_fraction":
            ax.set_yscale("log")
        ax.set_xlabel("frame")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8, ncol=2)
        path = out_dir / fname
        _savefig(fig, path)
        plt.close(fig)
        written.append(path)
    return written


def write_run_report(
    out_dir: Path,
    records: Sequence[RunOutcome],
    config_info: Mapping[str, Any],
    plots: bool = True,
    notes: Sequence[str] = (),
    overlays: Mapping[str, str] | None = None,
) -> tuple[dict[str, Any], str]:
    """Write ``summary.json`` and ``report.md`` (and the per-frame plots) of a run.

    ``overlays`` maps the GIF files written in ``out_dir`` to their captions. The summary
    holds ``outcome`` (the sentences of :func:`describe_outcomes`) and ``ranking`` (the
    methods best first, by :data:`RANKING`).

    Returns
    -------
    (summary, table)
        The summary written to ``summary.json`` and the Markdown table.
    """
    summaries = method_summaries(records)
    seq = next((r.sequence for r in records if isinstance(r, RunRecord)), None) or {}
    outcome = describe_outcomes(summaries, seq)
    ranked = ranked_methods(summaries)
    summary = {**config_info, "sequence": seq, "methods": summaries, "outcome": outcome,
               "ranking": ranked, "ranking_criterion": RANKING}  # fmt: skip
    write_json(out_dir / "summary.json", summary)
    table = format_table(summaries)
    smoothing = format_smoothing_table(summaries)  # methods with a smoother: both errors
    if smoothing:
        table = f"{table}\nSmoothed estimates (frame t from later frames too):\n\n{smoothing}"
    images = []
    if plots and any(r.ok for r in records):
        images = plot_per_frame(records, out_dir, seq.get("threshold_px"))
    lines = [f"# {config_info.get('experiment', 'experiment')}", ""]
    if config_info.get("description"):
        lines += [str(config_info["description"]).strip(), ""]
    if seq:
        lines += [
            f"Sequence: {seq.get('name')} ({seq.get('n_frames')} frames, "
            f"source {seq.get('source')}); lost = >= {seq.get('lost_run')} consecutive frames "
            f"with fingertip error > {_fmt(seq.get('threshold_px'), '.1f')} px "
            f"({_fmt(seq.get('lost_fraction'), pct=True)} of the hand length "
            f"{_fmt(seq.get('hand_length_px'), '.0f')} px).",
            "",
        ]
    if seq.get("n_clipped"):
        notes = [
            f"{seq['n_clipped']} joint angles of the input were outside the joint limits and "
            "were clipped (sequence.clip_to_limits)", *notes
        ]  # fmt: skip
    notes = [*(seq.get("notes") or []), *notes]
    lines += ["## What happened", ""]
    lines += [f"- {o}" for o in outcome] + [""]
    if len(ranked) > 1:
        errs = ", ".join(
            f"{m} ({_fmt(summaries[m]['aggregate'].get('mean_tip_error_px'), '.1f')} px)"
            for m in ranked
        )
        lines += [f"Ranking, best first: {errs}; {RANKING}.", ""]
    lines += [table, ""]
    lines += [f"- {n}" for n in notes]
    if notes:
        lines.append("")
    for img in images:
        lines.append(f"![{img.stem}]({img.name})")
    lines.append("")
    for gif, caption in (overlays or {}).items():
        lines += [f"{caption}", "", f"![{Path(gif).stem}]({Path(gif).name})", ""]
    lines.append("Reproduce: `handsmc run config.yaml` in this folder.")
    atomic_write_text(out_dir / "report.md", "\n".join(lines) + "\n")
    return summary, table


def plot_tracked_vs_n(rows: Sequence[Mapping[str, Any]], path: Path) -> Path | None:
    """Tracked fraction (mean over seeds and sequences, with std bars) against N per method."""
    plt = _pyplot()
    by_method: dict[str, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r.get("status") == "ok" and r.get("tracked_fraction") is not None:
            by_method[r["method"]][int(r["n_particles"])].append(float(r["tracked_fraction"]))
    if not any(len(v) > 1 for v in by_method.values()):
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    for method, d in by_method.items():
        ns = sorted(d)
        mean = [np.mean(d[n]) for n in ns]
        std = [np.std(d[n]) for n in ns]
        ax.errorbar(ns, mean, yerr=std, marker="o", capsize=3, label=method)
    ax.set_xscale("log")
    ax.set_title("Tracked fraction against N (mean and std over runs)", fontsize=10)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("number of particles N")
    ax.set_ylabel("tracked fraction")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _savefig(fig, path)
    plt.close(fig)
    return path


def _sweep_rows(specs: Sequence[Any], records: Sequence[RunOutcome]) -> list[dict]:
    rows = []
    for s, r in zip(specs, records, strict=True):
        row: dict[str, Any] = {"key": s.key, "method": s.method, "seed": s.seed}
        row.update({f"grid.{k}": v for k, v in s.point.items()})
        row["status"] = r.status
        summ = r.summary.to_dict() if isinstance(r, RunRecord) else {}
        row["n_particles"] = summ.get("n_particles", s.config["methods"][0]["n_particles"])
        for k in ("tracked_fraction", "lost_at_frame", "mean_joint_error_deg",
                  "mean_tip_error_px", "fps", "n_frames"):  # fmt: skip
            row[k] = summ.get(k)
        row["sequence"] = (r.sequence or {}).get("name")
        row["error"] = r.error if isinstance(r, RunFailure) else ""
        rows.append(row)
    return rows


#: Grid axes a sweep's table aggregates over (or shows in their own columns) rather than
#: naming in the row label (``seeds`` and ``methods`` are aliases the grid accepts).
_AGGREGATED_AXES = ("sequence.path", "seed", "seeds", "method", "methods", "n_particles")


def _axis_values(rows: Sequence[dict[str, Any]]) -> dict[str, dict[Any, str]]:
    """How each labelled grid axis value is shown: a path by its file name, unless two
    different paths of the axis share that name (then in full)."""
    shown: dict[str, dict[Any, str]] = {}
    for k in {k for r in rows for k in r if k.startswith("grid.")}:
        if k[5:] in _AGGREGATED_AXES:
            continue
        values = {str(r[k]) for r in rows if k in r}
        names = {v: Path(v).name if k.endswith("path") else v for v in values}
        unique = len(set(names.values())) == len(values)
        shown[k] = {v: (names[v] if unique else v) for v in values}
    return shown


def _group_label(row: dict[str, Any], shown: dict[str, dict[Any, str]], n: bool = True) -> str:
    """``method (N=..., axis=value, ...)``: one group per method, N and value of every other
    grid axis, so runs that differ only in such an axis stay apart."""
    extra = [f"{k[5:]}={shown[k][str(row[k])]}" for k in sorted(shown) if k in row]
    parts = ([f"N={row['n_particles']}"] if n else []) + extra
    return f"{row['method']} ({', '.join(parts)})" if parts else str(row["method"])


def write_sweep_report(
    out_dir: Path, specs: Sequence[Any], records: Sequence[RunOutcome], config: Any
) -> dict[str, Any]:
    """Write ``results.csv``, ``summary.json`` and ``report.md`` of a sweep folder.

    The table aggregates over seeds (and sequences) per method, N and value of every other
    grid axis; failed runs are listed with their errors.
    """
    rows = _sweep_rows(specs, records)
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    atomic_write_text(out_dir / "results.csv", buf.getvalue())

    shown = _axis_values(rows)
    groups: dict[str, list[RunOutcome]] = defaultdict(list)
    for row, r in zip(rows, records, strict=True):
        groups[_group_label(row, shown)].append(r)
    summaries = {}
    for label, rs in groups.items():
        summaries[label] = method_summaries([r.replace(method=label) for r in rs])[label]
    failed = [r for r in rows if r["status"] != "ok"]
    summary = {
        "experiment": config.name,
        "runs": len(rows),
        "failed": len(failed),
        "groups": summaries,
    }
    write_json(out_dir / "summary.json", summary)
    curve = plot_tracked_vs_n(
        [{**r, "method": _group_label(r, shown, n=False)} for r in rows],
        out_dir / "tracked_vs_n.png",
    )
    lines = [f"# sweep: {config.name}", "", f"{len(rows)} runs, {len(failed)} failed.", ""]
    lines.append(format_table(summaries))
    if curve is not None:
        lines += ["", f"![tracked fraction vs N]({curve.name})"]
    if failed:
        lines += ["", "## failed runs", ""]
        lines += [f"- `{r['key']}` {r['method']} seed={r['seed']}: {r['error']}" for r in failed]
    atomic_write_text(out_dir / "report.md", "\n".join(lines) + "\n")
    return summary
