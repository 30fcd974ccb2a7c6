"""The ``update=`` plumbing: the default is unchanged, diagnostics count, custom updates plug in."""

from __future__ import annotations

import doctest
import importlib
import itertools
import math
import pkgutil

import numpy as np
import pytest

import smc
import smc.updates
from smc.particle_set import ParticleSet
from tests.smc.models import make_proposal, model_1d, model_4d

M1, M4 = model_1d(), model_4d()


def _pf(model, update=None, **kw):
    kw.setdefault("n_particles", 64)
    kw.setdefault("seed", 3)
    return smc.ParticleFilter(
        initial=model.initial,
        prior=model.prior,
        likelihood=model.likelihood,
        update=update,
        **kw,
    )


@pytest.mark.parametrize(
    "weighting,proposal,threshold",
    list(itertools.product(("standard", "marginal"), ("bootstrap", "random_walk"), (0, 0.5, 1))),
)
def test_explicit_importance_update_is_bit_identical_to_the_default(weighting, proposal, threshold):
    kw = {
        "weighting": weighting,
        "ess_threshold": threshold,
        "proposal": make_proposal(M4, proposal),
    }
    a = _pf(M4, None, **kw).run(M4.observations)
    b = _pf(M4, smc.ImportanceUpdate(), **kw).run(M4.observations)
    for name in ("means", "covs", "ess", "resampled", "log_evidence_increments"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.final_particles.states, b.final_particles.states)
    np.testing.assert_array_equal(a.final_particles.log_weights, b.final_particles.log_weights)
    np.testing.assert_array_equal(a.final_particles.ancestors, b.final_particles.ancestors)


def test_importance_diagnostics_are_one_stage_and_n_evaluations():
    seen = []
    res = _pf(M1, n_particles=50).run(M1.observations, callback=lambda t, p, d: seen.append(d))
    assert [d.stages for d in seen] == [1] * len(seen)
    assert [d.n_likelihood_evals for d in seen] == [50] * len(seen)
    assert all(d.betas == (1.0,) for d in seen)
    np.testing.assert_array_equal(res.stages, 1)
    np.testing.assert_array_equal(res.n_likelihood_evals, 50)
    assert res.stages.dtype == np.int64 and res.n_likelihood_evals.shape == (res.n_frames,)


@pytest.mark.parametrize(
    "update",
    [
        smc.TemperedUpdate(),
        smc.PartitionedUpdate([[0, 1], [2, 3]]),
        smc.AnnealedUpdate(layers=3),
    ],
    ids=["tempered", "partitioned", "annealed"],
)
def test_result_arrays_match_the_per_frame_diagnostics(update):
    from tests.smc.update_models import block_model

    m = block_model(0.5)
    seen = []
    res = _pf(m, update).run(m.observations, callback=lambda t, p, d: seen.append(d))
    np.testing.assert_array_equal(res.stages, [d.stages for d in seen])
    np.testing.assert_array_equal(res.n_likelihood_evals, [d.n_likelihood_evals for d in seen])
    assert res.betas == tuple(d.betas for d in seen)
    assert all(len(d.betas) == d.stages for d in seen)
    anc = res.final_particles.ancestors
    assert anc.shape == (64,) and anc.min() >= 0 and anc.max() < 64


def test_old_constructions_of_the_diagnostics_still_work():
    d = smc.FrameDiagnostics(
        frame=0, ess=1.0, resampled=False, log_evidence_increment=0.0, log_evidence=0.0, time_s=0
    )
    assert (d.stages, d.n_likelihood_evals, d.betas) == (1, 0, ())
    ps = ParticleSet(np.zeros((2, 1)), np.zeros(2))
    r = smc.FilterResult(
        means=np.zeros((3, 1)),
        covs=np.zeros((3, 1, 1)),
        ess=np.ones(3),
        resampled=np.zeros(3, bool),
        log_evidence_increments=np.zeros(3),
        times=np.zeros(3),
        final_particles=ps,
    )
    np.testing.assert_array_equal(r.stages, [1, 1, 1])
    np.testing.assert_array_equal(r.n_likelihood_evals, [0, 0, 0])


class _Halving:
    """A custom update: importance sampling, reporting a NaN evidence on odd frames."""

    def update(self, ctx: smc.FrameContext) -> smc.UpdateResult:
        out = smc.ImportanceUpdate().update(ctx)
        nan = ctx.frame % 2 == 1
        inc = math.nan if nan else out.log_evidence_increment
        return smc.UpdateResult(out.states, out.log_weights, inc, stages=2, betas=(0.5, 1.0))


def test_a_custom_update_plugs_in_and_nan_increments_do_not_choke():
    assert isinstance(smc.TemperedUpdate(), smc.Update)
    res = _pf(M1, _Halving()).run(M1.observations)
    assert res.n_frames == len(M1.observations)
    assert np.isfinite(res.log_evidence_increments[0]) and np.isnan(res.log_evidence)
    np.testing.assert_array_equal(res.stages, 2)
    np.testing.assert_array_equal(res.n_likelihood_evals, 64)


def test_bad_updates_are_rejected():
    with pytest.raises(TypeError, match="update must implement smc.Update"):
        _pf(M1, update=object())

    class WrongReturn:
        def update(self, ctx):
            return ctx.sample_initial()

    with pytest.raises(TypeError, match="update.update must return an smc.UpdateResult"):
        _pf(M1, WrongReturn()).step(M1.observations[0])

    class WrongShape:
        def update(self, ctx):
            x = ctx.sample_initial()
            return smc.UpdateResult(x, np.zeros(3), 0.0)

    with pytest.raises(ValueError, match=r"must return \(64,\) log weights"):
        _pf(M1, WrongShape()).step(M1.observations[0])


def test_repr_names_the_update():
    assert "update=TemperedUpdate(" in repr(_pf(M1, smc.TemperedUpdate()))
    assert "update=ImportanceUpdate()" in repr(_pf(M1))
    assert "partitions=[[0], [1]]" in repr(smc.PartitionedUpdate([[0], [1]]))
    assert "layers=3" in repr(smc.AnnealedUpdate(layers=3))


@pytest.mark.parametrize(
    "update",
    [smc.TemperedUpdate(), smc.AnnealedUpdate(layers=3)],
    ids=["tempered", "annealed"],
)
def test_updates_are_deterministic_and_replay_on_reset(update):
    pf = _pf(M4, update, proposal=smc.GaussianRandomWalkProposal(M4.rw_cov))
    a = pf.run(M4.observations)
    b = pf.run(M4.observations)  # run() resets to the remembered seed
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.log_evidence_increments, b.log_evidence_increments)
    np.testing.assert_array_equal(a.n_likelihood_evals, b.n_likelihood_evals)
    pf.reset(99)
    c = pf.run(M4.observations, reset=False)
    assert not np.array_equal(a.means, c.means)


def test_degenerate_weights_inside_an_update_leave_the_filter_unchanged():
    class ImpossibleLater:
        def log_likelihood(self, states, observation):
            return np.full(len(states), -np.inf if observation[0] > 1e3 else 0.0)

        def log_likelihood_parts(self, states, observation):
            return np.column_stack([self.log_likelihood(states, observation)] * 2)

    z = np.zeros((3, 1))
    z[2] = 1e6
    for update in (
        smc.TemperedUpdate(),
        smc.PartitionedUpdate([[0], [1]]),
        smc.AnnealedUpdate(layers=3),
    ):
        init = smc.GaussianInitial(np.zeros(2), np.eye(2))
        pf = smc.ParticleFilter(
            initial=init,
            prior=smc.LinearGaussianPrior(np.eye(2), 0.1),
            likelihood=ImpossibleLater(),
            update=update,
            n_particles=20,
            seed=0,
        )
        with pytest.raises(smc.DegenerateWeightsError) as err:
            pf.run(z)
        assert err.value.frame == 2 and pf.frame == 1


@pytest.mark.parametrize(
    "module_name",
    [
        f"smc.updates.{m.name}"
        for m in pkgutil.iter_modules(smc.updates.__path__)
        if not m.name.startswith("_")
    ],
)
def test_docstring_examples_of_the_update_modules_pass(module_name):
    """tests/test_docs.py runs the examples of the top-level modules only."""
    module = importlib.import_module(module_name)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report: list[str] = []
    tests = doctest.DocTestFinder(exclude_empty=True).find(module, module_name)
    for test in tests:
        runner.run(test, out=report.append)
    assert runner.failures == 0, "".join(report)
