"""The optional Recentred interface: ParticleFilter.run re-centres such plug-ins every frame."""

from __future__ import annotations

import numpy as np

import smc


class _Centred:
    """A random-walk prior that records what ``recenter`` received."""

    def __init__(self) -> None:
        self.seen: list[object] = []
        self._inner = smc.LinearGaussianPrior(np.eye(1), 0.5 * np.eye(1))

    def recenter(self, particles: smc.ParticleSet | None) -> None:
        self.seen.append(None if particles is None else particles.mean.copy())

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return self._inner.sample(states, rng)

    def log_density(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        return self._inner.log_density(new, old)

    def log_density_paired(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        return self._inner.log_density_paired(new, old)


def _filter(prior: object) -> smc.ParticleFilter:
    return smc.ParticleFilter(
        initial=smc.GaussianInitial(np.zeros(1), np.eye(1)),
        prior=prior,
        likelihood=smc.LinearGaussianLikelihood(np.eye(1), np.eye(1)),
        n_particles=64,
        seed=3,
    )


def test_run_recenters_on_the_previous_weighted_set() -> None:
    prior = _Centred()
    assert isinstance(prior, smc.Recentred)
    zs = np.linspace(0.0, 1.0, 4)[:, None]
    res = _filter(prior).run(zs)
    assert len(prior.seen) == 4 and prior.seen[0] is None
    for t in range(1, 4):
        np.testing.assert_array_equal(prior.seen[t], res.means[t - 1])


def test_recenter_changes_nothing_else() -> None:
    zs = np.linspace(0.0, 1.0, 4)[:, None]
    plain = _filter(_Centred()._inner).run(zs)
    centred = _filter(_Centred()).run(zs)
    np.testing.assert_array_equal(plain.means, centred.means)
    np.testing.assert_array_equal(plain.log_evidence_increments, centred.log_evidence_increments)


class _CentredLikelihood:
    """A Gaussian likelihood that records what ``recenter`` received."""

    def __init__(self) -> None:
        self.seen: list[object] = []
        self._inner = smc.LinearGaussianLikelihood(np.eye(1), np.eye(1))

    def recenter(self, particles: smc.ParticleSet | None) -> None:
        self.seen.append(None if particles is None else particles.mean.copy())

    def log_likelihood(self, states: np.ndarray, observation: object) -> np.ndarray:
        return self._inner.log_likelihood(states, observation)


def _likelihood_filter(likelihood: object) -> smc.ParticleFilter:
    return smc.ParticleFilter(
        initial=smc.GaussianInitial(np.zeros(1), np.eye(1)),
        prior=smc.LinearGaussianPrior(np.eye(1), 0.5 * np.eye(1)),
        likelihood=likelihood,
        n_particles=64,
        seed=3,
    )


def test_run_recenters_a_likelihood_and_a_product_passes_it_on() -> None:
    zs = np.linspace(0.0, 1.0, 4)[:, None]
    alone = _CentredLikelihood()
    res = _likelihood_filter(alone).run(zs)
    inner = _CentredLikelihood()
    plain = smc.LinearGaussianLikelihood(np.eye(1), np.eye(1))
    product = smc.ProductLikelihood([(inner, 1.0), (plain, 0.5)])
    res_product = _likelihood_filter(product).run(zs)
    for seen, result in ((alone.seen, res), (inner.seen, res_product)):
        assert len(seen) == 4 and seen[0] is None
        for t in range(1, 4):
            np.testing.assert_array_equal(seen[t], result.means[t - 1])


def test_recenter_parts_skips_parts_without_it() -> None:
    spy = _CentredLikelihood()
    ps = smc.ParticleSet(np.array([[2.0], [4.0]]), np.log([0.25, 0.75]))
    smc.recenter_parts([object(), spy, smc.LinearGaussianLikelihood(np.eye(1), np.eye(1))], ps)
    assert len(spy.seen) == 1
    np.testing.assert_allclose(spy.seen[0], [3.5])
