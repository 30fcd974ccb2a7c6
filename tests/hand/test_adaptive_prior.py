"""The subject-adaptive natural prior: the posterior predictive of a hierarchical Gaussian."""

from __future__ import annotations

import numpy as np
import pytest

import smc
from experiments.errors import ConfigError
from experiments.loading import load_config_text
from experiments.runner import build_filter
from experiments.scene import cached_scene
from hand import NaturalMotionModel
from hand.tracking.adaptive_prior import SubjectAdaptivePrior, adaptation_factors
from hand.tracking.natural_prior import NaturalPosePrior, ppca_covariance
from hand.tracking.state_space import StateSpace


@pytest.fixture(scope="module")
def model() -> NaturalMotionModel:
    return NaturalMotionModel.default()


def _space(model: NaturalMotionModel) -> StateSpace:
    return StateSpace.joint_space(model.joint_names)


def _set(angles: np.ndarray, weights: np.ndarray | None = None) -> smc.ParticleSet:
    """A weighted set of joint-space states (no pose dims: 2 translation zeros)."""
    angles = np.atleast_2d(angles)
    states = np.concatenate([np.zeros((angles.shape[0], 2)), angles], axis=1)
    w = np.full(angles.shape[0], 1.0 / angles.shape[0]) if weights is None else weights
    return smc.ParticleSet(states, np.log(w))


def test_before_any_frame_it_is_the_shared_prior(model: NaturalMotionModel) -> None:
    space = _space(model)
    mean, cov = ppca_covariance(model)
    shared = NaturalPosePrior(space, mean, cov, 4.0)
    adaptive = SubjectAdaptivePrior(space, mean, cov, 4.0, between=0.5)
    states = np.random.default_rng(0).normal(0, 20, (7, space.dim))
    np.testing.assert_array_equal(adaptive.log_density(states), shared.log_density(states))
    adaptive.recenter(_set(mean + 30.0))
    assert not np.allclose(adaptive.log_density(states), shared.log_density(states))
    adaptive.recenter(None)  # a new run forgets the hand
    assert adaptive.frames_seen == 0
    np.testing.assert_array_equal(adaptive.log_density(states), shared.log_density(states))


@pytest.mark.parametrize(
    ("between", "within", "tau", "frames"),
    [(0.5, None, 1.0, 3), (0.8, None, 2.0, 5), (0.3, None, 1.0, 1), (1.0, 1.0, 1.0, 4),
     (0.4, 2.0, 3.0, 7)],
)  # fmt: skip
def test_it_is_the_posterior_predictive_of_the_hierarchical_model(
    model: NaturalMotionModel, between: float, within: float | None, tau: float, frames: int
) -> None:
    # theta_i = mu + delta + eps_i, delta ~ N(0, b C), eps_i ~ N(0, w C): condition the next
    # frame on the averaged estimates by plain Gaussian conditioning of the joint covariance
    # (the class uses the closed form). With tau frames per observation, m frames are m / tau
    # observations of their mean, whose noise is w C tau / m.
    space = _space(model)
    mu, cov = ppca_covariance(model)
    j = mu.size
    w = 1.0 - between if within is None else within
    rng = np.random.default_rng(1)
    estimates = mu + rng.normal(0, 15, (frames, j))
    prior = SubjectAdaptivePrior(
        space, mu, cov, 1.0, between=between, within=within, frames_per_observation=tau
    )
    np.testing.assert_allclose(prior.cov, (between + w) * cov)  # before any frame
    for e in estimates:
        prior.recenter(_set(e))
    n = frames / tau
    avg_cov = between * cov + w * cov / n  # of the mean estimate
    cross = between * cov  # between the mean estimate and the next frame
    gain = cross @ np.linalg.inv(avg_cov)
    expected_mean = mu + gain @ (estimates.mean(0) - mu)
    expected_cov = (between + w) * cov - gain @ cross.T
    np.testing.assert_allclose(prior.mean, expected_mean, atol=1e-9)
    np.testing.assert_allclose(prior.cov, expected_cov, rtol=1e-9, atol=1e-9)
    # and the density is that Gaussian's, weighted
    x = rng.normal(0, 20, (4, space.dim))
    d = x[:, 2:] - expected_mean
    sign, logdet = np.linalg.slogdet(expected_cov)
    expected = -0.5 * (j * np.log(2 * np.pi) + logdet) - 0.5 * np.einsum(
        "ni,ij,nj->n", d, np.linalg.inv(expected_cov), d
    )
    np.testing.assert_allclose(prior.log_density(x), expected, rtol=1e-9)


def test_the_weighted_mean_of_the_set_is_the_frame_estimate(model: NaturalMotionModel) -> None:
    space = _space(model)
    mu, cov = ppca_covariance(model)
    a, b = mu + 10.0, mu - 30.0
    prior = SubjectAdaptivePrior(space, mu, cov, between=0.5, frames_per_observation=1)
    prior.recenter(_set(np.stack([a, b]), np.array([0.75, 0.25])))
    s, c = adaptation_factors(0.5, 1.0)
    np.testing.assert_allclose(prior.mean, mu + s * (0.75 * a + 0.25 * b - mu))
    assert prior.covariance_scale == pytest.approx(c)


def test_the_parts_still_sum_to_the_density(model: NaturalMotionModel) -> None:
    space = _space(model)
    groups = [list(range(0, 4)), list(range(4, 12)), list(range(12, 20))]
    prior = SubjectAdaptivePrior(space, *ppca_covariance(model), 2.0, groups, between=0.6)
    prior.recenter(_set(model.mean + 12.0))
    x = np.random.default_rng(2).normal(0, 20, (5, space.dim))
    np.testing.assert_allclose(prior.log_density_parts(x).sum(1), prior.log_density(x))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"between": 0.0}, "between"), ({"between": 1.0}, "between"), ({"between": True}, "between"),
     ({"between": 0.5, "within": 0.0}, "within"), ({"between": 0.5, "within": "1"}, "within"),
     ({"between": 0.5, "frames_per_observation": 0.5}, "frames_per_observation"),
     ({"between": 0.5, "frames_per_observation": float("nan")}, "frames_per_observation")],
)  # fmt: skip
def test_bad_settings_are_refused_by_name(
    model: NaturalMotionModel, kwargs: dict, field: str
) -> None:
    with pytest.raises(ValueError, match=field):
        SubjectAdaptivePrior(_space(model), *ppca_covariance(model), **kwargs)


CONFIG = """
name: adapt
object: {kind: hand}
sequence: {source: synthetic, n_frames: 3}
methods:
  - name: m
    state_space: joint
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0}}
    likelihood:
      name: edge_silhouette
      params: {natural_prior: 2.0, natural_prior_adapt: %s, joint_limits: true}
    n_particles: 20
"""


def test_the_config_builds_it_and_the_filter_feeds_it() -> None:
    cfg = load_config_text(CONFIG % "0.5")
    scene = cached_scene(cfg)
    pf, _, plugins = build_filter(scene, cfg.methods[0], seed=0)
    adaptive = [p for p in plugins["likelihood"].prior.potentials
                if isinstance(p, SubjectAdaptivePrior)]  # fmt: skip
    assert len(adaptive) == 1 and adaptive[0].between == 0.5
    assert adaptive[0].frames_per_observation == 30.0
    pf.run(scene.sequence.run_observations())
    # recentred before every frame: reset before the first, then each previous set
    assert adaptive[0].frames_seen == scene.sequence.n_frames - 1


def test_the_config_refuses_adaptation_without_the_prior() -> None:
    with pytest.raises(ConfigError, match="natural_prior_adapt needs natural_prior") as err:
        load_config_text(CONFIG.replace("natural_prior: 2.0, ", "") % "0.5")
    assert "methods[0].likelihood" in str(err.value)
    with pytest.raises(ConfigError, match="natural_prior_adapt"):
        load_config_text(CONFIG % "1.0")
