"""ObservationDrivenProposal (ICONDENSATION): the exact mixture keeps the filter exact."""

from __future__ import annotations

import numpy as np
import pytest

import smc


class NearObservation:
    """g(x | z) = N(x; z, s^2) in 1-D (a 'detector' that sees the state through z)."""

    def __init__(self, s: float = 1.0, decline_above: float = np.inf) -> None:
        self.s = s
        self.decline_above = decline_above

    def sample(self, n, observation, rng):
        if abs(observation[0]) > self.decline_above:
            return None
        return observation[0] + self.s * rng.standard_normal((n, 1))

    def log_density(self, states, observation):
        if abs(observation[0]) > self.decline_above:
            return None
        z = (states[:, 0] - observation[0]) / self.s
        return -0.5 * z**2 - np.log(self.s) - 0.5 * np.log(2 * np.pi)


class PriorOnlyDensity(smc.ObservationDrivenProposal):
    """Deliberately wrong: samples the mixture but weights as if it were the prior."""

    def log_density_paired(self, new, parents, observation, prior):
        return prior.log_density_paired(new, parents)


def _model():
    initial = smc.GaussianInitial(np.zeros(1), np.eye(1))
    prior = smc.LinearGaussianPrior(np.eye(1) * 0.9, np.eye(1) * 0.5)
    likelihood = smc.LinearGaussianLikelihood(np.eye(1), np.eye(1) * 0.3)
    rng = np.random.default_rng(3)
    x, zs = 0.0, []
    for _ in range(15):
        x = 0.9 * x + np.sqrt(0.5) * rng.standard_normal()
        zs.append([x + np.sqrt(0.3) * rng.standard_normal()])
    return initial, prior, likelihood, np.asarray(zs)


def _z_scores(proposal_cls, importance, seeds=range(4), n=4000):
    initial, prior, likelihood, zs = _model()
    exact = smc.kalman_filter(initial, prior, likelihood, zs)
    errs, evid = [], []
    for seed in seeds:
        pf = smc.ParticleFilter(
            initial=initial, prior=prior, likelihood=likelihood, n_particles=n, seed=seed,
            proposal=proposal_cls(importance, fraction=0.5),
        )  # fmt: skip
        res = pf.run(zs)
        errs.append(res.means[:, 0] - exact.means[:, 0])
        evid.append(res.log_evidence - exact.log_evidence_increments.sum())
    errs = np.asarray(errs)
    sd = np.sqrt(exact.covs[:, 0, 0] / n) * 3.0  # generous: ESS well below n
    return np.abs(errs.mean(axis=0)) / (sd / np.sqrt(len(errs))), np.asarray(evid)


def test_mixture_proposal_matches_kalman():
    z, evid = _z_scores(smc.ObservationDrivenProposal, NearObservation())
    assert z.max() < 4.0
    assert abs(evid.mean()) < 0.1


def test_declined_frames_fall_back_to_the_dynamics_exactly():
    z, evid = _z_scores(smc.ObservationDrivenProposal, NearObservation(decline_above=0.5))
    assert z.max() < 4.0
    assert abs(evid.mean()) < 0.1


def test_weighting_without_the_mixture_density_is_caught():
    z, _ = _z_scores(PriorOnlyDensity, NearObservation(s=0.3))
    assert z.max() > 6.0


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="fraction"):
        smc.ObservationDrivenProposal(NearObservation(), fraction=1.0)
    with pytest.raises(TypeError, match="importance"):
        smc.ObservationDrivenProposal(object())


def test_product_likelihood_weights_terms():
    a = smc.LinearGaussianLikelihood(np.eye(1), np.eye(1))
    x = np.linspace(-2, 2, 5)[:, None]
    both = smc.ProductLikelihood([(a, 1.0), (a, 0.25)])
    expect = 1.25 * a.log_likelihood(x, np.ones(1))
    np.testing.assert_allclose(both.log_likelihood(x, np.ones(1)), expect)
    with pytest.raises(ValueError, match=r"terms\[0\] weight"):
        smc.ProductLikelihood([(a, 0.0)])


def test_recenter_reaches_an_importance_function_that_takes_it():
    seen = []

    class Following:
        def sample(self, n, observation, rng):
            return np.zeros((n, 1))

        def log_density(self, states, observation):
            return np.zeros(states.shape[0])

        def recenter(self, particles):
            seen.append(None if particles is None else particles.states.shape)

    pf = smc.ParticleFilter(
        initial=smc.GaussianInitial([0.0], 1.0),
        prior=smc.LinearGaussianPrior(1.0, 1.0),
        likelihood=smc.LinearGaussianLikelihood(1.0, 1.0),
        proposal=smc.ObservationDrivenProposal(Following(), 0.5),
        n_particles=8,
        seed=0,
    )
    pf.run(np.zeros((3, 1)))
    assert seen == [None, (8, 1), (8, 1)]
    # an importance function without recenter is left alone
    smc.ObservationDrivenProposal(NearObservation(), 0.5).recenter(None)
