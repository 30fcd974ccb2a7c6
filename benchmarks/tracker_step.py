"""One full tracker step (propose, render/measure, weight, resample) on a 320x240 frame.

The tracker is the paper's: configuration-space states (the shipped natural-motion model),
the manifold proposal, the Gaussian AX prior and the combined edge + silhouette likelihood
(both terms at their defaults), run by ``smc.ParticleFilter`` (standard weighting, resampling
every frame). Each step starts from an empty ``observation.cache``, so the per-frame
precomputation (the edge tables) is timed too.

Next to it, in the same run: the same step with the likelihood replaced by its
straightforward per-hypothesis Python implementation
(:func:`hand.testing.log_likelihood_reference`), timed on a subset of hypotheses and
scaled per hypothesis; and the largest difference of the two log likelihoods.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/tracker_step.py [--quick] [--json PATH]

``--json`` writes ``steps_per_s``, ``speedup_vs_reference``, ``likelihood_speedup``,
``marginal_steps_per_s``, ``hypotheses_per_s`` (each keyed by N), ``max_abs_loglik_diff``
and ``reference_s_per_hypothesis``.

Before / after the compiled kernels (issue 14)
----------------------------------------------
2 shared cores, one BLAS thread, numpy 2.4, numba 0.68. "Before" is the numpy
implementation of commit 4737929 (``hand/likelihoods.py``, ``hand/kinematics.py``, today in
``hand/tracking/`` and ``hand/model/``), timed
in the same process as "after", alternating call by call (fastest of 7-15 calls, each on a
fresh observation, so the per-frame work is included):

======  ==================  ==================  ==========  ==================
N       likelihood before   likelihood after    speed-up    steps/s bef. / aft.
======  ==================  ==================  ==========  ==================
100     6.66 ms (15,000/s)  2.02 ms (49,500/s)  3.3x        140 / 405
1000    59.8 ms (16,700/s)  11.1 ms (90,100/s)  5.4x        15.8 / 89
3000    179 ms (16,700/s)   28.1 ms (107,000/s) 6.4x        5.1 / 33
5000    316 ms (15,800/s)   52.2 ms (95,800/s)  6.1x        2.8 / 21
======  ==================  ==================  ==========  ==================

This benchmark after (one run): 465 / 86 / 30 / 16 steps/s at N = 100 / 1000 / 3000 /
5000, 48,000 / 69,000 / 107,000 / 106,000 hypotheses/s, 546x-1060x the per-hypothesis
reference step, max |loglik - reference| = 7.4e-13. (At the start of the work the same
command gave 77 / 7.6 / 3.5 / 1.2 steps/s.)

Profile of one likelihood call at N = 3000 (cProfile, 5 calls, ms per call):

==========================================  ======  ==========================  =====
before (numpy)                              ms      after (hand.tracking._kernels)       ms
==========================================  ======  ==========================  =====
occlusion (``covered`` + list comps,        79      ``occlusion_kernel``        15
``_fraction_range``, clips, pairs)
projection (``project``, batched matmul)    24      ``project_kernel`` + wrap   3.4
edge term (response table build, gathers,   ~45     ``edge_kernel``             9.4
``counted``, log1p)
silhouette (quadrature, weighted points)    ~25     ``silhouette_kernel``       4.0
total                                       171                                 34
==========================================  ======  ==========================  =====

What changed: one compiled loop per kernel over hypotheses (no N-sized temporaries); the
coverage clips each overlapping pair's lines branch-free and skips edges that bound no
segment; a point's ``log(1 + C r)`` is computed once per frame and pixel-orientation (on
first use, ~25,000 distinct of ~670,000 counted points at N = 3000) into generation-stamped
scratch re-used between frames, instead of building the full 9.8 MB response table for
every frame; the silhouette blur runs on the silhouette's bounding box (bit-identical).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, before numpy loads its BLAS

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import smc  # noqa: E402
from hand.model.cardboard import cardboard_hand  # noqa: E402
from hand.model.kinematics import ArticulatedModel  # noqa: E402
from hand.model.observation import ObservationPipeline  # noqa: E402
from hand.model.synthetic import SyntheticRenderer  # noqa: E402
from hand.motion.fixtures import DEMO_FIXTURE, load_fixture_trajectory  # noqa: E402
from hand.motion.natural_motion import NaturalMotionModel  # noqa: E402
from hand.testing import log_likelihood_reference  # noqa: E402
from hand.tracking.combined import CombinedLikelihood  # noqa: E402
from hand.tracking.edge import EdgeLikelihood  # noqa: E402
from hand.tracking.priors import GaussianAXPrior  # noqa: E402
from hand.tracking.proposals import ManifoldProposal  # noqa: E402
from hand.tracking.silhouette import SilhouetteLikelihood  # noqa: E402
from hand.tracking.state_space import StateSpace  # noqa: E402

POSE = np.array([160.0, 125.0])


class _Initial:
    """Particles scattered around the true state of the benchmark frame."""

    def __init__(self, centre: np.ndarray, spread: np.ndarray) -> None:
        self.centre, self.spread = centre, spread

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.centre + rng.standard_normal((n, self.centre.size)) * self.spread


def build(seed: int = 0) -> dict:
    """The tracker's plug-ins and one observed frame of real test-subject motion."""
    spec = cardboard_hand()
    model = ArticulatedModel(spec)
    motion = NaturalMotionModel.default()
    space = StateSpace.from_motion_model(motion)
    k = space.articulation_dim
    rng = np.random.default_rng(seed)
    theta = load_fixture_trajectory(DEMO_FIXTURE).angles[150]
    frame = SyntheticRenderer(spec, rng=rng).render(theta, POSE, rng)
    pipeline = ObservationPipeline()
    image = frame.image
    prior = GaussianAXPrior.from_sigmas(space, articulation_sigma=4.0, pose_sigma=3.0)
    proposal = ManifoldProposal.from_model(
        motion, space, sigma=0.05, cov=9.0 * np.eye(k), pose_cov=9.0 * np.eye(2),
        defensive_fraction=0.05,
    )  # fmt: skip
    edge = EdgeLikelihood(model, space)
    silhouette = SilhouetteLikelihood(model, space)
    likelihood = CombinedLikelihood([(edge, 1.0), (silhouette, 1.0)])
    truth = space.from_render(theta[None], POSE[None])[0]
    spread = np.concatenate([[4.0, 4.0], np.full(k, 6.0)])
    return dict(
        space=space, prior=prior, proposal=proposal, likelihood=likelihood, truth=truth,
        initial=_Initial(truth, spread), image=image, pipeline=pipeline,
    )  # fmt: skip


def _observation(parts: dict):
    """A fresh observation of the frame (empty cache: per-frame work is re-done)."""
    return parts["pipeline"].process(parts["image"])


def _time_steps(parts: dict, n: int, steps: int, weighting: str, seed: int) -> float:
    """Fastest seconds of one ``ParticleFilter.step`` (after a first, untimed frame).

    The minimum over repeats, as ``timeit`` reports: on a shared machine the slower repeats
    measure the other processes.
    """
    pf = smc.ParticleFilter(
        initial=parts["initial"], prior=parts["prior"], likelihood=parts["likelihood"],
        proposal=parts["proposal"], n_particles=n, weighting=weighting, ess_threshold=1.0,
        seed=seed,
    )  # fmt: skip
    obs = [_observation(parts) for _ in range(steps + 1)]
    pf.step(obs[0])
    times = []
    for o in obs[1:]:
        t0 = time.perf_counter()
        pf.step(o)
        times.append(time.perf_counter() - t0)
    return float(np.min(times))


def _time_likelihood(parts: dict, states: np.ndarray, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        o = _observation(parts)
        t0 = time.perf_counter()
        parts["likelihood"].log_likelihood(states, o)
        times.append(time.perf_counter() - t0)
    return float(np.min(times))


def run(sizes: list[int], steps: int, ref_subset: int, marginal_sizes: list[int]) -> dict:
    """Measure everything; returns the figures (also printed as a table)."""
    parts = build()
    rng = np.random.default_rng(1)
    lik = parts["likelihood"]
    # reference: per-hypothesis Python, timed on a subset and scaled per hypothesis
    sub = parts["initial"].sample(ref_subset, rng)
    obs = _observation(parts)
    fast = lik.log_likelihood(sub, obs)
    ref_times = []
    for _ in range(3):  # the fastest of 3 repeats, as for the fast path
        t0 = time.perf_counter()
        ref = log_likelihood_reference(lik, sub, obs)
        ref_times.append(time.perf_counter() - t0)
    ref_per_hyp = float(np.min(ref_times)) / ref_subset
    max_diff = float(np.max(np.abs(fast - ref)))

    out: dict = {"steps_per_s": {}, "speedup_vs_reference": {}, "likelihood_speedup": {},
                 "marginal_steps_per_s": {}, "hypotheses_per_s": {}}  # fmt: skip
    rows = []
    for n in sizes:
        step = _time_steps(parts, n, steps, "standard", seed=n)
        states = parts["initial"].sample(n, rng)
        t_lik = _time_likelihood(parts, states, max(1, min(steps, 5)))
        ref_step = step - t_lik + ref_per_hyp * n
        out["steps_per_s"][n] = 1.0 / step
        out["speedup_vs_reference"][n] = ref_step / step
        out["likelihood_speedup"][n] = ref_per_hyp * n / t_lik
        out["hypotheses_per_s"][n] = n / t_lik
        marg = None
        if n in marginal_sizes:
            marg = _time_steps(parts, n, max(1, steps // 3), "marginal", seed=n)
            out["marginal_steps_per_s"][n] = 1.0 / marg
        rows.append((n, step, t_lik, ref_step, marg))
    out["max_abs_loglik_diff"] = max_diff
    out["reference_s_per_hypothesis"] = ref_per_hyp

    print(f"tracker step, 320x240 frame, {parts['space'].dim}-D states "
          f"(config k={parts['space'].articulation_dim}), one thread")  # fmt: skip
    head = (f"{'N':>6} {'step ms':>9} {'steps/s':>9} {'lik ms':>9} {'hyp/s':>9} {'lik %':>6} "
            f"{'ref step s':>11} {'speedup':>8} {'lik spdup':>10} {'marginal/s':>11}")  # fmt: skip
    print(head)
    print("-" * len(head))
    for n, step, t_lik, ref_step, marg in rows:
        m = f"{1.0 / marg:11.2f}" if marg else f"{'-':>11}"
        print(f"{n:6d} {step * 1e3:9.1f} {1 / step:9.2f} {t_lik * 1e3:9.1f} {n / t_lik:9.0f} "
              f"{100 * t_lik / step:6.0f} {ref_step:11.2f} {ref_step / step:8.1f} "
              f"{ref_per_hyp * n / t_lik:10.1f} {m}")  # fmt: skip
    print(f"reference: {ref_per_hyp * 1e3:.2f} ms per hypothesis (timed on {ref_subset}); "
          f"max |loglik - reference| = {max_diff:.3g}")  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small smoke run")
    ap.add_argument("--json", type=Path, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    if args.quick:
        figs = run([100, 300], steps=2, ref_subset=3, marginal_sizes=[100])
    else:
        figs = run([100, 1000, 3000, 5000], steps=10, ref_subset=40, marginal_sizes=[100, 1000])
    if args.json:
        args.json.write_text(json.dumps(figs, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
