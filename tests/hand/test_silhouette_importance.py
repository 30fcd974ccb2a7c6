"""The image-driven importance function: silhouette moments, the mixture density."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from hand import ArticulatedModel, StateSpace, cardboard_hand, named_pose, render_silhouettes
from hand.model.observation import Observation
from hand.tracking.silhouette_importance import SilhouetteImportance, silhouette_moments


def _setup(pose=(120.0, 110.0, 0.35, 1.2)):
    model = ArticulatedModel(cardboard_hand(120, handedness="left"))
    space = StateSpace.joint_space(model.joint_names, pose="similarity")
    sil = render_silhouettes(model.project(np.zeros(20), pose), (240, 240))[0]
    obs = Observation(np.zeros((240, 240), bool), sil, (240, 240))
    bases = np.stack([named_pose("open"), named_pose("fist"), named_pose("point")])
    return model, space, obs, bases


def test_moments_give_the_rotation_and_scale_of_an_open_hand():
    model, space, obs, bases = _setup()
    imp = SilhouetteImportance(model, space, bases)
    means = imp.pose_means(obs)
    assert means.shape == (3, 4)
    assert abs(means[0, 2] - 0.35) < 0.05 and abs(means[1, 2] - (0.35 + np.pi)) < 0.05
    assert abs(means[2, 2] - (0.35 - np.pi)) < 0.05
    assert abs(means[0, 3] - np.log(1.2)) < 0.02  # area grows with the square of the scale
    assert np.hypot(means[0, 0] - 120, means[0, 1] - 110) < 0.15 * 120 * 1.2
    assert silhouette_moments(np.zeros((9, 9), bool)) is None


def test_density_is_the_explicit_mixture_and_samples_follow_it():
    model, space, obs, bases = _setup()
    imp = SilhouetteImportance(model, space, bases, sigma_deg=7.0)
    rng = np.random.default_rng(4)
    x = imp.sample(6, obs, rng)
    means = imp.pose_means(obs)
    cov = np.diag(np.concatenate([imp.pose_sd, imp.art_sd]) ** 2)
    dens = np.zeros(len(x))
    for d in range(3):
        for k in range(len(bases)):
            mean = np.concatenate([means[d], imp.articulations[k]])
            dens += multivariate_normal(mean, cov).pdf(x) / (3 * len(bases))
    np.testing.assert_allclose(imp.log_density(x, obs), np.log(dens), rtol=1e-9)
    draws = imp.sample(6000, obs, rng)
    # a third of the draws at each direction; a third at each basis
    nearest = np.argmin(np.abs(draws[:, 2, None] - means[None, :, 2]), axis=1)
    assert np.all(np.abs(np.bincount(nearest, minlength=3) / len(draws) - 1 / 3) < 0.03)
    fist = np.abs(draws[:, 4:] - imp.articulations[1]).max(axis=1) < 40
    assert abs(fist.mean() - 1 / 3) < 0.03


def test_empty_silhouette_declines_and_bad_input_is_named():
    model, space, _, bases = _setup()
    imp = SilhouetteImportance(model, space, bases)
    empty = Observation(np.zeros((8, 8), bool), np.zeros((8, 8), bool), (8, 8))
    assert imp.sample(3, empty, np.random.default_rng(0)) is None
    assert imp.log_density(np.zeros((3, 24)), empty) is None
    with pytest.raises(ValueError, match="similarity"):
        SilhouetteImportance(model, StateSpace.joint_space(model.joint_names), bases)
    with pytest.raises(ValueError, match="basis_angles"):
        SilhouetteImportance(model, space, bases[:, :5])
    with pytest.raises(ValueError, match="sigma_deg"):
        SilhouetteImportance(model, space, bases, sigma_deg=0.0)
