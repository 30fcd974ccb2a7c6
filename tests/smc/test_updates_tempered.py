"""TemperedUpdate matches the Kalman filter; a wrong MCMC move is caught by the same check.

Same statistics as ``test_kalman_oracle.py``: over 50 fixed seeds the mean of
exp(log Zhat - log Z) is within 3 standard errors of 1 and every filtered mean is within 5
standard errors of the Kalman mean. The sharp 1-D model needs several tempering stages per
frame, so the stages, the internal resampling and the moves are all exercised.
"""

from __future__ import annotations

import numpy as np
import pytest

import smc
from smc.updates import moves
from tests.smc.models import model_1d, model_4d
from tests.smc.update_models import compare_update_to_kalman, sharp_1d

SHARP = sharp_1d()
MODEL_4D = model_4d()

FAST = {("bootstrap", 0.5), ("random_walk", 1.0), ("random_walk", 0.0)}


def _sharp_filter(update: object, n_particles: int = 100) -> smc.ParticleFilter:
    """The sharp 1-D model's filter with ``update``."""
    return smc.ParticleFilter(
        initial=SHARP.initial,
        prior=SHARP.prior,
        likelihood=SHARP.likelihood,
        update=update,
        n_particles=n_particles,
        seed=0,
    )


def _cases() -> list:
    out = []
    for proposal in ("bootstrap", "random_walk"):
        for threshold in (0.0, 0.5, 1.0):
            marks = () if (proposal, threshold) in FAST else (pytest.mark.slow,)
            out.append(pytest.param(proposal, threshold, "standard", marks=marks,
                                    id=f"{proposal}-{threshold}"))  # fmt: skip
    # marginal stage-0 weights with the parents redrawn from P(a | x): still exact
    for threshold in (0.5, 1.0):
        out.append(pytest.param("random_walk", threshold, "marginal",
                                id=f"random_walk-{threshold}-marginal"))  # fmt: skip
    return out


@pytest.mark.parametrize("proposal,threshold,weighting", _cases())
def test_tempered_matches_kalman(proposal, threshold, weighting):
    c = compare_update_to_kalman(
        SHARP,
        proposal,
        smc.TemperedUpdate(target_ess=0.5),
        threshold,
        n_particles=100,
        n_frames=4 if threshold == 0.0 else 6,
        weighting=weighting,
    )
    assert c.mean_stages > 2.0, c  # the likelihood is sharp: tempering really happens
    assert c.evidence_ok, c
    assert c.means_ok, c
    assert c.scaled_mse < 9.0, c
    if threshold == 1.0:
        assert c.resample_fraction == 1.0
    if threshold == 0.0:
        assert c.resample_fraction == 0.0


@pytest.mark.parametrize(
    "chain_length,threshold,proposal,weighting",
    [
        (5, 0.5, "bootstrap", "standard"),
        (5, 1.0, "bootstrap", "standard"),
        (5, 0.5, "random_walk", "marginal"),  # the parents redrawn from P(a | x) too
        pytest.param(20, 0.5, "bootstrap", "standard", marks=pytest.mark.slow),
        pytest.param(20, 1.0, "random_walk", "standard", marks=pytest.mark.slow),
    ],
)
def test_waste_free_matches_kalman(chain_length, threshold, proposal, weighting):
    """Waste-free stages (every state of N / P chains kept) target the same posterior."""
    c = compare_update_to_kalman(
        SHARP,
        proposal,
        smc.TemperedUpdate(target_ess=0.5, chain_length=chain_length),
        threshold,
        n_particles=100,
        n_frames=6,
        weighting=weighting,
    )
    assert c.mean_stages > 2.0, c
    assert c.evidence_ok, c
    assert c.means_ok, c


def test_waste_free_with_a_wrong_move_fails_the_check():
    wrong = smc.TemperedUpdate(target_ess=0.5, chain_length=5, move=_rwm_without_transition)
    c = compare_update_to_kalman(SHARP, "bootstrap", wrong, 0.5, n_particles=100, n_frames=6)
    assert not (c.evidence_ok and c.means_ok), c


def test_waste_free_costs_chain_moves_over_n_over_p_particles():
    pf = _sharp_filter(smc.TemperedUpdate(chain_length=4, n_moves=7))
    res = pf.run(SHARP.observations[:4])
    # stage 1: N evaluations; each later stage: 25 chains x 3 moves (n_moves unused)
    np.testing.assert_array_equal(res.n_likelihood_evals, 100 + 75 * (res.stages - 1))
    assert (res.stages[1:] > 1).all()


def test_waste_free_refuses_a_chain_length_that_does_not_divide_n():
    pf = _sharp_filter(smc.TemperedUpdate(chain_length=7))
    with pytest.raises(ValueError, match=r"chain_length \(7\) must divide .* particles \(100\)"):
        pf.run(SHARP.observations[:3])


def test_redrawn_ancestors_follow_their_conditional():
    """P(a = k | x) ∝ w^k p(x | x^k): a child next to one parent gets that parent; the
    frequencies over many draws match the conditional."""
    from smc.weighting import redraw_ancestors

    prior = smc.LinearGaussianPrior([[1.0]], [[1.0]])
    old = np.array([[-3.0], [0.0], [3.0]])
    log_prev = np.log([0.2, 0.3, 0.5])
    new = np.full((20000, 1), 0.5)
    a, log_f = redraw_ancestors(new, log_prev, lambda b: prior.log_density(b, old),
                                np.random.default_rng(0), block_size=700)  # fmt: skip
    p = np.exp(log_prev - 0.5 * (0.5 - old[:, 0]) ** 2)
    np.testing.assert_allclose(log_f, np.log(p.sum()) - 0.5 * np.log(2 * np.pi), rtol=1e-12)
    p /= p.sum()
    np.testing.assert_allclose(np.bincount(a, minlength=3) / len(a), p, atol=0.01)
    far, _ = redraw_ancestors(np.array([[6.0], [-6.0]]), log_prev,
                              lambda b: prior.log_density(b, old), np.random.default_rng(1))
    np.testing.assert_array_equal(far, [2, 0])


@pytest.mark.slow
def test_tempered_cess_matches_kalman_4d():
    c = compare_update_to_kalman(
        MODEL_4D,
        "random_walk",
        smc.TemperedUpdate(target_ess=0.9, criterion="cess"),
        0.5,
        n_particles=100,
        n_frames=4,
    )
    assert c.mean_stages > 2.0, c
    assert c.evidence_ok, c
    assert c.means_ok, c


def _rwm_without_transition(states, log_target, target, rng):
    """WRONG: a random-walk move that targets p(z | x)^beta alone, omitting p(x | parent)."""
    n, dims = states.shape[0], target.dims
    proposed = states.copy()
    proposed[:, dims] += rng.standard_normal((n, dims.size)) @ target.chol.T
    log_new = target.log_density(proposed) - target.log_transition(proposed)
    log_old = log_target - target.log_transition(states)
    accept = np.log(rng.random(n)) < log_new - log_old
    return np.where(accept[:, None], proposed, states)


def _prior_proposal_move(prior):
    """A correct custom kernel: independence MH proposing from p(. | parent), so the
    acceptance ratio is the tempered likelihood ratio (random walk at frame 0)."""

    def move(states, log_target, target, rng):
        if target.parents is None:
            return smc.random_walk_metropolis(states, log_target, target, rng)
        proposed = prior.sample(target.parents, rng)
        log_new = target.log_density(proposed) - target.log_transition(proposed)
        log_old = log_target - target.log_transition(states)
        accept = np.log(rng.random(states.shape[0])) < log_new - log_old
        return np.where(accept[:, None], proposed, states)

    return move


@pytest.mark.parametrize(
    "proposal", ["bootstrap", pytest.param("random_walk", marks=pytest.mark.slow)]
)
def test_a_move_that_omits_the_transition_density_fails_the_check(proposal):
    """The oracle has power: the same check rejects a move that is not invariant for
    p(x | parent) p(z | x)^beta."""
    wrong = smc.TemperedUpdate(target_ess=0.5, move=_rwm_without_transition)
    c = compare_update_to_kalman(SHARP, proposal, wrong, 0.5, n_particles=100, n_frames=6)
    assert not (c.evidence_ok and c.means_ok), c


@pytest.mark.parametrize(
    "move",
    [
        pytest.param(_prior_proposal_move(SHARP.prior), id="custom"),
        pytest.param(smc.IndependentMetropolis(fraction=0.5, inflation=1.5), id="independent"),
        pytest.param(smc.IndependentMetropolis(fraction=1.0, inflation=1.5), id="independent-all"),
    ],
)
def test_a_correct_move_kernel_passes_the_check(move):
    c = compare_update_to_kalman(
        SHARP, "bootstrap", smc.TemperedUpdate(move=move), 0.5, n_particles=100, n_frames=6
    )
    assert c.mean_stages > 2.0, c
    assert c.evidence_ok, c
    assert c.means_ok, c


def test_frame_zero_is_tempered_when_initial_has_a_density():
    pf = smc.ParticleFilter(
        initial=SHARP.initial,
        prior=SHARP.prior,
        likelihood=SHARP.likelihood,
        update=smc.TemperedUpdate(),
        n_particles=200,
        seed=1,
    )
    diag = pf.step(SHARP.observations[0])
    assert diag.stages > 1
    assert diag.betas[-1] == 1.0 and list(diag.betas) == sorted(diag.betas)
    assert diag.n_likelihood_evals == 200 * (1 + 2 * (diag.stages - 1))

    class NoDensity:
        def sample(self, n, rng):
            return SHARP.initial.sample(n, rng)

    pf = smc.ParticleFilter(
        initial=NoDensity(),
        prior=SHARP.prior,
        likelihood=SHARP.likelihood,
        update=smc.TemperedUpdate(),
        n_particles=200,
        seed=1,
    )
    diag = pf.step(SHARP.observations[0])
    assert (diag.stages, diag.n_likelihood_evals, diag.betas) == (1, 200, (1.0,))


def test_tempered_frame_zero_evidence_is_unbiased():
    """Frame 0 alone (tempering from the initial density) with a very sharp likelihood."""
    m = model_1d()
    z = m.observations[:1]
    lik = smc.LinearGaussianLikelihood([[1.0]], [[0.01]])
    exact = smc.kalman_filter(m.initial, m.prior, lik, z).log_evidence
    ratios, stages = [], []
    for seed in range(100):
        pf = smc.ParticleFilter(
            initial=m.initial,
            prior=m.prior,
            likelihood=lik,
            update=smc.TemperedUpdate(target_ess=0.7),
            n_particles=50,
            seed=seed,
        )
        res = pf.run(z)
        ratios.append(np.exp(res.log_evidence - exact))
        stages.append(res.stages[0])
    r = np.asarray(ratios)
    assert np.mean(stages) > 3
    assert abs(r.mean() - 1.0) < 3.0 * r.std(ddof=1) / np.sqrt(r.size), r.mean()


def test_max_stages_one_is_the_importance_update_in_distribution():
    pf = _sharp_filter(smc.TemperedUpdate(max_stages=1))
    res = pf.run(SHARP.observations)
    assert (res.stages == 1).all()
    assert (res.n_likelihood_evals == 100).all()


def test_fixed_scale_and_no_moves_run_and_count():
    for update in (smc.TemperedUpdate(scale=0.5), smc.TemperedUpdate(n_moves=0)):
        pf = smc.ParticleFilter(
            initial=SHARP.initial,
            prior=SHARP.prior,
            likelihood=SHARP.likelihood,
            update=update,
            n_particles=100,
            seed=0,
        )
        res = pf.run(SHARP.observations[:4])
        expected = 100 * (1 + update.n_moves * (res.stages - 1))
        np.testing.assert_array_equal(res.n_likelihood_evals, expected)
        assert np.isfinite(res.log_evidence)


def test_marginal_weighting_needs_pairwise_densities():
    class PairedOnly:  # a prior with paired densities alone cannot mix over the parents
        def sample(self, states, rng):
            return SHARP.prior.sample(states, rng)

        def log_density_paired(self, new, old):
            return SHARP.prior.log_density_paired(new, old)

    with pytest.raises(TypeError, match="log_density"):
        smc.ParticleFilter(
            initial=SHARP.initial,
            prior=PairedOnly(),
            likelihood=SHARP.likelihood,
            weighting="marginal",
            update=smc.TemperedUpdate(),
        )


@pytest.mark.parametrize(
    "kwargs,exc,match",
    [
        ({"target_ess": 0.0}, ValueError, "target_ess"),
        ({"target_ess": 1.0}, ValueError, "target_ess"),
        ({"target_ess": "half"}, TypeError, "target_ess"),
        ({"criterion": "kl"}, ValueError, "criterion"),
        ({"n_moves": -1}, ValueError, "n_moves"),
        ({"n_moves": 1.5}, TypeError, "n_moves"),
        ({"max_stages": 0}, ValueError, "max_stages"),
        ({"scale": -1.0}, ValueError, "scale"),
        ({"scale": float("nan")}, ValueError, "scale"),
        ({"move": 3}, TypeError, "move"),
        ({"chain_length": 1}, ValueError, "chain_length"),
        ({"chain_length": 2.5}, TypeError, "chain_length"),
        ({"chain_length": True}, TypeError, "chain_length"),
    ],
)
def test_bad_arguments_name_the_argument(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        smc.TemperedUpdate(**kwargs)


def test_prior_without_paired_density_is_rejected():
    class SampleOnly:
        def sample(self, states, rng):
            return SHARP.prior.sample(states, rng)

    with pytest.raises(TypeError, match="prior must implement log_density_paired"):
        smc.ParticleFilter(
            initial=SHARP.initial,
            prior=SampleOnly(),
            likelihood=SHARP.likelihood,
            update=smc.TemperedUpdate(),
        )


def _independent_without_correction(states, log_target, target, rng):
    """WRONG: independent proposals from the cloud's Gaussian accepted by the target ratio
    alone, without the proposal densities g(x) / g(x*)."""
    n, dims = states.shape[0], target.dims
    chol = np.linalg.cholesky(target.cloud_cov + 1e-12 * np.eye(dims.size))
    proposed = states.copy()
    proposed[:, dims] = target.cloud_mean + rng.standard_normal((n, dims.size)) @ chol.T
    accept = np.log(rng.random(n)) < target.log_density(proposed) - log_target
    return np.where(accept[:, None], proposed, states)


def test_independent_proposals_without_their_density_fail_the_check():
    wrong = smc.TemperedUpdate(move=_independent_without_correction)
    c = compare_update_to_kalman(SHARP, "bootstrap", wrong, 0.5, n_particles=100, n_frames=6)
    assert not (c.evidence_ok and c.means_ok), c


@pytest.mark.parametrize(
    "kwargs,exc,match",
    [
        ({"fraction": 0.0}, ValueError, "fraction"),
        ({"fraction": 1.5}, ValueError, "fraction"),
        ({"fraction": "half"}, TypeError, "fraction"),
        ({"inflation": -1.0}, ValueError, "inflation"),
        ({"inflation": float("nan")}, ValueError, "inflation"),
    ],
)
def test_independent_metropolis_bad_arguments_name_the_argument(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        smc.IndependentMetropolis(**kwargs)


def test_independent_metropolis_refuses_a_target_without_the_cloud():
    target = smc.MoveTarget(
        beta=0.5, dims=np.array([0]), cov=np.eye(1), parents=None,
        evaluate=lambda x, p: (np.zeros(len(x)),) * 3, transition=lambda x, p: np.zeros(len(x)),
    )  # fmt: skip
    with pytest.raises(ValueError, match="cloud"):
        smc.IndependentMetropolis()(np.zeros((3, 1)), np.zeros(3), target,
                                    np.random.default_rng(0))  # fmt: skip


def _stationary_after_moves(kernel, n_moves=20, n=20000):
    """Moments of exact N(0, 1) draws after ``n_moves`` of ``kernel`` on that target, the
    independent proposals centred off it (mean 1, sd 0.5 before inflation)."""
    rng = np.random.default_rng(8)
    x = rng.standard_normal((n, 1))

    def evaluate(states, parents):
        zero = np.zeros(states.shape[0])
        return zero, zero, -0.5 * states[:, 0] ** 2

    target = smc.MoveTarget(
        beta=1.0, dims=np.array([0]), cov=np.array([[0.5]]), parents=None, evaluate=evaluate,
        transition=lambda s, p: np.zeros(s.shape[0]), cloud_mean=np.array([1.0]),
        cloud_cov=np.array([[0.25]]),
    )  # fmt: skip
    for _ in range(n_moves):
        x = kernel(x, target.log_density(x), target, rng)
    return float(x.mean()), float(x.var())


def test_independent_metropolis_leaves_an_off_centre_target_invariant(monkeypatch):
    kernel = smc.IndependentMetropolis(fraction=1.0, inflation=1.5)
    mean, var = _stationary_after_moves(kernel)
    assert abs(mean) < 0.05 and abs(var - 1.0) < 0.08, (mean, var)
    # half of the proposal-density ratio with the wrong sign: the same check fails
    whiten = moves._whiten
    monkeypatch.setattr(moves, "_whiten", lambda chol, centred: -whiten(chol, centred))
    mean, var = _stationary_after_moves(kernel)
    assert not (abs(mean) < 0.05 and abs(var - 1.0) < 0.08), (mean, var)
