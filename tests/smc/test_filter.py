"""ParticleFilter behaviour: invariants, determinism, online use, callbacks, plug-in protocol."""

from __future__ import annotations

import numpy as np
import pytest

import smc
from tests.smc.models import model_1d, model_4d

M4 = model_4d()


def _pf(model=M4, **kw):
    args = dict(
        initial=model.initial,
        prior=model.prior,
        likelihood=model.likelihood,
        n_particles=200,
        seed=3,
    )
    args.update(kw)
    return smc.ParticleFilter(**args)


def test_example_with_every_component_named_runs():
    mean, cov = np.zeros(2), np.eye(2)
    A, Q, H, R = 0.9 * np.eye(2), 0.1 * np.eye(2), np.eye(2), 0.5 * np.eye(2)
    pf = smc.ParticleFilter(
        initial=smc.GaussianInitial(mean, cov),
        prior=smc.LinearGaussianPrior(A, Q),
        proposal=smc.BootstrapProposal(),
        likelihood=smc.LinearGaussianLikelihood(H, R),
        resampler=smc.SystematicResampler(),
        n_particles=1000,
        weighting="standard",
        ess_threshold=0.5,
        seed=0,
    )
    observations = np.random.default_rng(0).normal(size=(7, 2))
    result = pf.run(observations)
    assert result.means.shape == (7, 2) and result.covs.shape == (7, 2, 2)
    assert result.ess.shape == (7,) and result.resampled.dtype == bool
    assert isinstance(result.log_evidence, float) and np.isfinite(result.log_evidence)
    assert result.log_evidence_increments.shape == (7,) and result.times.shape == (7,)
    assert np.isclose(result.log_evidence, result.log_evidence_increments.sum())
    assert not result.resampled[0]


@pytest.mark.parametrize("weighting", ["standard", "marginal"])
@pytest.mark.parametrize("proposal", [smc.BootstrapProposal(), smc.GaussianRandomWalkProposal(0.3)])
def test_fixed_seed_is_bit_identical_and_seeds_differ(weighting, proposal):
    z = M4.observations[:5]
    a = _pf(weighting=weighting, proposal=proposal).run(z)
    b = _pf(weighting=weighting, proposal=proposal).run(z)
    c = _pf(weighting=weighting, proposal=proposal, seed=4).run(z)
    for field in ("means", "covs", "ess", "log_evidence_increments"):
        assert np.array_equal(getattr(a, field), getattr(b, field))
    assert np.array_equal(a.final_particles.states, b.final_particles.states)
    assert not np.array_equal(a.means, c.means)


def test_run_twice_replays_and_reset_reseeds():
    z = M4.observations[:4]
    pf = _pf()
    first = pf.run(z)
    assert np.array_equal(pf.run(z).means, first.means)
    pf.reset(seed=99)
    other = pf.run(z, reset=False)
    assert not np.array_equal(other.means, first.means)
    assert np.array_equal(_pf(seed=99).run(z).means, other.means)


def test_generator_seed_is_used_and_not_replayed():
    z = M4.observations[:3]
    pf = _pf(seed=np.random.default_rng(5))
    a, b = pf.run(z), pf.run(z)
    assert not np.array_equal(a.means, b.means)


@pytest.mark.parametrize("resampler", sorted(smc.RESAMPLERS))
def test_marginal_equals_bootstrap_when_proposal_is_prior_and_resampling(resampler):
    z = M4.observations[:6]
    kw = dict(
        proposal=smc.BootstrapProposal(), resampler=smc.make_resampler(resampler), ess_threshold=1.0
    )
    std = _pf(weighting="standard", **kw).run(z)
    mar = _pf(weighting="marginal", **kw).run(z)
    np.testing.assert_allclose(
        mar.final_particles.log_weights, std.final_particles.log_weights, rtol=0, atol=1e-9
    )
    np.testing.assert_allclose(
        mar.log_evidence_increments, std.log_evidence_increments, rtol=0, atol=1e-9
    )
    np.testing.assert_allclose(mar.means, std.means, rtol=0, atol=1e-9)


def test_marginal_differs_from_standard_without_resampling():
    z = M4.observations[:4]
    std = _pf(weighting="standard", ess_threshold=0.0).run(z)
    mar = _pf(weighting="marginal", ess_threshold=0.0).run(z)
    assert np.array_equal(std.final_particles.states, mar.final_particles.states)
    assert not np.allclose(std.final_particles.log_weights, mar.final_particles.log_weights)
    assert mar.ess[-1] > std.ess[-1]  # the mixture weights do not accumulate degeneracy


def test_block_size_does_not_change_the_marginal_weights():
    z = M4.observations[:4]
    prop = smc.GaussianRandomWalkProposal(0.3)
    a = _pf(weighting="marginal", proposal=prop, block_size=7).run(z)
    b = _pf(weighting="marginal", proposal=prop, block_size=10_000).run(z)
    np.testing.assert_allclose(
        a.final_particles.log_weights, b.final_particles.log_weights, atol=1e-10
    )


def test_marginal_mixture_matches_a_direct_computation():
    rng = np.random.default_rng(0)
    prior = M4.prior
    old = rng.normal(size=(30, 4))
    new = rng.normal(size=(11, 4))
    lw = np.log(rng.dirichlet(np.ones(30)))
    direct = np.log(np.exp(prior.log_density(new, old) + lw).sum(axis=1))
    got = smc.log_mixture_density(lambda b: prior.log_density(b, old), new, lw, block_size=4)
    np.testing.assert_allclose(got, direct, rtol=1e-12)


def test_ess_threshold_controls_resampling():
    z = M4.observations[:8]
    assert not _pf(ess_threshold=0.0).run(z).resampled.any()
    always = _pf(ess_threshold=1.0).run(z).resampled
    assert not always[0] and always[1:].all()
    res = _pf(ess_threshold=0.5).run(z)
    # resampling at frame t happens exactly when the ESS of frame t-1 fell below N/2
    assert np.array_equal(res.resampled[1:], res.ess[:-1] < 100)


def test_step_matches_run_and_exposes_particles():
    z = M4.observations[:5]
    pf = _pf()
    assert pf.particles is None and pf.frame == -1
    diags = [pf.step(obs) for obs in z]
    assert pf.frame == 4 and isinstance(pf.particles, smc.ParticleSet)
    ref = _pf().run(z)
    assert [d.frame for d in diags] == list(range(5))
    np.testing.assert_array_equal([d.ess for d in diags], ref.ess)
    np.testing.assert_array_equal(
        [d.log_evidence_increment for d in diags], ref.log_evidence_increments
    )
    assert diags[-1].log_evidence == pytest.approx(ref.log_evidence)
    np.testing.assert_array_equal(pf.particles.mean, ref.means[-1])
    assert all(d.time_s >= 0 for d in diags)


def test_callback_records_and_stops():
    z = M4.observations[:8]
    seen = []

    def cb(t, ps, diag):
        seen.append((t, ps.mean.copy(), diag.ess))
        return t == 2

    res = _pf().run(z, callback=cb)
    assert res.stopped_early and res.n_frames == 3 and [s[0] for s in seen] == [0, 1, 2]
    np.testing.assert_array_equal(np.stack([s[1] for s in seen]), res.means)


def test_particle_set_is_read_only_and_consistent():
    res = _pf().run(M4.observations[:3])
    ps = res.final_particles
    with pytest.raises(ValueError):
        ps.states[0, 0] = 1.0
    assert ps.weights.sum() == pytest.approx(1.0)
    assert ps.ess == pytest.approx(1.0 / np.sum(ps.weights**2))
    np.testing.assert_allclose(ps.cov, np.cov(ps.states.T, aweights=ps.weights, bias=True))
    assert ps.ancestors.shape == (200,)


def test_arbitrary_observation_objects_reach_the_plugins():
    class DictLikelihood:
        def log_likelihood(self, states, observation):
            return -0.5 * np.sum((states - observation["target"]) ** 2, axis=1)

    m = model_1d()
    frames = ({"target": float(t)} for t in range(4))  # a generator of dicts
    pf = smc.ParticleFilter(
        initial=m.initial, prior=m.prior, likelihood=DictLikelihood(), n_particles=300, seed=0
    )
    res = pf.run(frames)
    assert res.n_frames == 4 and res.means[-1, 0] > 1.0


def test_duck_typed_plugins_without_inheritance():
    class Init:
        def sample(self, n, rng):
            return rng.normal(size=(n, 1))

    class Walk:
        def sample(self, states, rng):
            return states + rng.normal(size=states.shape)

    class Lik:
        def log_likelihood(self, states, observation):
            return -0.5 * (states[:, 0] - observation) ** 2

    res = smc.ParticleFilter(
        initial=Init(), prior=Walk(), likelihood=Lik(), n_particles=50, seed=1
    ).run([0.0, 1.0, 2.0])
    assert res.means.shape == (3, 1)
    assert isinstance(Lik(), smc.Likelihood) and isinstance(Init(), smc.Initial)


def test_n_particles_one_works():
    res = _pf(n_particles=1).run(M4.observations[:3])
    assert np.all(res.ess == 1.0) and np.isfinite(res.log_evidence)
