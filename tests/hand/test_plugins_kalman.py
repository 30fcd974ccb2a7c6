"""The manifold proposal through smc.ParticleFilter agrees with the Kalman filter.

Linear-Gaussian toy model in a 2-D configuration space: prior N(A X, Sigma_2) (the hand's
GaussianAXPrior), Gaussian observation z = H X + noise. The manifold proposal ignores the
observation and draws along three segments, so only a correct proposal density gives the
exact posterior and an unbiased evidence.
"""

import numpy as np
import pytest

import smc
from hand.tracking.priors import GaussianAXPrior
from hand.tracking.proposals import ManifoldProposal, RandomSearchProposal
from hand.tracking.state_space import StateSpace

SPACE = StateSpace.joint_space(("c0", "c1"), pose="none")
A = np.array([[0.9, 0.1], [-0.1, 0.95]])
S2 = np.array([[0.3, 0.05], [0.05, 0.2]])
BASES = np.array([[0.0, 0.0], [2.0, 0.5], [0.5, 2.0]])
EDGES = [(0, 1), (1, 2), (0, 2)]


def _model():
    prior = GaussianAXPrior(SPACE, S2, A=A)
    initial = smc.GaussianInitial(np.array([0.5, 0.5]), 0.5 * np.eye(2))
    lik = smc.LinearGaussianLikelihood(np.array([[1.0, 0.0], [0.5, 1.0]]), 0.4 * np.eye(2))
    return initial, prior, lik


def _data(seed=0, t=8):
    initial, prior, lik = _model()
    rng = np.random.default_rng(seed)
    x = initial.sample(1, rng)
    zs = []
    for i in range(t):
        if i:
            x = prior.sample(x, rng)
        zs.append(lik.sample(x, rng)[0])
    return np.array(zs)


def _kalman(zs):
    initial, prior, lik = _model()
    oracle_prior = smc.LinearGaussianPrior(prior.transition_matrix, prior.noise_cov)
    return smc.kalman_filter(initial, oracle_prior, lik, zs)


def _manifold(anchor="manifold"):
    return ManifoldProposal(
        SPACE, BASES, EDGES, sigma=0.3, cov=S2, A=A,
        defensive_fraction=0.3, defensive_cov=2.0 * S2, basis_tolerance=0.1, anchor=anchor,
    )  # fmt: skip


def _run(proposal, weighting, seed, zs, n=600, ess_threshold=0.5):
    initial, prior, lik = _model()
    pf = smc.ParticleFilter(
        initial=initial, prior=prior, likelihood=lik, proposal=proposal, n_particles=n,
        weighting=weighting, ess_threshold=ess_threshold, seed=seed,
    )  # fmt: skip
    return pf.run(zs)


def _check_means(res, kf):
    sd = np.sqrt(np.diagonal(kf.covs, axis1=1, axis2=2))
    z = (res.means - kf.means) / (sd / np.sqrt(res.ess)[:, None])
    assert np.abs(z).max() < 6.0, np.abs(z).max()


@pytest.mark.parametrize(
    ("weighting", "anchor"),
    [("marginal", "manifold"), ("standard", "manifold"), ("standard", "parent")],
)
def test_manifold_proposal_matches_kalman_means(weighting, anchor):
    zs = _data(0)
    kf = _kalman(zs)
    res = _run(_manifold(anchor), weighting, seed=1, zs=zs, n=1000)
    _check_means(res, kf)
    np.testing.assert_allclose(res.covs[-1], kf.covs[-1], atol=0.08)


@pytest.mark.slow
def test_manifold_proposal_evidence_is_unbiased_over_seeds():
    zs = _data(3, t=6)
    kf = _kalman(zs)
    ratios = np.array(
        [np.exp(_run(_manifold(), "marginal", seed=s, zs=zs, n=300).log_evidence - kf.log_evidence)
         for s in range(24)]
    )  # fmt: skip
    # Z-hat is unbiased for Z: the mean ratio is 1 within its standard error
    se = ratios.std(ddof=1) / np.sqrt(ratios.size)
    assert abs(ratios.mean() - 1.0) < 4 * se + 0.02, (ratios.mean(), se)


def test_random_search_matches_kalman_with_resampling_every_step():
    zs = _data(5)
    kf = _kalman(zs)
    q = RandomSearchProposal(SPACE, 1.5 * np.eye(2))
    res = _run(q, "marginal", seed=2, zs=zs, n=1500, ess_threshold=1.0)
    _check_means(res, kf)
