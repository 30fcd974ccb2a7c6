"""AnnealedUpdate: a search with no evidence estimate that homes in on the likelihood's mode."""

from __future__ import annotations

import numpy as np
import pytest

import smc
from tests.smc.models import model_4d


def _problem(dim: int):
    """A broad initial, slow dynamics and a sharp, fully observed likelihood."""
    init = smc.GaussianInitial(np.zeros(dim), 4.0 * np.eye(dim))
    prior = smc.LinearGaussianPrior(np.eye(dim), 0.1 * np.eye(dim))
    lik = smc.LinearGaussianLikelihood(np.eye(dim), 0.01 * np.eye(dim))
    z = np.linspace(1.7, -0.8, dim)[None, :] + np.array([[0.0], [0.1], [0.2]])
    return init, prior, lik, z


def _errors(dim: int, layers: int, seeds=range(20), n: int = 30, **kwargs) -> np.ndarray:
    """Mean over seeds of |search mean - posterior mode| / posterior scale, per frame."""
    init, prior, lik, z = _problem(dim)
    kf = smc.kalman_filter(init, prior, lik, z)  # Gaussian: posterior mean = mode
    scale = np.sqrt(np.trace(kf.covs, axis1=1, axis2=2))
    out = []
    for seed in seeds:
        pf = smc.ParticleFilter(
            initial=init,
            prior=prior,
            likelihood=lik,
            n_particles=n,
            update=smc.AnnealedUpdate(layers=layers, **kwargs),
            seed=seed,
        )
        res = pf.run(z)
        out.append(np.linalg.norm(res.means - kf.means, axis=1) / scale)
    return np.mean(out, axis=0)


def test_more_layers_home_in_on_the_mode_1d():
    one, eight = _errors(1, 1), _errors(1, 8)
    assert (eight < 0.5).all(), eight
    assert (eight < 0.2 * one).all(), (one, eight)


def test_more_layers_home_in_on_the_mode_4d():
    e1, e3, e8 = _errors(4, 1), _errors(4, 3), _errors(4, 8)
    assert (e8 < e3).all() and (e3 < e1).all(), (e1, e3, e8)
    assert e8[-1] < 1.0, e8
    parts = _errors(4, 8, partitions=[[0, 1], [2, 3]])
    assert parts[-1] < 1.0 and (parts < e1).all(), parts


def test_evidence_is_nan_and_the_filter_keeps_going():
    m = model_4d()
    pf = smc.ParticleFilter(
        initial=m.initial,
        prior=m.prior,
        likelihood=m.likelihood,
        update=smc.AnnealedUpdate(layers=4),
        n_particles=100,
        seed=0,
    )
    seen = []
    res = pf.run(m.observations, callback=lambda t, ps, d: seen.append(d) and None)
    assert res.n_frames == len(m.observations) and not res.stopped_early
    assert np.isnan(res.log_evidence) and np.isnan(pf.log_evidence)
    assert np.isnan(res.log_evidence_increments).all()
    assert np.isnan(res.log_evidence_path).all()
    assert all(np.isnan(d.log_evidence) for d in seen)
    assert np.isfinite(res.means).all() and np.isfinite(res.ess).all()
    np.testing.assert_allclose(res.final_particles.weights.sum(), 1.0)


def test_diagnostics_report_layers_and_evaluations():
    m = model_4d()
    n, layers = 80, 6
    pf = smc.ParticleFilter(
        initial=m.initial,
        prior=m.prior,
        likelihood=m.likelihood,
        update=smc.AnnealedUpdate(layers=layers),
        n_particles=n,
        seed=0,
    )
    res = pf.run(m.observations[:5])
    np.testing.assert_array_equal(res.stages, layers)  # frame 0 is annealed too
    np.testing.assert_array_equal(res.n_likelihood_evals, layers * n)
    for betas in res.betas:
        assert len(betas) == layers and all(0.0 < b <= 1.0 for b in betas)


def test_each_layer_keeps_the_survival_rate():
    """One layer from uniform weights: the set's ESS / N is the survival rate (beta < 1)."""
    init, prior, lik, z = _problem(2)
    for survival in (0.2, 0.5, 0.8):
        pf = smc.ParticleFilter(
            initial=init,
            prior=prior,
            likelihood=lik,
            update=smc.AnnealedUpdate(layers=1, survival=survival),
            n_particles=500,
            seed=1,
        )
        diag = pf.step(z[0])
        assert diag.betas[0] < 1.0
        assert diag.ess / 500 == pytest.approx(survival, abs=1e-3)


def test_partitioned_layers_diffuse_one_group_at_a_time():
    grid = np.column_stack([np.linspace(-2, 2, 40), np.linspace(-1, 3, 40)])

    class Fixed:
        def sample(self, n, rng):
            return grid.copy()

    pf = smc.ParticleFilter(
        initial=Fixed(),
        prior=smc.LinearGaussianPrior(np.eye(2), 0.1 * np.eye(2)),
        likelihood=smc.LinearGaussianLikelihood(np.eye(2), 0.5 * np.eye(2)),
        update=smc.AnnealedUpdate(layers=2, partitions=[[1], [0]]),
        n_particles=40,
        seed=0,
    )
    pf.step(np.array([0.0, 1.0]))
    x = pf.particles.states
    assert np.isin(x[:, 0], grid[:, 0]).all()  # group [0] is second: not diffused yet
    assert not np.isin(x[:, 1], grid[:, 1]).any()  # group [1] diffused after layer 0


def test_annealed_is_deterministic_per_seed():
    m = model_4d()

    def run(seed):
        pf = smc.ParticleFilter(
            initial=m.initial,
            prior=m.prior,
            likelihood=m.likelihood,
            proposal=smc.GaussianRandomWalkProposal(m.rw_cov),
            update=smc.AnnealedUpdate(layers=3, partitions=[[0, 1], [2, 3]]),
            n_particles=50,
            seed=seed,
        )
        return pf.run(m.observations)

    a, b, c = run(7), run(7), run(8)
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.final_particles.states, b.final_particles.states)
    assert a.betas == b.betas
    assert not np.array_equal(a.means, c.means)


@pytest.mark.parametrize(
    "kwargs,exc,match",
    [
        ({"layers": 0}, ValueError, "layers"),
        ({"layers": 2.0}, TypeError, "layers"),
        ({"survival": 0.0}, ValueError, "survival"),
        ({"survival": 1.0}, ValueError, "survival"),
        ({"survival": "half"}, TypeError, "survival"),
        ({"diffusion": -1.0}, ValueError, "diffusion"),
        ({"diffusion": float("inf")}, ValueError, "diffusion"),
        ({"shrink": 0.0}, ValueError, "shrink"),
        ({"shrink": 1.5}, ValueError, "shrink"),
        ({"partitions": [[0], [0]]}, ValueError, r"partitions\[1\]\[0\]=0 duplicates"),
    ],
)
def test_bad_arguments_name_the_argument(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        smc.AnnealedUpdate(**kwargs)


def test_bad_plugins_are_rejected_at_construction():
    m = model_4d()
    kw = {"initial": m.initial, "prior": m.prior, "likelihood": m.likelihood}
    with pytest.raises(ValueError, match=r"partitions\[1\]\[1\]=4 is out of range for a 4-D"):
        smc.ParticleFilter(**kw, update=smc.AnnealedUpdate(partitions=[[0, 1], [2, 4]]))
    with pytest.raises(ValueError, match="AnnealedUpdate supports weighting='standard' only"):
        smc.ParticleFilter(**kw, weighting="marginal", update=smc.AnnealedUpdate())
