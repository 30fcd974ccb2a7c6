"""Gaussian plug-ins against scipy, pairwise/paired consistency, sampling moments, Kalman."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

import smc
from tests.smc.models import model_4d

M = model_4d()
RNG = np.random.default_rng(0)
OLD = RNG.normal(size=(6, 4))
NEW = RNG.normal(size=(5, 4))


def test_prior_densities_match_scipy_and_each_other():
    pair = M.prior.log_density(NEW, OLD)
    ref = np.array(
        [[multivariate_normal(M.prior.A @ o, M.prior.Q).logpdf(x) for o in OLD] for x in NEW]
    )
    np.testing.assert_allclose(pair, ref, rtol=1e-10)
    np.testing.assert_allclose(
        M.prior.log_density_paired(NEW, OLD[:5]), np.diag(pair[:, :5]), rtol=1e-10
    )


def test_pairwise_density_keeps_precision_far_from_origin():
    shift = 1e4
    pair = M.prior.log_density(NEW + shift, OLD + shift / 0.99)
    ref = np.array(
        [
            [multivariate_normal(M.prior.A @ o, M.prior.Q).logpdf(x) for o in OLD + shift / 0.99]
            for x in NEW + shift
        ]
    )
    np.testing.assert_allclose(pair, ref, rtol=1e-6)


def test_random_walk_and_bootstrap_proposal_densities():
    q = smc.GaussianRandomWalkProposal(0.3)
    ref = np.array([[multivariate_normal(o, 0.3 * np.eye(4)).logpdf(x) for o in OLD] for x in NEW])
    np.testing.assert_allclose(q.log_density(NEW, OLD, None, M.prior), ref, rtol=1e-10)
    np.testing.assert_allclose(
        q.log_density_paired(NEW, OLD[:5], None, M.prior), np.diag(ref[:, :5]), rtol=1e-10
    )
    b = smc.BootstrapProposal()
    np.testing.assert_array_equal(
        b.log_density(NEW, OLD, None, M.prior), M.prior.log_density(NEW, OLD)
    )
    assert isinstance(q, smc.Proposal) and isinstance(b, smc.Proposal)
    assert isinstance(M.prior, smc.TransitionPrior)


def test_likelihood_matches_scipy():
    z = np.array([0.3, -1.0])
    ref = [multivariate_normal(M.likelihood.H @ x, M.likelihood.R).logpdf(z) for x in NEW]
    np.testing.assert_allclose(M.likelihood.log_likelihood(NEW, z), ref, rtol=1e-10)


@pytest.mark.parametrize("which", ["initial", "prior", "proposal"])
def test_sampling_moments(which):
    rng = np.random.default_rng(1)
    n = 40000
    parent = np.array([1.0, -1.0, 0.5, 2.0])
    if which == "initial":
        x, mean, cov = M.initial.sample(n, rng), M.initial.mean, M.initial.cov
    elif which == "prior":
        x = M.prior.sample(np.tile(parent, (n, 1)), rng)
        mean, cov = M.prior.A @ parent, M.prior.Q
    else:
        x = smc.GaussianRandomWalkProposal([0.1, 0.2, 0.3, 0.4]).propose(
            np.tile(parent, (n, 1)), None, rng, M.prior
        )
        mean, cov = parent, np.diag([0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(x.mean(axis=0), mean, atol=5 * np.sqrt(cov.max() / n) + 1e-3)
    np.testing.assert_allclose(np.cov(x.T), cov, atol=0.02)


def test_kalman_oracle_matches_a_hand_written_filter():
    z = M.observations[:5]
    kf = smc.kalman_filter(M.initial, M.prior, M.likelihood, z)
    m, p = M.initial.mean, M.initial.cov
    A, Q, H, R = M.prior.A, M.prior.Q, M.likelihood.H, M.likelihood.R
    total = 0.0
    for t in range(5):
        if t:
            m, p = A @ m, A @ p @ A.T + Q
        s = H @ p @ H.T + R
        total += multivariate_normal(H @ m, s).logpdf(z[t])
        k = p @ H.T @ np.linalg.inv(s)
        m, p = m + k @ (z[t] - H @ m), p - k @ H @ p
        np.testing.assert_allclose(kf.means[t], m, rtol=1e-9, atol=1e-12)
    assert kf.log_evidence == pytest.approx(total, rel=1e-10)


def test_log_math_helpers():
    a = np.array([-np.inf, -np.inf])
    assert smc.log_sum_exp(a) == -np.inf
    assert smc.ess_from_log_weights(a) == 0.0
    lw, total = smc.normalise_log_weights(np.log([1.0, 3.0]))
    assert total == pytest.approx(np.log(4.0)) and np.exp(lw).sum() == pytest.approx(1.0)
    np.testing.assert_allclose(
        smc.log_sum_exp(np.array([[0.0, -np.inf], [-np.inf, -np.inf]]), axis=1), [0.0, -np.inf]
    )


def test_particle_set_validates_shapes():
    with pytest.raises(ValueError, match="log_weights"):
        smc.ParticleSet(np.zeros((3, 2)), np.zeros(4))
    with pytest.raises(ValueError, match="states"):
        smc.ParticleSet(np.zeros(3), np.zeros(3))


def test_simulate_shapes_and_validation():
    x, z = smc.simulate(M.initial, M.prior, M.likelihood, 7, np.random.default_rng(0))
    assert x.shape == (7, 4) and z.shape == (7, 2)
    with pytest.raises(ValueError, match="n_frames"):
        smc.simulate(M.initial, M.prior, M.likelihood, 0, np.random.default_rng(0))
