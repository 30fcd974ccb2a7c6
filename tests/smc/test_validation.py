"""Bad input raises errors naming the argument; all-zero weights raise a catchable error."""

from __future__ import annotations

import numpy as np
import pytest

import smc
from tests.smc.models import model_1d

M = model_1d()


def _pf(**kw):
    args = dict(initial=M.initial, prior=M.prior, likelihood=M.likelihood, n_particles=50, seed=0)
    args.update(kw)
    return smc.ParticleFilter(**args)


@pytest.mark.parametrize(
    "n, exc", [(0, ValueError), (-3, ValueError), (2.5, TypeError), (True, TypeError)]
)
def test_bad_n_particles(n, exc):
    with pytest.raises(exc, match="n_particles"):
        _pf(n_particles=n)


def test_unknown_weighting():
    with pytest.raises(ValueError, match="weighting"):
        _pf(weighting="mixture")


@pytest.mark.parametrize("thr", [-0.1, 1.5])
def test_bad_ess_threshold(thr):
    with pytest.raises(ValueError, match="ess_threshold"):
        _pf(ess_threshold=thr)


@pytest.mark.parametrize("arg", ["initial", "prior", "likelihood", "proposal", "resampler"])
def test_plugins_without_the_protocol_are_rejected(arg):
    with pytest.raises(TypeError, match=arg):
        _pf(**{arg: object()})


def test_bad_seed():
    with pytest.raises(TypeError, match="seed"):
        _pf(seed="abc")


def test_mismatched_plugin_dimensions():
    with pytest.raises(ValueError, match="dimension"):
        _pf(prior=smc.LinearGaussianPrior(np.eye(2), np.eye(2)))


def test_mismatched_observation_shape():
    with pytest.raises(ValueError, match="observation must have shape"):
        _pf().run(np.zeros((3, 2)))


def test_non_finite_observations_named_with_frame():
    z = np.zeros((4, 1))
    z[2, 0] = np.nan
    with pytest.raises(ValueError, match="observations must be finite: frame 2"):
        _pf().run(z)
    pf = _pf()
    pf.step(np.zeros(1))
    with pytest.raises(ValueError, match="observation at frame 1"):
        pf.step(np.array([np.inf]))


def test_empty_and_non_iterable_observations():
    with pytest.raises(ValueError, match="at least one frame"):
        _pf().run(np.zeros((0, 1)))
    with pytest.raises(TypeError, match="observations"):
        _pf().run(3.0)


class _BadLikelihood:
    def __init__(self, out):
        self.out = out

    def log_likelihood(self, states, observation):
        return self.out(states)


@pytest.mark.parametrize(
    "out, match",
    [
        (lambda x: np.full(x.shape[0], np.nan), "NaN"),
        (lambda x: np.zeros(x.shape[0] + 1), "shape"),
        (lambda x: np.zeros((x.shape[0], 1)), "shape"),
        (lambda x: np.full(x.shape[0], np.inf), r"\+inf"),
    ],
)
def test_bad_likelihood_output_named(out, match):
    with pytest.raises(ValueError, match=f"likelihood.log_likelihood.*{match}"):
        _pf(likelihood=_BadLikelihood(out)).run(np.zeros((2, 1)))


def test_all_zero_weights_raise_degenerate_error_and_keep_state():
    calls = {"n": 0}

    def out(x):
        calls["n"] += 1
        return np.zeros(x.shape[0]) if calls["n"] < 3 else np.full(x.shape[0], -np.inf)

    pf = _pf(likelihood=_BadLikelihood(out))
    pf.step(0.0)
    pf.step(0.0)
    before = pf.particles
    with pytest.raises(smc.DegenerateWeightsError) as info:
        pf.step(0.0)
    assert info.value.frame == 2 and "frame 2" in str(info.value)
    assert isinstance(info.value, smc.SMCError)
    assert pf.particles is before and pf.frame == 1


def test_bad_proposal_output_named():
    class Bad:
        def propose(self, parents, observation, rng, prior):
            return parents[:, :0]

        def log_density_paired(self, new, parents, observation, prior):
            return np.zeros(new.shape[0])

    with pytest.raises(ValueError, match="proposal.propose"):
        _pf(proposal=Bad()).run(np.zeros((2, 1)))


def test_bad_resampler_output_named():
    with pytest.raises(ValueError, match="resampler"):
        _pf(resampler=lambda w, rng: np.full(w.shape[0], w.shape[0]), ess_threshold=1.0).run(
            np.zeros((2, 1))
        )


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: smc.GaussianInitial([0.0, 1.0], np.eye(3)), "cov"),
        (lambda: smc.GaussianInitial([0.0], [[-1.0]]), "positive definite"),
        (lambda: smc.LinearGaussianPrior(np.ones((2, 3)), np.eye(2)), "A"),
        (lambda: smc.LinearGaussianPrior(np.eye(2), [[1.0, 0.5], [0.0, 1.0]]), "symmetric"),
        (lambda: smc.LinearGaussianLikelihood(np.eye(2), np.eye(3)), "R"),
        (lambda: smc.LinearGaussianLikelihood([[np.nan]], 1.0), "H"),
        (lambda: smc.GaussianRandomWalkProposal(-1.0), "cov"),
    ],
)
def test_plugin_constructor_validation(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_plugin_state_shape_validation():
    with pytest.raises(ValueError, match="states"):
        M.prior.sample(np.zeros((3, 2)), np.random.default_rng(0))
    with pytest.raises(ValueError, match="new"):
        M.prior.log_density(np.zeros((3, 2)), np.zeros((3, 1)))
