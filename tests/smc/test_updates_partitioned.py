"""PartitionedUpdate matches the Kalman filter on a block-diagonal model.

The likelihood's parts are per-group Gaussian log densities: exact factors (``scale=1``) or
not (``scale=0.5``, where only the final correction makes the weights right). Dropping the
final correction must fail the same check.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import smc
from tests.smc.update_models import GROUPS, BlockLikelihood, block_model, compare_update_to_kalman

EXACT = block_model(1.0)
HALF = block_model(0.5)
COUPLED = block_model(0.5, coupled=True)
MODELS = {"exact": EXACT, "half": HALF, "coupled": COUPLED}


class WithoutCorrection(smc.PartitionedUpdate):
    """WRONG: keeps the parts' weights, no final ``log p(z|x) - sum log g_j`` correction."""

    def _final_correction(self, ctx, x, parents, log_parts_sum):
        return np.zeros(x.shape[0])


FAST = {("exact", "bootstrap", 0.5), ("half", "random_walk", 0.5), ("coupled", "bootstrap", 1.0)}


def _cases() -> list:
    out = []
    for model in MODELS:
        for proposal in ("bootstrap", "random_walk"):
            for threshold in (0.0, 0.5, 1.0):
                case = (model, proposal, threshold)
                if model == "coupled" and case not in FAST | {("coupled", "random_walk", 0.5)}:
                    continue  # A coupling the groups is covered by two cases
                marks = () if case in FAST else (pytest.mark.slow,)
                out.append(pytest.param(*case, marks=marks, id="-".join(map(str, case))))
    return out


@pytest.mark.parametrize("model,proposal,threshold", _cases())
def test_partitioned_matches_kalman(model, proposal, threshold):
    c = compare_update_to_kalman(
        MODELS[model],
        proposal,
        smc.PartitionedUpdate(GROUPS),
        threshold,
        n_particles=400,
        n_frames=3 if threshold == 0.0 else 5,
    )
    assert c.mean_stages == 2.0
    assert c.evidence_ok, c
    assert c.means_ok, c
    assert c.scaled_mse < 9.0, c


@pytest.mark.parametrize("proposal", ["bootstrap", "random_walk"])
@pytest.mark.parametrize("model", ["exact", "half"])
def test_partitioned_with_tempering_matches_kalman(model, proposal):
    c = compare_update_to_kalman(
        MODELS[model],
        proposal,
        smc.PartitionedUpdate(GROUPS, tempered=smc.TemperedUpdate(target_ess=0.7, n_moves=1)),
        0.5,
        n_particles=100,
        n_frames=4,
    )
    assert c.mean_stages > 2.2, c  # some groups need more than one tempering stage
    assert c.evidence_ok, c
    assert c.means_ok, c


@pytest.mark.parametrize("model", ["exact", "half"])
def test_partitioned_with_waste_free_tempering_matches_kalman(model):
    tempered = smc.TemperedUpdate(target_ess=0.7, chain_length=4)
    c = compare_update_to_kalman(
        MODELS[model], "bootstrap", smc.PartitionedUpdate(GROUPS, tempered=tempered), 0.5,
        n_particles=100, n_frames=4,
    )  # fmt: skip
    assert c.mean_stages > 2.2, c
    assert c.evidence_ok, c
    assert c.means_ok, c


def test_dropping_the_final_correction_fails_the_check():
    good = compare_update_to_kalman(
        HALF, "bootstrap", smc.PartitionedUpdate(GROUPS), 0.5, n_particles=400, n_frames=5
    )
    bad = compare_update_to_kalman(
        HALF, "bootstrap", WithoutCorrection(GROUPS), 0.5, n_particles=400, n_frames=5
    )
    assert good.evidence_ok and good.means_ok, good
    assert not bad.evidence_ok and not bad.means_ok, bad


def test_exact_parts_make_the_correction_vanish_with_the_bootstrap():
    """With exact factors and the bootstrap, the final correction is zero (to rounding):
    the last stage's normaliser is the only weight change after group K."""
    pf = smc.ParticleFilter(
        initial=EXACT.initial,
        prior=EXACT.prior,
        likelihood=EXACT.likelihood,
        update=smc.PartitionedUpdate(GROUPS),
        n_particles=50,
        seed=0,
    )
    pf.step(EXACT.observations[0])
    x = pf.particles.states
    parts = EXACT.likelihood.log_likelihood_parts(x, EXACT.observations[0])
    np.testing.assert_allclose(
        parts.sum(axis=1), EXACT.likelihood.log_likelihood(x, EXACT.observations[0])
    )


def test_diagnostics_count_stages_and_evaluations():
    n, k = 64, 3
    groups = [[0], [1, 2], [3]]
    lik = BlockLikelihood(groups, [0.4, 0.5, 0.4, 0.6])
    pf = smc.ParticleFilter(
        initial=EXACT.initial,
        prior=smc.LinearGaussianPrior(0.9 * np.eye(4), 0.3 * np.eye(4)),  # factorises
        likelihood=lik,
        update=smc.PartitionedUpdate(groups),
        n_particles=n,
        seed=0,
    )
    res = pf.run(EXACT.observations[:4])
    np.testing.assert_array_equal(res.stages, [1, k, k, k])  # frame 0 is plain importance
    np.testing.assert_array_equal(res.n_likelihood_evals, [n] + [(k + 1) * n] * 3)
    assert res.betas == ((1.0,),) + ((1.0,) * k,) * 3


def test_uncovered_dimensions_are_proposed_with_the_first_group():
    """One group, [1]: dims 0, 2 and 3 are in no group, so they are drawn with it (and the
    likelihood of dims 0, 2, 3 comes in through the final correction): still exact."""
    model = dataclasses.replace(EXACT, likelihood=BlockLikelihood([[1]], [0.4, 0.5, 0.4, 0.6]))
    c = compare_update_to_kalman(
        model, "bootstrap", smc.PartitionedUpdate([[1]]), 0.5, n_particles=400, n_frames=4
    )
    assert c.evidence_ok and c.means_ok, c


def test_partitioned_is_deterministic_per_seed():
    def run(seed):
        pf = smc.ParticleFilter(
            initial=HALF.initial,
            prior=HALF.prior,
            likelihood=HALF.likelihood,
            update=smc.PartitionedUpdate(GROUPS, tempered=smc.TemperedUpdate()),
            n_particles=50,
            seed=seed,
        )
        return pf.run(HALF.observations)

    a, b, c = run(3), run(3), run(4)
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.log_evidence_increments, b.log_evidence_increments)
    np.testing.assert_array_equal(a.final_particles.ancestors, b.final_particles.ancestors)
    assert not np.array_equal(a.means, c.means)


# ---------------------------------------------------------------------------- bad input
def _filter(update, likelihood=None, **kw):
    return smc.ParticleFilter(
        initial=EXACT.initial,
        prior=EXACT.prior,
        likelihood=EXACT.likelihood if likelihood is None else likelihood,
        update=update,
        **kw,
    )


def test_out_of_range_index_names_the_entry():
    with pytest.raises(ValueError, match=r"partitions\[1\]\[0\]=7 is out of range for a 4-D state"):
        _filter(smc.PartitionedUpdate([[0, 1], [7]]))


@pytest.mark.parametrize(
    "partitions,exc,match",
    [
        ([], ValueError, "at least one group"),
        ([[0], []], ValueError, r"partitions\[1\] is empty"),
        ([[0, 1], [1]], ValueError, r"partitions\[1\]\[0\]=1 duplicates partitions\[0\]\[1\]"),
        ([[0], [-1]], ValueError, r"partitions\[1\]\[0\]=-1 is negative"),
        ([[0], [1.5]], TypeError, r"partitions\[1\]\[0\] must be an int"),
        ([[0], [True]], TypeError, r"partitions\[1\]\[0\] must be an int"),
        ("01", TypeError, "partitions must be a list of lists"),
        ([0, 1], TypeError, r"partitions\[0\] must be a list of ints"),
    ],
)
def test_bad_partitions_are_rejected(partitions, exc, match):
    with pytest.raises(exc, match=match):
        smc.PartitionedUpdate(partitions)


def test_likelihood_without_parts_is_rejected_at_construction():
    with pytest.raises(TypeError, match="likelihood must implement log_likelihood_parts"):
        _filter(
            smc.PartitionedUpdate(GROUPS), likelihood=smc.LinearGaussianLikelihood(np.eye(4), 0.5)
        )


def test_parts_of_the_wrong_shape_are_rejected_at_run_time():
    class TwoColumnsTooMany(BlockLikelihood):
        def log_likelihood_parts(self, states, observation):
            return np.zeros((states.shape[0], 4))

    pf = _filter(
        smc.PartitionedUpdate(GROUPS),
        likelihood=TwoColumnsTooMany(GROUPS, [0.4, 0.5, 0.4, 0.6]),
        n_particles=10,
    )
    pf.step(EXACT.observations[0])
    with pytest.raises(ValueError, match=r"log_likelihood_parts must return shape \(10, 2\)"):
        pf.step(EXACT.observations[1])


def test_marginal_weighting_and_a_wrong_tempered_are_rejected():
    with pytest.raises(ValueError, match="PartitionedUpdate supports weighting='standard' only"):
        _filter(smc.PartitionedUpdate(GROUPS), weighting="marginal")
    with pytest.raises(TypeError, match="tempered must be a smc.TemperedUpdate"):
        smc.PartitionedUpdate(GROUPS, tempered=0.5)


class CrossLikelihood(BlockLikelihood):
    """Parts that see the other group's dimensions (as the hand's parts do through
    occlusion): importance functions only; the final correction keeps the filter exact."""

    def log_likelihood_parts(self, states: np.ndarray, observation: np.ndarray) -> np.ndarray:
        parts = super().log_likelihood_parts(states, observation)
        parts[:, 0] += 1.5 * np.tanh(states[:, 2])
        parts[:, 1] -= 0.3 * states[:, 0] ** 2
        return parts


class WithoutEarlierRatio(smc.PartitionedUpdate):
    """WRONG: ignores how refreshing group j changes the earlier groups' parts."""

    @staticmethod
    def _earlier_parts_ratio(s_new, s_prev):
        return np.zeros_like(s_new)


def test_parts_that_see_other_groups_stay_exact_and_the_ratio_is_needed():
    base = block_model(1.0)
    cross = type(base)(base.name + "-cross", base.initial, base.prior,
                       CrossLikelihood(GROUPS, list(np.diag(base.likelihood.R))),
                       base.observations, base.rw_cov)  # fmt: skip
    good = compare_update_to_kalman(
        cross, "bootstrap", smc.PartitionedUpdate(GROUPS), 0.5, n_particles=400, n_frames=5
    )
    bad = compare_update_to_kalman(
        cross, "bootstrap", WithoutEarlierRatio(GROUPS), 0.5, n_particles=400, n_frames=5
    )
    assert good.evidence_ok and good.means_ok, good
    assert not (bad.evidence_ok and bad.means_ok), bad


def test_dynamics_that_do_not_factorise_are_refused():
    base = block_model(1.0)
    q = np.full((4, 4), 0.05) + np.eye(4) * 0.25  # noise couples the two groups
    prior = smc.LinearGaussianPrior(np.eye(4), q)
    with pytest.raises(ValueError, match="factorises across the partitions"):
        smc.ParticleFilter(initial=base.initial, prior=prior, likelihood=base.likelihood,
                           update=smc.PartitionedUpdate(GROUPS), n_particles=10)  # fmt: skip
