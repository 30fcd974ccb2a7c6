"""StateSpace mapping and the Gaussian AX prior."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from hand.model.joints import JOINT_NAMES
from hand.tracking.priors import GaussianAXPrior
from hand.tracking.state_space import StateSpace


def _pca_space(k=5, pose="translation", seed=0):
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((20, k)))
    mean = rng.uniform(0, 40, 20)
    return StateSpace.configuration_space(JOINT_NAMES, mean, q.T, pose=pose), mean, q.T


def test_joint_space_layout_and_roundtrip():
    sp = StateSpace.joint_space(JOINT_NAMES)
    assert sp.dim == 22 and sp.pose_dim == 2 and sp.articulation_dim == 20
    assert sp.labels[:3] == ("tx", "ty", "thumb_cmc_rot")
    x = np.random.default_rng(1).normal(size=(7, 22))
    theta, pose = sp.to_render(x)
    np.testing.assert_array_equal(theta, x[:, 2:])
    np.testing.assert_array_equal(pose, x[:, :2])
    np.testing.assert_allclose(sp.from_render(theta, pose), x)
    p, a = sp.split(x)
    np.testing.assert_array_equal(sp.join(p, a), x)


def test_configuration_space_maps_through_the_axes():
    sp, mean, comp = _pca_space(k=4)
    x = np.random.default_rng(2).normal(size=(6, 6)) * 10
    theta, pose = sp.to_render(x)
    np.testing.assert_allclose(theta, mean + x[:, 2:] @ comp)
    np.testing.assert_allclose(sp.from_render(theta, pose), x, atol=1e-10)
    assert sp.labels == ("tx", "ty", "c0", "c1", "c2", "c3")
    # the 5-degree isotropic joint covariance is 25 I in orthonormal PCA coordinates
    pushed = sp.joint_covariance_to_articulation(25 * np.eye(20))
    np.testing.assert_allclose(pushed, 25 * np.eye(4), atol=1e-12)


def test_similarity_pose_stores_log_scale():
    sp = StateSpace.joint_space(("a", "b"), pose="similarity")
    x = np.array([[10.0, 20.0, 0.3, np.log(1.5), 5.0, -5.0]])
    theta, pose = sp.to_render(x)
    np.testing.assert_allclose(pose, [[10.0, 20.0, 0.3, 1.5]])
    np.testing.assert_allclose(sp.from_render(theta, pose), x)
    np.testing.assert_allclose(sp.from_render(theta, pose[:, :2])[0, 2:4], [0.0, 0.0])


def test_state_space_rejects_bad_input():
    sp = StateSpace.joint_space(("a", "b"))
    with pytest.raises(ValueError, match="states must be"):
        sp.to_render(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="pose must be one of"):
        StateSpace.joint_space(("a",), pose="affine")
    with pytest.raises(ValueError, match="basis must be"):
        StateSpace(("a", "b"), basis=np.ones((1, 3)))
    with pytest.raises(ValueError, match="unique"):
        StateSpace(("a", "a"))
    with pytest.raises(ValueError, match="translation StateSpace cannot hold rotation"):
        sp.from_render(np.zeros((1, 2)), np.array([[0.0, 0.0, 0.5, 1.0]]))
    with pytest.raises(ValueError, match="no global pose"):
        StateSpace.joint_space(("a",), pose="none").to_render(np.zeros((1, 1)))


def _prior(seed=3):
    sp, _, _ = _pca_space(k=3)
    rng = np.random.default_rng(seed)
    a = np.eye(3) * 0.9 + 0.05 * rng.standard_normal((3, 3))
    m = rng.standard_normal((3, 3))
    cov = m @ m.T + 0.5 * np.eye(3)
    pose_cov = np.array([[4.0, 1.0], [1.0, 9.0]])
    return GaussianAXPrior(sp, cov, A=a, pose_cov=pose_cov, offset=np.array([1.0, -2.0, 0.5]))


def test_prior_pairwise_matches_scipy_and_paired():
    prior = _prior()
    rng = np.random.default_rng(4)
    old = rng.normal(size=(5, 5)) * 20 + 100
    new = prior.sample(old[[0, 1, 2, 3, 4, 0, 1]], rng)
    pair = prior.log_density(new, old)
    assert pair.shape == (7, 5)
    q = prior.noise_cov
    for n in range(5):
        mu = prior.transition_matrix @ old[n] + prior.transition_offset
        np.testing.assert_allclose(pair[:, n], multivariate_normal(mu, q).logpdf(new), rtol=1e-9)
    np.testing.assert_allclose(
        prior.log_density_paired(new[:5], old), np.diag(pair[:5]), rtol=1e-10
    )


def test_prior_sample_moments_and_determinism():
    prior = _prior()
    old = np.tile(np.array([[3.0, 4.0, 1.0, 2.0, 3.0]]), (40000, 1))
    a = prior.sample(old, np.random.default_rng(5))
    b = prior.sample(old, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(a.mean(0), prior.mean(old[:1])[0], atol=0.06)
    np.testing.assert_allclose(np.cov(a.T), prior.noise_cov, atol=0.2)


def test_prior_from_sigmas_and_errors():
    sp = StateSpace.joint_space(("a", "b", "c"))
    prior = GaussianAXPrior.from_sigmas(sp, articulation_sigma=[1.0, 2.0, 3.0], pose_sigma=5.0)
    np.testing.assert_allclose(np.diag(prior.noise_cov), [25, 25, 1, 4, 9])
    with pytest.raises(ValueError, match="pose_sigma is required"):
        GaussianAXPrior.from_sigmas(sp, 1.0)
    with pytest.raises(ValueError, match="articulation_sigma"):
        GaussianAXPrior.from_sigmas(sp, [1.0, 2.0], pose_sigma=1.0)
    with pytest.raises(ValueError, match="positive definite"):
        GaussianAXPrior(sp, -np.eye(3), pose_cov=np.eye(2))
    with pytest.raises(ValueError, match="new must be"):
        prior.log_density(np.zeros((2, 4)), np.zeros((2, 5)))
