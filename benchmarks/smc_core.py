"""Speed of the SMC core against the `particles` library and filterpy.

(a) One bootstrap filter step (systematic resampling when ESS < N/2) on a 4-D linear-Gaussian
    model with 2-D observations, ours (:meth:`smc.ParticleFilter.step`) against `particles`'
    SMC with a Bootstrap Feynman-Kac model of the same state-space model; steps are timed
    interleaved (one of ours, one of theirs) after warm-up, so numba's JIT compilation and
    load changes on the machine do not bias the ratio.
(b) The four resamplers against filterpy.monte_carlo and particles.resampling.

Usage::

    python benchmarks/smc_core.py [--quick] [--json PATH]

`particles` pins numpy<2 but runs on numpy 2: ``pip install numba && pip install --no-deps
particles``. Without it the `particles` columns are reported as unavailable.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import smc  # noqa: E402

try:
    import particles
    from particles import kalman as p_kalman
    from particles import resampling as p_rs
    from particles import state_space_models as p_ssm
except ImportError:  # pragma: no cover - depends on the environment
    particles = None

from filterpy.monte_carlo import resampling as f_rs  # noqa: E402

SCHEMES = ("multinomial", "stratified", "systematic", "residual")


def model() -> tuple[smc.GaussianInitial, smc.LinearGaussianPrior, smc.LinearGaussianLikelihood]:
    """The 4-D linear-Gaussian benchmark model."""
    a = 0.95 * np.eye(4) + 0.04 * np.eye(4, k=1)
    q = 0.2 * np.eye(4) + 0.05 * (np.eye(4, k=1) + np.eye(4, k=-1))
    h = np.array([[1.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, -0.5]])
    return (
        smc.GaussianInitial(np.zeros(4), np.eye(4)),
        smc.LinearGaussianPrior(a, q),
        smc.LinearGaussianLikelihood(h, np.diag([0.4, 0.6])),
    )


def bench_step(n: int, steps: int, warmup: int, obs: np.ndarray) -> dict[str, float | None]:
    """Median seconds per filter step, ours and particles', timed interleaved."""
    init, prior, lik = model()
    pf = smc.ParticleFilter(
        initial=init,
        prior=prior,
        likelihood=lik,
        n_particles=n,
        resampler=smc.SystematicResampler(),
        ess_threshold=0.5,
        seed=0,
    )
    alg = None
    if particles is not None:
        ssm = p_kalman.MVLinearGauss(
            F=prior.A, G=lik.H, covX=prior.Q, covY=lik.R, mu0=init.mean, cov0=init.cov
        )
        fk = p_ssm.Bootstrap(ssm=ssm, data=list(obs))
        alg = particles.SMC(fk=fk, N=n, resampling="systematic", ESSrmin=0.5)
    ours, theirs = [], []
    for t in range(warmup + steps):
        start = time.perf_counter()
        pf.step(obs[t])
        mid = time.perf_counter()
        if alg is not None:
            next(alg)
        end = time.perf_counter()
        if t >= warmup:
            ours.append(mid - start)
            theirs.append(end - mid)
    return {
        "ours": statistics.median(ours),
        "particles": statistics.median(theirs) if alg is not None else None,
    }


def _time(fn: Callable[[], object], repeats: int) -> float:
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return statistics.median(out)


def bench_resamplers(n: int, repeats: int, filterpy_repeats: int) -> dict[str, dict]:
    """Median seconds per call of each scheme, ours / filterpy / particles."""
    rng = np.random.default_rng(0)
    lw = rng.normal(scale=1.0, size=n)
    w = np.exp(lw - lw.max())
    w /= w.sum()
    np.random.seed(0)  # noqa: NPY002 - filterpy and particles use the global RandomState
    if particles is not None:
        p_rs.systematic(w[:10] / w[:10].sum())  # JIT warm-up of inverse_cdf
    out: dict[str, dict] = {}
    for name in SCHEMES:
        ours_fn = getattr(smc, f"{name}_resample")
        fp_fn = getattr(f_rs, f"{name}_resample")
        ours_fn(w, rng)
        row = {"ours": _time(lambda f=ours_fn: f(w, rng), repeats)}
        errors = 0

        def fp_call(f=fp_fn):
            nonlocal errors
            try:
                f(w)
            except IndexError:  # filterpy 2.0.0 can overrun when sum(w) != 1 exactly
                errors += 1

        row["filterpy"] = _time(fp_call, filterpy_repeats)
        row["filterpy_index_errors"] = errors
        if particles is not None:
            p_fn = getattr(p_rs, name)
            p_fn(w)
            row["particles"] = _time(lambda f=p_fn: f(w), repeats)
        else:
            row["particles"] = None
        out[name] = row
    return out


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark, print the tables and optionally write the JSON figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny smoke run")
    parser.add_argument("--json", type=Path, help="write the figures to this JSON file")
    args = parser.parse_args(argv)

    step_ns = [2_000] if args.quick else [10_000, 100_000, 1_000_000]
    rs_ns = [10_000] if args.quick else [100_000, 1_000_000]
    init, prior, lik = model()
    _, obs = smc.simulate(init, prior, lik, 40, np.random.default_rng(1))

    print(
        f"numpy {np.__version__}, python {platform.python_version()}, "
        f"{os.cpu_count()} CPUs, particles {'available' if particles else 'NOT installed'}"
    )
    print("\n(a) bootstrap filter step, 4-D linear-Gaussian model, median seconds per step")
    print(f"{'N':>9} {'ours':>10} {'particles':>10} {'ours/particles':>15}")
    step_times, step_ratio = {}, {}
    for n in step_ns:
        steps = 3 if args.quick else (12 if n >= 1_000_000 else 25)
        r = bench_step(n, steps=steps, warmup=3, obs=obs)
        step_times[str(n)] = r
        ratio = r["ours"] / r["particles"] if r["particles"] else None
        step_ratio[str(n)] = ratio
        theirs = f"{r['particles']:10.4f}" if r["particles"] else f"{'n/a':>10}"
        print(f"{n:>9} {r['ours']:10.4f} {theirs} {ratio if ratio is None else f'{ratio:15.2f}'}")

    print("\n(b) resamplers, median seconds per call")
    print(
        f"{'scheme':>12} {'N':>9} {'ours':>10} {'filterpy':>10} {'particles':>10} "
        f"{'filterpy/ours':>14} {'ours/particles':>15}"
    )
    rs_times: dict[str, dict] = {name: {} for name in SCHEMES}
    speedup: dict[str, dict] = {name: {} for name in SCHEMES}
    vs_particles: dict[str, dict] = {name: {} for name in SCHEMES}
    for n in rs_ns:
        big = n >= 1_000_000
        res = bench_resamplers(
            n,
            repeats=3 if args.quick else (10 if big else 30),
            filterpy_repeats=2 if args.quick else (3 if big else 7),
        )
        for name in SCHEMES:
            r = res[name]
            rs_times[name][str(n)] = r
            speedup[name][str(n)] = r["filterpy"] / r["ours"]
            vs_particles[name][str(n)] = r["ours"] / r["particles"] if r["particles"] else None
            theirs = f"{r['particles']:10.4f}" if r["particles"] else f"{'n/a':>10}"
            vp = vs_particles[name][str(n)]
            print(
                f"{name:>12} {n:>9} {r['ours']:10.4f} {r['filterpy']:10.4f} {theirs} "
                f"{speedup[name][str(n)]:14.1f} {'n/a' if vp is None else f'{vp:15.2f}'}"
            )

    figures = {
        "step_ratio_vs_particles": step_ratio,
        "resampler_speedup_vs_filterpy": speedup,
        "resampler_ratio_vs_particles": vs_particles,
        "step_seconds": step_times,
        "resampler_seconds": rs_times,
        "quick": bool(args.quick),
        "particles_available": particles is not None,
        "numpy": np.__version__,
        "cpu_count": os.cpu_count(),
    }
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2))
        print(f"\nwrote {args.json}")
    return figures


if __name__ == "__main__":
    main()
