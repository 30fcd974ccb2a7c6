"""Choosing the likelihood temperature by the coverage of the truth.

Edge points and silhouette pixels are strongly correlated, so the raw edge + silhouette log
likelihood is over-confident: one particle set's values span hundreds of nats and the
posterior collapses onto one hypothesis. ``temperature: T`` divides it (and so the number of
effectively independent measurements). A well-calibrated posterior covers the truth at its
nominal rate: this benchmark tracks rendered test-subject motion with one method of
``experiments/configs/robust_tracking.yaml`` (default ``recommended``) at several
temperatures and reports, per temperature, how often the posterior's central 90 % interval
of each fingertip coordinate (weighted 5 % and 95 % quantiles over the particles, per frame)
contains the true fingertip, the mean interval width, and the tracking figures.

Coverage near 0.9 means the spread is honest; far below, the filter is over-confident (its
spread says nothing about its error). The recommended temperature is the one whose coverage
is closest to 0.9 among those that still track (mean tracked fraction >= 0.95).

Usage::

    python benchmarks/likelihood_temperature.py                       # T = 1 2 4 8 16
    python benchmarks/likelihood_temperature.py --temperatures 1,4 --frames 60 --json t.json
    python benchmarks/likelihood_temperature.py --quick                # smoke run (seconds)

``--json`` keys: ``temperatures`` (list) and per temperature ``coverage90``,
``interval_width_px``, ``tracked_fraction``, ``mean_tip_error_px``, ``evals_per_frame``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments.loading import load_config, select_methods  # noqa: E402
from experiments.metrics import fingertips, lost_at_frame, tracked_fraction  # noqa: E402
from experiments.runner import build_filter  # noqa: E402
from experiments.scene import build_scene  # noqa: E402

CONFIG = ROOT / "experiments" / "configs" / "robust_tracking.yaml"
FIXTURES = ("s6_harness_tied_t1", "s6_scissors_t1", "s7_screwdriver_t2", "s7_zip_tie_t1")


def weighted_quantiles(
    values: np.ndarray, weights: np.ndarray, qs: tuple[float, ...]
) -> np.ndarray:
    """Weighted quantiles over the leading (particle) axis: ``(N, ...) -> (len(qs), ...)``.

    The lowest value whose cumulative weight reaches ``q`` (the inverse of the weighted
    empirical distribution function).
    """
    order = np.argsort(values, axis=0)
    v = np.take_along_axis(values, order, axis=0)
    w = np.broadcast_to(weights.reshape((-1,) + (1,) * (values.ndim - 1)), values.shape)
    cw = np.cumsum(np.take_along_axis(w, order, axis=0), axis=0)
    cw = cw / cw[-1:]
    out = []
    for q in qs:
        idx = np.minimum((cw < q).sum(axis=0, keepdims=True), values.shape[0] - 1)
        out.append(np.take_along_axis(v, idx, axis=0)[0])
    return np.stack(out)


def run_one(config: Any, method: str, temperature: float, seed: int) -> dict[str, Any]:
    """Track one sequence; coverage of the 90 % fingertip intervals and tracking figures."""
    cfg = config.model_copy(deep=True)
    m = cfg.method(method)
    m.likelihood.params = {**m.likelihood.params, "temperature": float(temperature)}
    scene = build_scene(cfg)
    model, hand_length, seq = scene.model, scene.hand_length, scene.sequence
    pf, space, _ = build_filter(scene, m, seed)
    truth = fingertips(model, seq.truth_angles, seq.truth_pose)  # (T, F, 2)
    inside, width, err, evals = [], [], [], []

    def record(t: int, ps: Any, diag: Any) -> None:
        theta, pose = space.to_render(ps.states)
        tips = fingertips(model, theta, pose)  # (N, F, 2)
        lo, hi = weighted_quantiles(tips, ps.weights, (0.05, 0.95))
        inside.append(((truth[t] >= lo) & (truth[t] <= hi)).mean())
        width.append(float((hi - lo).mean()))
        # the tracking figures from the mean state, as the runner and the results table
        mean_tips = fingertips(model, *space.to_render(ps.mean[None]))[0]
        err.append(float(np.linalg.norm(mean_tips - truth[t], axis=-1).mean()))
        evals.append(diag.n_likelihood_evals)

    pf.run(seq.observations, callback=record)
    thr = cfg.metrics.lost_fraction * hand_length * seq.scale
    tip = np.asarray(err)
    lost = lost_at_frame(tip, thr, cfg.metrics.lost_run)
    return {
        "coverage90": float(np.mean(inside)),
        "interval_width_px": float(np.mean(width)),
        "tracked_fraction": tracked_fraction(lost, tip.size),
        "mean_tip_error_px": float(tip.mean()),
        "evals_per_frame": float(np.mean(evals[1:])) if len(evals) > 1 else float(evals[0]),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the temperature sweep; see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", type=Path, default=CONFIG)
    ap.add_argument("--method", default="recommended")
    ap.add_argument("--temperatures", default="1,2,4,8,16")
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--sequences", default=",".join(FIXTURES),
                    help="shipped fixture names or trajectory CSV paths")  # fmt: skip
    ap.add_argument("--quick", action="store_true", help="smoke run: 1 sequence, 8 frames")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    temps = [float(t) for t in args.temperatures.split(",")]
    seqs = [s.strip() for s in args.sequences.split(",") if s.strip()]
    frames = args.frames
    if args.quick:
        temps, seqs, frames = temps[:2], seqs[:1], 8
    base = select_methods(load_config(args.config), [args.method])
    results: dict[str, dict[str, float]] = {}
    for t in temps:
        rows = []
        for s in seqs:
            path = s if s.endswith(".csv") else f"package://hand/data/trajectories/{s}.csv"
            cfg = base.model_copy(deep=True)
            cfg.sequence.path = path
            cfg.sequence.n_frames = frames
            for seed in range(args.seeds):
                rows.append(run_one(cfg, args.method, t, seed))
        results[f"{t:g}"] = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
    print(f"method {args.method!r}, {len(seqs)} sequence(s) x {args.seeds} seed(s), "
          f"{frames} frames each\n")  # fmt: skip
    print("| temperature | coverage of 90 % tip intervals | interval width (px) | tracked | "
          "tip err (px) | evals/frame |\n|---|---|---|---|---|---|")  # fmt: skip
    for t, r in results.items():
        print(f"| {t} | {r['coverage90']:.3f} | {r['interval_width_px']:.1f} | "
              f"{r['tracked_fraction']:.3f} | {r['mean_tip_error_px']:.2f} | "
              f"{r['evals_per_frame']:.0f} |")  # fmt: skip
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"temperatures": temps, **results}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
