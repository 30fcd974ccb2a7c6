"""The heavy-tailed (Student-t) natural prior: ``NaturalPosePrior(dof=nu)``."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_t

import smc
from experiments.errors import ConfigError
from experiments.loading import load_config_text
from experiments.runner import build_filter
from experiments.scene import cached_scene
from hand import NaturalMotionModel
from hand.tracking.adaptive_prior import SubjectAdaptivePrior
from hand.tracking.natural_prior import NaturalPosePrior, ppca_covariance
from hand.tracking.state_space import StateSpace


@pytest.fixture(scope="module")
def model() -> NaturalMotionModel:
    return NaturalMotionModel.default()


def _states(model: NaturalMotionModel, spread: float, n: int = 9) -> np.ndarray:
    rng = np.random.default_rng(3)
    return np.concatenate([np.zeros((n, 2)), model.mean + rng.normal(0, spread, (n, 20))], 1)


@pytest.mark.parametrize("dof", [1.0, 4.0, 30.0])
def test_it_is_the_multivariate_t_of_the_gaussians_curvature(
    model: NaturalMotionModel, dof: float
) -> None:
    space = StateSpace.joint_space(model.joint_names)
    mean, cov = ppca_covariance(model)
    prior = NaturalPosePrior(space, mean, cov, 2.5, dof=dof)
    states = _states(model, 15.0)
    # the t of scale C (nu + J) / nu: its Hessian at the mean is the Gaussian's, -C^-1
    ref = multivariate_t(loc=mean, shape=cov * (dof + 20) / dof, df=dof).logpdf(states[:, 2:])
    np.testing.assert_allclose(prior.log_density(states), 2.5 * ref, rtol=1e-10)


def test_near_the_mean_it_is_the_gaussian_and_far_away_it_penalises_less(
    model: NaturalMotionModel,
) -> None:
    space = StateSpace.joint_space(model.joint_names)
    mean, cov = ppca_covariance(model)
    gauss, t = NaturalPosePrior(space, mean, cov), NaturalPosePrior(space, mean, cov, dof=4.0)
    centre = np.concatenate([[0.0, 0.0], mean])[None]
    axis = np.linalg.eigh(cov)[1][:, -1]
    near = centre.copy()
    near[0, 2:] += 0.05 * np.sqrt(np.linalg.eigvalsh(cov)[-1]) * axis
    far = centre.copy()
    far[0, 2:] += 8.0 * np.sqrt(np.linalg.eigvalsh(cov)[-1]) * axis  # 8 sigma out
    drop = lambda p, x: float(p.log_density(centre)[0] - p.log_density(x)[0])  # noqa: E731
    assert drop(t, near) == pytest.approx(drop(gauss, near), rel=1e-2)
    assert drop(gauss, far) == pytest.approx(32.0)
    assert drop(t, far) < 0.5 * drop(gauss, far)


def test_the_parts_carry_it_whole_and_several_groups_are_refused(
    model: NaturalMotionModel,
) -> None:
    space = StateSpace.joint_space(model.joint_names)
    mean, cov = ppca_covariance(model)
    states = _states(model, 10.0)
    one = NaturalPosePrior(space, mean, cov, 3.0, [list(range(20)), []], dof=5.0)
    parts = one.log_density_parts(states)
    np.testing.assert_array_equal(parts[:, 0], one.log_density(states))
    assert np.all(parts[:, 1] == 0.0)
    split = NaturalPosePrior(space, mean, cov, 3.0, [list(range(10)), list(range(10, 20))],
                             dof=5.0)  # fmt: skip
    with pytest.raises(ValueError, match="does not split into ordered parts"):
        split.log_density_parts(states)
    for bad in (0.0, -1.0, float("inf"), True):
        with pytest.raises(ValueError, match="dof"):
            NaturalPosePrior(space, mean, cov, dof=bad)


def test_the_adaptive_prior_keeps_the_tails_about_its_moving_centre(
    model: NaturalMotionModel,
) -> None:
    space = StateSpace.joint_space(model.joint_names)
    mean, cov = ppca_covariance(model)
    adaptive = SubjectAdaptivePrior(space, mean, cov, 2.0, between=0.5, within=1.0,
                                    frames_per_observation=1, dof=4.0)  # fmt: skip
    hand = np.concatenate([[0.0, 0.0], mean + 10.0])[None]
    adaptive.recenter(smc.ParticleSet(hand, np.zeros(1)))
    s, c = 0.5 / 1.5, 1.0 * (1 + 0.5 / 1.5)  # adaptation_factors(0.5, 1, 1.0)
    states = _states(model, 12.0)
    ref = multivariate_t(loc=mean + s * 10.0, shape=c * cov * 24 / 4, df=4).logpdf(states[:, 2:])
    np.testing.assert_allclose(adaptive.log_density(states), 2.0 * ref, rtol=1e-10)


CONFIG = """
name: tails
object: {kind: hand}
sequence: {source: synthetic, n_frames: 3}
methods:
  - name: m
    state_space: configuration
    prior: {name: heavy_tailed, params: {sigma_deg: 3.0}}
    likelihood:
      name: edge_silhouette
      params: {natural_prior: 2.0, natural_prior_dof: 4.0, natural_prior_adapt: 0.5}
    n_particles: 20
"""


def test_the_config_builds_it_and_refuses_it_without_the_prior() -> None:
    cfg = load_config_text(CONFIG)
    _, _, plugins = build_filter(cached_scene(cfg), cfg.methods[0], seed=0)
    prior = plugins["likelihood"].prior
    assert isinstance(prior, SubjectAdaptivePrior) and prior.dof == 4.0
    with pytest.raises(ConfigError, match="natural_prior_dof needs natural_prior") as err:
        load_config_text(CONFIG.replace("natural_prior: 2.0, ", "").replace(
            ", natural_prior_adapt: 0.5", ""))  # fmt: skip
    assert "methods[0].likelihood" in str(err.value)
