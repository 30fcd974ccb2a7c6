"""MixtureProposal: the mixture's density keeps the filter exact (Kalman oracle)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

import smc
from tests.smc.models import model_1d


class FirstComponentDensity(smc.MixtureProposal):
    """Deliberately wrong: samples the mixture, weights by the first component alone."""

    def log_density_paired(self, new, parents, observation, prior):
        return self.components[0].log_density_paired(new, parents, observation, prior)

    def log_density(self, new, parents, observation, prior):
        return self.components[0].log_density(new, parents, observation, prior)


def _mixture(cls=smc.MixtureProposal):
    # the dynamics and a narrow random walk that, alone, would under-cover the posterior
    return cls([smc.BootstrapProposal(), smc.GaussianRandomWalkProposal(0.05)], [0.3, 0.7])


def _runs(proposal, weighting="standard", seeds=range(4), n=2000):
    """Per-frame z-scores of the seeds' mean error against the Kalman filter (Monte Carlo
    error from the particles' ESS), and the evidence ratios Z-hat / Z."""
    m = model_1d(15)
    initial, prior, likelihood, zs = m.initial, m.prior, m.likelihood, m.observations
    exact = smc.kalman_filter(initial, prior, likelihood, zs)
    errs, ess, ratios = [], [], []
    for seed in seeds:
        pf = smc.ParticleFilter(
            initial=initial, prior=prior, likelihood=likelihood, n_particles=n, seed=seed,
            proposal=proposal(), weighting=weighting,
        )  # fmt: skip
        res = pf.run(zs)
        errs.append(res.means[:, 0] - exact.means[:, 0])
        ess.append(res.ess)
        ratios.append(np.exp(res.log_evidence - exact.log_evidence_increments.sum()))
    se = np.sqrt(exact.covs[:, 0, 0] / np.mean(ess, axis=0) / len(errs))
    return np.abs(np.mean(errs, axis=0)) / se, np.asarray(ratios)


@pytest.mark.parametrize("weighting", ["standard", "marginal"])
def test_mixture_matches_kalman(weighting):
    z, ratios = _runs(_mixture, weighting)
    assert z.max() < 5.0
    # Z-hat is unbiased for Z: the mean ratio is 1 within its standard error
    se = ratios.std(ddof=1) / np.sqrt(ratios.size)
    assert abs(ratios.mean() - 1.0) < 4 * se + 0.02, (ratios.mean(), se)


def test_weighting_by_one_component_is_caught():
    z, _ = _runs(lambda: _mixture(FirstComponentDensity))
    assert z.max() > 8.0


def test_density_is_the_weighted_sum_and_samples_follow_it():
    prior = smc.LinearGaussianPrior(np.eye(1), np.eye(1) * 4.0)
    q = smc.MixtureProposal([smc.BootstrapProposal(), smc.GaussianRandomWalkProposal(0.25)],
                            [0.25, 0.75])  # fmt: skip
    parents = np.array([[0.0], [3.0]])
    x = np.linspace(-5, 8, 7)[:, None]
    ref = np.log(0.25 * norm.pdf(x, parents[:, 0], 2.0) + 0.75 * norm.pdf(x, parents[:, 0], 0.5))
    np.testing.assert_allclose(q.log_density(x, parents, None, prior), ref, rtol=1e-12)
    np.testing.assert_allclose(
        q.log_density_paired(x[:2], parents, None, prior), np.diag(ref[:2]), rtol=1e-12
    )
    kids = q.propose(np.zeros((200_000, 1)), None, np.random.default_rng(1), prior)[:, 0]
    near = np.mean(np.abs(kids) < 1.0)  # P(|x| < 1) under the mixture
    expect = 0.25 * (norm.cdf(0.5) - norm.cdf(-0.5)) + 0.75 * (norm.cdf(2) - norm.cdf(-2))
    assert near == pytest.approx(expect, abs=4e-3)
    # the same seed gives the same children, bit for bit
    again = q.propose(np.zeros((200_000, 1)), None, np.random.default_rng(1), prior)[:, 0]
    np.testing.assert_array_equal(kids, again)


def test_bad_arguments_are_named():
    walk = smc.GaussianRandomWalkProposal(1.0)
    with pytest.raises(ValueError, match="at least one"):
        smc.MixtureProposal([], [])
    with pytest.raises(TypeError, match=r"components\[1\].*log_density"):
        smc.MixtureProposal([walk, object()], [0.5, 0.5])
    with pytest.raises(ValueError, match="one entry per component"):
        smc.MixtureProposal([walk, walk], [1.0])
    with pytest.raises(ValueError, match="positive"):
        smc.MixtureProposal([walk, walk], [1.5, -0.5])
    with pytest.raises(ValueError, match="sum to 1"):
        smc.MixtureProposal([walk, walk], [0.5, 0.6])
