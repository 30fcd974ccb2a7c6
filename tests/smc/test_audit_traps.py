"""Traps found by an audit of the filter: each test fails on the code before the fix."""

from __future__ import annotations

import numpy as np
import pytest

import smc
from tests.smc.models import model_1d

M = model_1d()


class _BufferPrior(smc.LinearGaussianPrior):
    """A prior that writes its children into one reused output buffer."""

    def sample(self, states, rng):
        buf = getattr(self, "_buf", None)
        if buf is None or buf.shape != states.shape:
            buf = self._buf = np.empty_like(states, dtype=float)
        buf[...] = super().sample(states, rng)
        return buf


def test_the_filter_does_not_freeze_or_alias_a_plugins_buffer():
    pf = smc.ParticleFilter(initial=M.initial, prior=_BufferPrior(M.prior.A, M.prior.Q),
                            likelihood=M.likelihood, n_particles=50, seed=0)  # fmt: skip
    pf.step(M.observations[0])
    pf.step(M.observations[1])
    kept = pf.particles
    before = kept.states.copy()
    pf.step(M.observations[2])  # the prior writes into its buffer again
    assert pf.prior._buf.flags.writeable
    np.testing.assert_array_equal(kept.states, before)  # the old set did not change
    assert not pf.particles.states.flags.writeable
    ref = smc.ParticleFilter(initial=M.initial, prior=M.prior, likelihood=M.likelihood,
                             n_particles=50, seed=0).run(M.observations[:3])  # fmt: skip
    np.testing.assert_array_equal(pf.particles.states, ref.final_particles.states)


class _ShiftedBootstrap(smc.BootstrapProposal):
    """Overrides propose: no longer the prior, so p / q must be computed."""

    def propose(self, parents, observation, rng, prior):
        return prior.sample(parents, rng) + 0.5

    def log_density_paired(self, new, parents, observation, prior):
        return prior.log_density_paired(new - 0.5, parents)

    def log_density(self, new, parents, observation, prior):
        return prior.log_density(new - 0.5, parents)


class _ReprBootstrap(smc.BootstrapProposal):
    """Keeps propose: still the prior."""

    def __repr__(self):
        return "mine"


class _DeclaredAgain(_ShiftedBootstrap):
    def propose(self, parents, observation, rng, prior):
        return prior.sample(parents, rng)

    proposes_from_prior = True


def test_proposes_from_prior_is_not_inherited_by_an_override():
    assert smc.proposes_from_prior(smc.BootstrapProposal())
    assert smc.proposes_from_prior(_ReprBootstrap())
    assert smc.proposes_from_prior(_DeclaredAgain())
    assert not smc.proposes_from_prior(_ShiftedBootstrap())
    assert not smc.proposes_from_prior(smc.GaussianRandomWalkProposal(1.0))
    q = smc.GaussianRandomWalkProposal(1.0)
    q.proposes_from_prior = True  # an instance attribute does not declare it
    assert not smc.proposes_from_prior(q)


def test_an_overriding_subclass_gets_the_right_evidence():
    """With the inherited shortcut the weights ignore p / q and the evidence is biased."""
    z = M.observations
    exact = smc.kalman_filter(M.initial, M.prior, M.likelihood, z).log_evidence
    ratios = []
    for seed in range(40):
        pf = smc.ParticleFilter(
            initial=M.initial,
            prior=M.prior,
            likelihood=M.likelihood,
            proposal=_ShiftedBootstrap(),
            n_particles=200,
            seed=seed,
        )
        ratios.append(np.exp(pf.run(z).log_evidence - exact))
    r = np.asarray(ratios)
    assert abs(r.mean() - 1.0) < 3.0 * r.std(ddof=1) / np.sqrt(r.size), r.mean()


class _Switch:
    """A likelihood that gives every particle weight zero while ``off`` is set."""

    def __init__(self):
        self.off = False
        self.inner = M.likelihood

    def log_likelihood(self, states, observation):
        out = self.inner.log_likelihood(states, observation)
        return np.full_like(out, -np.inf) if self.off else out


@pytest.mark.parametrize(
    "proposal", [None, smc.GaussianRandomWalkProposal(0.45)], ids=["bootstrap", "random_walk"]
)
def test_a_retry_after_degenerate_weights_replays_the_frame(proposal):
    lik = _Switch()
    kw = dict(initial=M.initial, prior=M.prior, proposal=proposal, n_particles=40, seed=4)
    pf = smc.ParticleFilter(likelihood=lik, **kw)
    pf.step(M.observations[0])
    pf.step(M.observations[1])
    lik.off = True
    with pytest.raises(smc.DegenerateWeightsError):
        pf.step(M.observations[2])
    lik.off = False
    pf.step(M.observations[2])
    ref = smc.ParticleFilter(likelihood=M.likelihood, **kw).run(M.observations[:3])
    np.testing.assert_array_equal(pf.particles.states, ref.final_particles.states)
    np.testing.assert_array_equal(pf.particles.log_weights, ref.final_particles.log_weights)


def test_ess_from_log_weights_rejects_nan_and_inf():
    assert smc.ess_from_log_weights(np.array([-np.inf, -np.inf])) == 0.0
    assert smc.ess_from_log_weights(np.array([0.0, -np.inf])) == 1.0
    for bad, shown in ((np.nan, "nan"), (np.inf, "inf")):
        with pytest.raises(ValueError, match=f"entry 1 is {shown}"):
            smc.ess_from_log_weights(np.array([0.0, bad, 1.0]))
