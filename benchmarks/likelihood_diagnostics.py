"""Does the true pose win? The likelihood's settings on rendered frames of real motion.

For each shipped test-subject trajectory (:func:`hand.list_fixture_trajectories`), frames
are rendered exactly as ``handsmc demo`` renders them (its ``sequence.render`` settings and
observation pipeline). On every ``--stride``-th frame the combined edge + silhouette log
likelihood of the true state is compared with

* ``wrong``: the estimates of a tracker that lost the hand (the demo's ``manifold_is``
  method run with the *paper* settings below; every frame whose fingertip error exceeds
  the demo's loss threshold, 10 % of the hand length),
* ``pert10`` / ``pert20``: random joint-angle perturbations of the truth of 10 and 20 deg
  RMS (clipped to the joint limits; the global pose kept),

for each setting of the likelihood:

``paper``
    The previous defaults: the paper's edge form ``log(1 + C sum_m exp(.))`` without the
    per-point constant, ``C = 1 / (sqrt(2 pi) sigma_e 0.8 lambda)`` with a fixed ``lambda =
    0.1``, and the paper's area term (``sigma_a = 500`` px^2).
``ratio+area``
    The edge term as a likelihood ratio against clutter (``form="ratio"``, ``P_d = 0.9``,
    ``lambda`` estimated per frame) with the paper's area term.
``ratio+pixels``
    The current defaults: the ratio edge term and the per-pixel symmetric difference
    (``mode="pixels"``, 0.05 nats per pixel).

Printed per setting: the fraction of comparisons the truth wins, and the median log
likelihood gap (truth minus the other; positive = truth better).

Usage::

    python benchmarks/likelihood_diagnostics.py [--quick] [--stride 10] [--json PATH]

``--json`` writes ``{setting: {kind: {"win_rate", "median_gap", "n"}}}`` with kind in
``wrong``, ``pert10``, ``pert20``, plus ``"edge_density"`` (mean fraction of edge pixels of
the observations, the ``lambda`` that ``clutter="auto"`` uses) and ``"n_frames"``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from experiments.loading import load_config, select_methods  # noqa: E402
from experiments.runner import run_single  # noqa: E402
from experiments.scene import cached_scene  # noqa: E402
from hand.model.joints import clip_to_limits  # noqa: E402
from hand.motion.fixtures import list_fixture_trajectories  # noqa: E402
from hand.tracking.combined import CombinedLikelihood  # noqa: E402
from hand.tracking.edge import EdgeLikelihood  # noqa: E402
from hand.tracking.silhouette import SilhouetteLikelihood  # noqa: E402
from hand.tracking.state_space import StateSpace  # noqa: E402

#: name -> (EdgeLikelihood kwargs, SilhouetteLikelihood kwargs)
SETTINGS: dict[str, tuple[dict, dict]] = {
    "paper": (
        {"form": "paper", "detection": 0.2, "clutter": 0.1},  # C = 1/(sqrt(2pi) 2 * 0.8 * 0.1)
        {"mode": "area", "sigma_a": 500.0},
    ),
    "ratio+area": ({}, {"mode": "area", "sigma_a": 500.0}),
    "ratio+pixels": ({}, {}),
}
KINDS = ("wrong", "pert10", "pert20")


def _likelihood_overrides(edge: dict, sil: dict) -> list[str]:
    base = "methods.manifold_is.likelihood.params"
    out = [f"{base}.edge.{k}={v}" for k, v in edge.items()]
    return out + [f"{base}.silhouette.{k}={v}" for k, v in sil.items()]


def diagnose(
    trajectories: list[str], n_frames: int, stride: int, n_pert: int, seed: int = 0
) -> dict:
    """Win rates and gaps of every setting on every trajectory (see the module notes)."""
    rng = np.random.default_rng(seed)
    gaps = {s: {k: [] for k in KINDS} for s in SETTINGS}
    density = []
    frames_used = 0
    for name in trajectories:
        over = [f"sequence.path=package://hand/data/trajectories/{name}.csv",
                f"sequence.n_frames={n_frames}", "seeds=[0]"]  # fmt: skip
        cfg = load_config("demo", overrides=over + _likelihood_overrides(*SETTINGS["paper"]))
        scene = cached_scene(cfg)
        seq, model, hand_length = scene.sequence, scene.model, scene.hand_length
        space = StateSpace.joint_space(model.joint_names)
        run = run_single(select_methods(cfg, ["manifold_is"])).frames
        threshold = cfg.metrics.lost_fraction * hand_length
        liks = {
            s: CombinedLikelihood([(EdgeLikelihood(model, space, **e), 1.0),
                                   (SilhouetteLikelihood(model, space, **a), 1.0)])
            for s, (e, a) in SETTINGS.items()
        }  # fmt: skip
        for t in range(0, seq.n_frames, stride):
            obs = seq.observations[t]
            density.append(float(obs.edges.mean()))
            frames_used += 1
            theta, pose = seq.truth_angles[t], seq.truth_pose[t]
            states = {"truth": space.from_render(theta[None], pose[None])}
            if run.tip_error[t] > threshold:
                states["wrong"] = space.from_render(
                    run.estimate_angles[t][None], run.estimate_pose[t][None]
                )
            for rms, kind in ((10.0, "pert10"), (20.0, "pert20")):
                d = rng.standard_normal((n_pert, theta.size))
                d *= rms / np.sqrt((d**2).mean(axis=1, keepdims=True))
                ang = clip_to_limits(theta + d)
                states[kind] = space.from_render(ang, np.repeat(pose[None], n_pert, axis=0))
            keys = list(states)
            stacked = np.concatenate([states[k] for k in keys])
            sizes = np.cumsum([0] + [states[k].shape[0] for k in keys])
            for s, lik in liks.items():
                score = lik.log_likelihood(stacked, obs)
                for i, k in enumerate(keys[1:], start=1):
                    gaps[s][k].extend((score[0] - score[sizes[i] : sizes[i + 1]]).tolist())
    out: dict = {"n_frames": frames_used, "edge_density": float(np.mean(density))}
    for s in SETTINGS:
        out[s] = {}
        for k in KINDS:
            g = np.asarray(gaps[s][k])
            out[s][k] = {
                "win_rate": float(np.mean(g > 0)) if g.size else None,
                "median_gap": float(np.median(g)) if g.size else None,
                "n": int(g.size),
            }
    return out


def _fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small smoke run")
    ap.add_argument("--stride", type=int, default=10, help="use every stride-th frame")
    ap.add_argument("--json", type=Path, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    if args.quick:
        trajectories, n_frames, stride, n_pert = list(list_fixture_trajectories())[:1], 12, 6, 4
    else:
        trajectories, n_frames, stride, n_pert = list(list_fixture_trajectories()), 300, 0, 20
        stride = args.stride
    res = diagnose(trajectories, n_frames, stride, n_pert)
    print(f"{res['n_frames']} frames of {len(trajectories)} trajectories; mean edge-pixel "
          f"density {res['edge_density']:.3f} (the lambda of clutter='auto')")  # fmt: skip
    print("truth wins (fraction) / median log-lik gap truth - other")
    head = "| setting | " + " | ".join(f"{k} wins | {k} gap | {k} n" for k in KINDS) + " |"
    print(head)
    print("|---" * (1 + 3 * len(KINDS)) + "|")
    for s in SETTINGS:
        cells = []
        for k in KINDS:
            r = res[s][k]
            cells += [_fmt(r["win_rate"], ".2f"), _fmt(r["median_gap"], ".1f"), str(r["n"])]
        print(f"| {s} | " + " | ".join(cells) + " |")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
