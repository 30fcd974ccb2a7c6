"""Particle smoothing against the exact Rauch-Tung-Striebel smoother.

Each check runs the filter and the smoother over many fixed seeds and asks (a) that the
smoothed means are unbiased: every (frame, dimension) mean error within 5 standard errors
of 0; (b) that they are accurate: RMS error at most a fraction of the exact posterior
standard deviation. Deliberately wrong backward kernels fail (a).
"""

from __future__ import annotations

import numpy as np
import pytest

import smc
from tests.smc.models import model_1d, model_4d

MODELS = {"1d": model_1d(), "4d": model_4d()}
N, M, T = 200, 100, 8


class _Swapped:
    """Wrong: the density of x_t given x_{t+1} instead of x_{t+1} given x_t."""

    def __init__(self, prior):
        self.prior = prior

    def log_density(self, new, old):
        return self.prior.log_density(old, new).T


class _Flat:
    """Wrong: ignores the dynamics (backward weights = filter weights)."""

    def log_density(self, new, old):
        return np.zeros((len(new), len(old)))


def _errors(model, variant="exact", seeds=range(40), n_frames=T):
    z = model.observations[:n_frames]
    exact_m, exact_p = smc.rts_smoother(model.initial, model.prior, model.likelihood, z)
    var = np.diagonal(exact_p, axis1=1, axis2=2)
    pf = smc.ParticleFilter(
        initial=model.initial,
        prior=model.prior,
        likelihood=model.likelihood,
        n_particles=N,
        seed=0,
        store_history=True,
    )
    mean_err, var_ratio = [], []
    for seed in seeds:
        pf.reset(seed)
        history = pf.run(z, reset=False).history
        prior = {"swapped": _Swapped(model.prior), "flat": _Flat()}.get(variant, model.prior)
        if variant == "no_filter_weights":
            history = [smc.ParticleSet(s.states, np.zeros(N)) for s in history.sets]
        s = smc.backward_simulation(history, prior, M, np.random.default_rng(1000 + seed))
        mean_err.append(s.means - exact_m)
        var_ratio.append(np.diagonal(s.covs, axis1=1, axis2=2) / var)
    e, v = np.asarray(mean_err), np.asarray(var_ratio)
    bias_z = np.abs(e.mean(axis=0)) / (e.std(axis=0, ddof=1) / np.sqrt(len(e)))
    return bias_z.max(), float(np.sqrt(np.mean(e**2 / var))), v


@pytest.mark.parametrize("name", ["1d", "4d"])
def test_backward_simulation_matches_rts(name):
    bias_z, rms, var_ratio = _errors(MODELS[name])
    assert bias_z < 5.0, bias_z
    assert rms < 0.35, rms
    if name == "1d":  # the 4-D filter's own O(1/N) covariance bias is larger at N=200
        mean_ratio = var_ratio.mean(axis=0)
        se = var_ratio.std(axis=0, ddof=1) / np.sqrt(len(var_ratio))
        assert np.all(np.abs(mean_ratio - 1.0) < 5.0 * se), mean_ratio


@pytest.mark.parametrize("variant", ["swapped", "flat", "no_filter_weights"])
def test_wrong_backward_kernels_fail_the_rts_check(variant):
    bias_z, _, _ = _errors(MODELS["1d"], variant)
    assert bias_z > 5.0, (variant, bias_z)


def test_fixed_lag_matches_the_exact_fixed_lag_posterior():
    """Frame t given z_{0:t+L}: the RTS smoother run on the first t+L+1 frames."""
    model, lag, n_frames = MODELS["1d"], 2, 8
    z = model.observations[:n_frames]
    exact = np.array(
        [
            smc.rts_smoother(model.initial, model.prior, model.likelihood,
                             z[: min(t + lag, n_frames - 1) + 1])[0][t]
            for t in range(n_frames)
        ]
    )  # fmt: skip
    full = smc.rts_smoother(model.initial, model.prior, model.likelihood, z)[0]
    pf = smc.ParticleFilter(
        initial=model.initial, prior=model.prior, likelihood=model.likelihood,
        n_particles=N, seed=0,
    )  # fmt: skip
    errs, errs_full = [], []
    for seed in range(40):
        fls = smc.FixedLagSmoother(model.prior, lag, M, np.random.default_rng(seed))
        pf.reset(seed)
        pf.run(z, callback=fls, reset=False)
        means = fls.finish().means
        errs.append(means - exact)
        errs_full.append(means - full)
    for e, ok in ((np.asarray(errs), True), (np.asarray(errs_full), False)):
        z_ = np.abs(e.mean(axis=0)) / (e.std(axis=0, ddof=1) / np.sqrt(len(e)))
        assert bool(z_.max() < 5.0) is ok, z_.max()


def test_fixed_lag_longer_than_the_sequence_is_backward_simulation():
    m = MODELS["4d"]
    pf = smc.ParticleFilter(initial=m.initial, prior=m.prior, likelihood=m.likelihood,
                            n_particles=50, seed=3, store_history=True)  # fmt: skip
    fls = smc.FixedLagSmoother(m.prior, lag=len(m.observations), n_trajectories=20,
                               rng=np.random.default_rng(7))  # fmt: skip
    res = pf.run(m.observations, callback=fls)
    a = fls.finish()
    b = smc.backward_simulation(res.history, m.prior, 20, np.random.default_rng(7))
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.covs, b.covs)
    np.testing.assert_array_equal(a.indices, b.indices)
    # lag 0 is the filter
    fls0 = smc.FixedLagSmoother(m.prior, lag=0, n_trajectories=5, rng=np.random.default_rng(0))
    res0 = pf.run(m.observations, callback=fls0)
    np.testing.assert_allclose(fls0.finish().means, res0.means, rtol=1e-12, atol=1e-12)


def test_backward_simulation_is_reproducible_and_block_size_free():
    m = MODELS["4d"]
    pf = smc.ParticleFilter(initial=m.initial, prior=m.prior, likelihood=m.likelihood,
                            n_particles=64, seed=1, store_history=True)  # fmt: skip
    h = pf.run(m.observations).history
    a = smc.backward_simulation(h, m.prior, 33, np.random.default_rng(5))
    b = smc.backward_simulation(h, m.prior, 33, np.random.default_rng(5), block_size=4)
    c = smc.backward_simulation(h, m.prior, 33, np.random.default_rng(6))
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_allclose(a.means, b.means, rtol=1e-12, atol=1e-12)
    assert not np.array_equal(a.indices, c.indices)
    # trajectories are particles of their frames, at the recorded indices
    for t in range(h.n_frames):
        np.testing.assert_array_equal(a.trajectories[:, t], h[t].states[a.indices[:, t]])
    assert a.trajectories.shape == (33, h.n_frames, 4) and not a.means.flags.writeable


def test_history_is_opt_in_reset_and_sized():
    m = MODELS["1d"]
    kw = dict(initial=m.initial, prior=m.prior, likelihood=m.likelihood, n_particles=30, seed=0)
    plain = smc.ParticleFilter(**kw)
    assert plain.run(m.observations).history is None and plain.history is None
    pf = smc.ParticleFilter(**kw, store_history=True)
    res = pf.run(m.observations)
    assert res.history.n_frames == len(m.observations) and res.history.n_particles == 30
    assert res.history[-1] is res.final_particles
    np.testing.assert_array_equal(res.history[3].weights @ res.history[3].states, res.means[3])
    # T N (D + 2) numbers of 8 bytes (no ancestors at frame 0)
    assert res.history.nbytes == 8 * 30 * (len(m.observations) * 3 - 1)
    pf.reset()
    assert pf.history is None
    pf.step(m.observations[0])
    assert pf.history.n_frames == 1
    with pytest.raises(TypeError, match="store_history"):
        smc.ParticleFilter(**kw, store_history="yes")


def test_smoother_arguments_are_checked():
    m = MODELS["1d"]
    pf = smc.ParticleFilter(initial=m.initial, prior=m.prior, likelihood=m.likelihood,
                            n_particles=10, seed=0, store_history=True)  # fmt: skip
    h = pf.run(m.observations[:3]).history
    rng = np.random.default_rng(0)
    with pytest.raises(TypeError, match="rng must be a numpy.random.Generator"):
        smc.backward_simulation(h, m.prior, 5, 0)
    with pytest.raises(TypeError, match="pairwise log_density"):
        smc.backward_simulation(h, object(), 5, rng)
    with pytest.raises(ValueError, match="n_trajectories"):
        smc.backward_simulation(h, m.prior, 0, rng)
    with pytest.raises(TypeError, match="history must be"):
        smc.backward_simulation(None, m.prior, 5, rng)

    class WrongShape:
        def log_density(self, new, old):
            return np.zeros((len(new), 1))

    with pytest.raises(ValueError, match=r"frame 2: prior.log_density must return shape \(5, 10\)"):
        smc.backward_simulation(h, WrongShape(), 5, rng)

    class Impossible:
        def log_density(self, new, old):
            return np.full((len(new), len(old)), -np.inf)

    with pytest.raises(smc.DegenerateWeightsError, match="backward simulation"):
        smc.backward_simulation(h, Impossible(), 5, rng)
    with pytest.raises(ValueError, match="lag must be an integer >= 0"):
        smc.FixedLagSmoother(m.prior, -1, 5, rng)
    fls = smc.FixedLagSmoother(m.prior, 1, 5, rng)
    with pytest.raises(ValueError, match="no frame was pushed"):
        fls.finish()
    with pytest.raises(ValueError, match="expected frame 0, got frame 2"):
        fls(2, h[2], None)
