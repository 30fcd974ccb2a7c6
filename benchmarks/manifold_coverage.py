"""Does natural articulation lie on the union of segments between basis configurations?

The paper's claim, measured on the real CyberGlove recordings: models are learned on the
training subjects (1-5) and every frame of the test subjects (6-7, 30 Hz) is compared, in
degrees of joint angle RMS over the 20 joints (after mapping back to joint angles), with

1. the nearest basis configuration,
2. the nearest manifold segment (learned graph, and complete graph),
3. the k-D PCA subspace itself (the floor for 1 and 2),

for M in {8, 16, 28, 64} and both basis methods (k-means; finger-state rule, which has only
32 states with 2 levels per finger, so M = 64 uses 3 levels). Training frames are measured
too, as the in-sample reference. The speed line compares the vectorised nearest-manifold
search with a per-edge loop measured in the same run.

Usage::

    python benchmarks/manifold_coverage.py                  # full run, writes docs/
    python benchmarks/manifold_coverage.py --quick --json out.json
    python benchmarks/manifold_coverage.py --docs docs      # choose where the docs go

The data folder is ``$HANDSMC_SHARED_DATA``, else ``../shared/data/real_glove`` beside the
clone (``--shared`` overrides; see :mod:`experiments.shared_data`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments.shared_data import shared_data_dir  # noqa: E402
from hand.model.joints import N_JOINTS  # noqa: E402
from hand.motion import manifolds  # noqa: E402
from hand.motion.glove import load_split  # noqa: E402
from hand.motion.natural_motion import DEFAULT_SETTINGS, NaturalMotionModel, fit_pca, learn  # noqa: E402

M_VALUES = (8, 16, 28, 64)
METHODS = ("kmeans", "finger_state")
THRESHOLDS = (5.0, 10.0)
SEED = DEFAULT_SETTINGS["seed"]


def _rms(distance: np.ndarray) -> np.ndarray:
    """Euclidean distance over the 20 joints -> RMS per joint (degrees)."""
    return distance / np.sqrt(N_JOINTS)


def _stats(rms: np.ndarray) -> dict[str, float]:
    out = {"median": float(np.median(rms))}
    for t in THRESHOLDS:
        out[f"within_{t:g}"] = float(np.mean(rms <= t))
    return out


def coverage(model: NaturalMotionModel, theta: np.ndarray) -> dict[str, dict[str, float]]:
    """Distances (deg RMS) of joint-angle frames to the model's bases, manifolds, subspace.

    The distance in joint space to a point of the subspace splits into the residual off the
    subspace and the in-subspace distance (orthonormal axes), so it is computed exactly as
    ``hypot(residual, in-subspace distance)``; mapping the nearest point back with
    ``to_joint_angles`` and measuring in joint space gives the same value.
    """
    x = model.to_configuration(theta)
    residual = model.distance_to_subspace(theta)
    _, d_basis = model.nearest_basis(x)
    d_learned = model.nearest_manifold(x)[3]
    complete = manifolds.graph_edges(manifolds.complete_graph(model.n_bases))
    d_complete = manifolds.nearest_manifold(x, model.bases, complete)[3]
    return {
        "basis": _stats(_rms(np.hypot(residual, d_basis))),
        "manifold_learned": _stats(_rms(np.hypot(residual, d_learned))),
        "manifold_complete": _stats(_rms(np.hypot(residual, d_complete))),
        "subspace": _stats(_rms(residual)),
    }


def _loop_nearest(x: np.ndarray, bases: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Baseline: one pass per edge (points vectorised), keeping the running minimum."""
    best = np.full(x.shape[0], np.inf)
    for i, j in edges:
        d = bases[j] - bases[i]
        t = np.clip((x - bases[i]) @ d / (d @ d), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(x - bases[i] - t[:, None] * d, axis=1))
    return best


def speed(model: NaturalMotionModel, x: np.ndarray, repeats: int) -> dict[str, float]:
    """Vectorised nearest-manifold search vs a per-edge loop, complete graph of the model."""
    edges = manifolds.graph_edges(manifolds.complete_graph(model.n_bases))
    timings = {}
    for name, fn in (
        ("vectorised", lambda: manifolds.nearest_manifold(x, model.bases, edges)[3]),
        ("per_edge_loop", lambda: _loop_nearest(x, model.bases, edges)),
    ):
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            out = fn()
            best = min(best, time.perf_counter() - t0)
        timings[name] = best
        timings[f"{name}_result"] = out
    if not np.allclose(timings["vectorised_result"], timings["per_edge_loop_result"], atol=1e-6):
        raise AssertionError("vectorised and per-edge nearest-manifold distances disagree")
    return {
        "n_points": int(x.shape[0]),
        "n_edges": int(edges.shape[0]),
        "vectorised_s": timings["vectorised"],
        "per_edge_loop_s": timings["per_edge_loop"],
        "speedup_vs_loop": timings["per_edge_loop"] / timings["vectorised"],
    }


def run(shared: str, quick: bool) -> dict:
    """Run the measurement; returns the JSON-ready results."""
    t_start = time.perf_counter()
    split = load_split(shared, rate_hz=DEFAULT_SETTINGS["rate_hz"], limits="clip")
    train, train_report = split["train"]
    test, test_report = split["test"]
    theta_train = np.concatenate([t.angles for t in train])
    theta_test = np.concatenate([t.angles for t in test])
    _, _, variances = fit_pca(theta_train)
    curve = np.cumsum(variances) / variances.sum()
    m_values = (8,) if quick else M_VALUES
    eval_test = theta_test[::10] if quick else theta_test
    eval_train = theta_train[::20] if quick else theta_train
    n_init = 1 if quick else DEFAULT_SETTINGS["n_init"]
    rows = []
    models = {}
    for method in METHODS:
        for m in m_values:
            levels = 3 if (method == "finger_state" and m > 32) else 2
            model = learn(
                train,
                rng=np.random.default_rng(SEED),
                variance=DEFAULT_SETTINGS["variance"],
                n_bases=m,
                basis_method=method,
                graph="learned",
                n_init=n_init,
                levels=levels,
            )
            models[(method, m)] = model
            # How many of the test subjects' moves between nearest bases are learned edges?
            labels = [model.nearest_basis(model.to_configuration(t.angles))[0] for t in test]
            moves = manifolds.transition_counts(labels, m)
            learned_mask = np.zeros((m, m), dtype=bool)
            learned_mask[model.edges[:, 0], model.edges[:, 1]] = True
            learned_mask |= learned_mask.T
            n_moves = int(np.triu(moves, 1).sum())
            on_learned = int(np.triu(moves * learned_mask, 1).sum())
            rows.append(
                {
                    "method": method,
                    "M": m,
                    "levels": levels if method == "finger_state" else None,
                    "k": model.n_components,
                    "n_edges_learned": int(model.edges.shape[0]),
                    "n_edges_complete": m * (m - 1) // 2,
                    "test_moves": n_moves,
                    "test_moves_on_learned_edges": on_learned / max(n_moves, 1),
                    "test": coverage(model, eval_test),
                    "train": coverage(model, eval_train),
                }
            )
    ref = models[("kmeans", 8 if quick else 28)]
    x_speed = ref.to_configuration(eval_test[: 2000 if quick else None])
    # Per test subject: largest difference of its mean posture from the training mean.
    offsets = {
        str(subj): float(
            np.abs(
                np.concatenate([t.angles for t in test if t.subject == subj]).mean(0)
                - theta_train.mean(0)
            ).max()
        )
        for subj in sorted({t.subject for t in test})
    }
    results = {
        "k": int(ref.n_components),
        "test_mean_posture_offset_max_deg": offsets,
        "variance_target": DEFAULT_SETTINGS["variance"],
        "explained_variance_curve": [float(c) for c in curve],
        "k_for_90": int(np.searchsorted(curve, 0.90) + 1),
        "k_for_95": int(np.searchsorted(curve, 0.95) + 1),
        "n_train_frames": int(theta_train.shape[0]),
        "n_test_frames": int(theta_test.shape[0]),
        "n_test_frames_evaluated": int(eval_test.shape[0]),
        "rate_hz": DEFAULT_SETTINGS["rate_hz"],
        "cleaning": {"train": train_report.model_dump(), "test": test_report.model_dump()},
        "quick": quick,
        "rows": rows,
        "speed": speed(ref, x_speed, repeats=1 if quick else 3),
    }
    results["seconds"] = time.perf_counter() - t_start
    return results


def format_table(results: dict, split: str = "test") -> str:
    """Markdown table of the coverage figures for ``split`` ("test" or "train")."""
    head = (
        "| bases | M | learned edges | to basis: median / <=5 / <=10 "
        "| to manifold (learned graph) | to manifold (complete graph) | to PCA subspace |\n"
        "|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for r in results["rows"]:
        c = r[split]
        name = r["method"] if r["levels"] in (None, 2) else f"{r['method']} ({r['levels']} levels)"

        def cell(s: dict) -> str:
            return f"{s['median']:.1f} / {100 * s['within_5']:.0f} % / {100 * s['within_10']:.0f} %"

        lines.append(
            f"| {name} | {r['M']} | {r['n_edges_learned']} | {cell(c['basis'])} "
            f"| {cell(c['manifold_learned'])} | {cell(c['manifold_complete'])} "
            f"| {cell(c['subspace'])} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shared", default=str(shared_data_dir()))
    ap.add_argument("--json", type=Path, help="write the figures to this JSON file")
    ap.add_argument("--quick", action="store_true", help="small smoke run (M = 8, subsampled)")
    ap.add_argument(
        "--docs",
        type=Path,
        default=None,
        help="write natural_motion.md and images/ here (default: docs/ unless --quick)",
    )
    args = ap.parse_args(argv)
    results = run(args.shared, args.quick)
    print(
        f"train frames {results['n_train_frames']}, test frames {results['n_test_frames']} "
        f"(evaluated {results['n_test_frames_evaluated']}), k = {results['k']} "
        f"(90 %: {results['k_for_90']}, 95 %: {results['k_for_95']})"
    )
    print("\nTest subjects 6-7, distance in degrees RMS over 20 joints:")
    print(format_table(results, "test"))
    print("\nTraining subjects 1-5 (in-sample reference):")
    print(format_table(results, "train"))
    sp = results["speed"]
    print(
        f"\nnearest manifold, {sp['n_points']} points x {sp['n_edges']} edges: vectorised "
        f"{sp['vectorised_s'] * 1e3:.1f} ms, per-edge loop {sp['per_edge_loop_s'] * 1e3:.1f} ms "
        f"(speed-up x{sp['speedup_vs_loop']:.1f})"
    )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    docs = args.docs if args.docs is not None else (None if args.quick else ROOT / "docs")
    if docs is not None:
        from benchmarks.natural_motion_docs import write_docs

        write_docs(results, docs)
        print(f"\nwrote {docs / 'natural_motion.md'} and plots in {docs / 'images'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
