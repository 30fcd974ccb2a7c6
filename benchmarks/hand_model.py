"""Throughput of the articulated hand model: forward kinematics + rasterisation.

For N = 100, 1000, 10000 random hand poses (joint angles uniform within the limits, random
translation, in-plane rotation and scale) at 320x240, times

* ours: ``ArticulatedModel.project`` (vectorised over poses) + ``render_labels`` (row spans,
  no loop over poses or pixels), in blocks of at most 1000 poses so memory stays bounded;
* the reference: the straightforward per-pose implementation measured in the same run,
  ``hand.testing.project_reference`` + ``render_labels_reference`` (a Python loop over
  poses and links, one ``skimage.draw.polygon`` per link, a depth buffer). Its cost is linear
  in N, so for large N it is timed on a subsample of poses and scaled per pose (printed).

Usage: ``python benchmarks/hand_model.py [--quick] [--json PATH]``. With ``--json`` it
writes ``speedup_vs_reference`` ({N: reference time / our time}) and ``poses_per_s``
({N: our poses per second}), plus the split into FK and rasterisation.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from functools import partial
from pathlib import Path

import numpy as np

from hand.model.cardboard import cardboard_hand
from hand.model.kinematics import ArticulatedModel
from hand.model.render import render_labels, silhouette_area
from hand.testing import project_reference, render_labels_reference

SHAPE = (240, 320)
BLOCK = 1000


def random_poses(model: ArticulatedModel, n: int, rng: np.random.Generator):
    q = rng.uniform(model.lower, model.upper, (n, model.n_joints))
    pose = np.column_stack([
        rng.uniform(120, 200, n), rng.uniform(100, 140, n),
        rng.uniform(-0.6, 0.6, n), rng.uniform(0.8, 1.2, n),
    ])  # fmt: skip
    return q, pose


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def ours(model, q, pose, part: str = "all") -> None:
    for a in range(0, q.shape[0], BLOCK):
        proj = model.project(q[a : a + BLOCK], pose[a : a + BLOCK])
        if part == "all":
            render_labels(proj, SHAPE)


def area_only(model, q, pose) -> None:
    for a in range(0, q.shape[0], BLOCK):
        silhouette_area(model.project(q[a : a + BLOCK], pose[a : a + BLOCK]), SHAPE)


def reference(model, q, pose, part: str = "all") -> None:
    proj = project_reference(model, q, pose)
    if part == "all":
        render_labels_reference(proj, SHAPE)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small smoke run")
    ap.add_argument("--json", type=Path, help="write the figures to this JSON file")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    sizes = (20, 100) if args.quick else (100, 1000, 10000)
    ref_cap = 20 if args.quick else 500
    repeats = 1 if args.quick else 3
    model = ArticulatedModel(cardboard_hand())
    rng = np.random.default_rng(args.seed)
    ours(model, *random_poses(model, 10, rng))  # warm-up
    rows = []
    for n in sizes:
        q, pose = random_poses(model, n, rng)
        m = min(n, ref_cap)
        t_ours = best_of(partial(ours, model, q, pose), repeats)
        t_fk = best_of(partial(ours, model, q, pose, "fk"), repeats)
        t_area = best_of(partial(area_only, model, q, pose), repeats)
        t_ref = best_of(partial(reference, model, q[:m], pose[:m]), 1) * n / m
        t_ref_fk = best_of(partial(reference, model, q[:m], pose[:m], "fk"), 1) * n / m
        rows.append(dict(n=n, ref_poses=m, ours=t_ours, fk=t_fk, area=t_area, ref=t_ref,
                         ref_fk=t_ref_fk))  # fmt: skip
    print(f"hand model FK + rasterisation, {SHAPE[1]}x{SHAPE[0]}, {model.n_links} links, "
          f"{model.n_joints} joints ({platform.processor() or platform.machine()})")  # fmt: skip
    head = (
        f"{'N':>6} {'ours s':>9} {'poses/s':>10} {'ref s':>9} {'ref timed on':>12} "
        f"{'speedup':>8} {'FK speedup':>10} {'raster speedup':>14} {'area-only s':>11}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        raster, ref_raster = r["ours"] - r["fk"], r["ref"] - r["ref_fk"]
        print(f"{r['n']:>6} {r['ours']:>9.4f} {r['n'] / r['ours']:>10.0f} {r['ref']:>9.3f} "
              f"{r['ref_poses']:>12} {r['ref'] / r['ours']:>7.1f}x {r['ref_fk'] / r['fk']:>9.1f}x "
              f"{ref_raster / max(raster, 1e-12):>13.1f}x {r['area']:>11.4f}")  # fmt: skip
    out = {
        "benchmark": "hand_model",
        "image_shape": list(SHAPE),
        "quick": args.quick,
        "speedup_vs_reference": {str(r["n"]): r["ref"] / r["ours"] for r in rows},
        "poses_per_s": {str(r["n"]): r["n"] / r["ours"] for r in rows},
        "reference_poses_per_s": {str(r["n"]): r["n"] / r["ref"] for r in rows},
        "fk_speedup_vs_reference": {str(r["n"]): r["ref_fk"] / r["fk"] for r in rows},
        "silhouette_area_poses_per_s": {str(r["n"]): r["n"] / r["area"] for r in rows},
        "reference_timed_on_poses": {str(r["n"]): r["ref_poses"] for r in rows},
    }
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
