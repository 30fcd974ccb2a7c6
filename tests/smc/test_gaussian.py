"""The Gaussian helpers shared by smc's and hand's plug-ins (smc.gaussian, smc.logmath)."""

from __future__ import annotations

import numpy as np
import pytest

from smc.gaussian import (
    GaussianKernel,
    as_covariance,
    check_covariance,
    covariance_from_sigmas,
    sq_dist,
)
from smc.logmath import log_add_exp
from smc.weighting import in_row_blocks


def test_gaussian_helpers_match_numpy():
    rng = np.random.default_rng(9)
    a, b = rng.normal(0, 50, (40, 30)), rng.normal(0, 50, (40, 30))
    a[0, :3] = -np.inf
    b[0, :2] = -np.inf
    np.testing.assert_allclose(log_add_exp(a, b), np.logaddexp(a, b), rtol=0, atol=1e-12)
    x, y = rng.normal(100, 5, (7, 3)), rng.normal(100, 5, (5, 3))
    ref = ((x[:, None, :] - y[None, :, :]) ** 2).sum(-1)
    np.testing.assert_allclose(sq_dist(x, y), ref, rtol=1e-9, atol=1e-9)
    # row blocks of the first argument give the same bits
    blocks = np.concatenate([sq_dist(x[:3], y), sq_dist(x[3:], y)])
    assert blocks.tobytes() == sq_dist(x, y).tobytes()


def test_one_convention_a_scalar_is_a_variance():
    np.testing.assert_array_equal(as_covariance(4.0, "c", 2), 4.0 * np.eye(2))
    np.testing.assert_array_equal(as_covariance([1.0, 9.0], "c"), np.diag([1.0, 9.0]))
    np.testing.assert_array_equal(covariance_from_sigmas(2.0, "s", 2), 4.0 * np.eye(2))
    np.testing.assert_array_equal(covariance_from_sigmas([1.0, 3.0], "s", 2), np.diag([1.0, 9.0]))
    for bad in (0.0, -1.0, [1.0, -2.0], np.eye(2)):
        with pytest.raises(ValueError, match="s must be"):
            covariance_from_sigmas(bad, "s", 2)


def test_check_covariance_keeps_the_bits_and_validates():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(5, 3))
    c = p.T @ (np.eye(5) * 16.0) @ p  # symmetric only to rounding
    out = check_covariance(c, "c", 3)
    assert out.tobytes() == c.tobytes()
    assert check_covariance(np.zeros((0, 0)), "c", 0).shape == (0, 0)
    with pytest.raises(ValueError, match="positive definite"):
        check_covariance(-np.eye(2), "c", 2)
    with pytest.raises(ValueError, match="symmetric"):
        check_covariance(np.array([[1.0, 0.5], [0.0, 1.0]]), "c", 2)
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        check_covariance(np.eye(2), "c", 3)


def test_kernel_densities_and_zero_dimension():
    cov = np.array([[2.0, 0.3], [0.3, 0.5]])
    k = GaussianKernel(cov)
    rng = np.random.default_rng(1)
    x, m = rng.normal(size=(4, 2)), rng.normal(size=(3, 2))
    pw = k.log_density_pairwise(x, m)
    for j in range(3):
        np.testing.assert_allclose(pw[:, j], k.log_density_paired(x, m[j]), rtol=1e-12)
    draws = k.sample(np.zeros((20000, 2)), rng)
    np.testing.assert_allclose(np.cov(draws.T), cov, atol=0.05)
    k0 = GaussianKernel(np.zeros((0, 0)))
    assert k0.log_norm == 0.0
    assert k0.log_density_pairwise(np.zeros((2, 0)), np.zeros((3, 0))).shape == (2, 3)
    assert k0.sample(np.zeros((2, 0)), rng).shape == (2, 0)


def test_in_row_blocks_is_block_invariant_and_handles_tuples():
    x = np.arange(23.0)

    def fn(rows: slice) -> tuple[np.ndarray, np.ndarray]:
        return 2.0 * x[rows], (x[rows] > 5).astype(np.int64)

    for block in (1, 4, 23, 100):
        a, b = in_row_blocks(fn, 23, block)
        np.testing.assert_array_equal(a, 2.0 * x)
        np.testing.assert_array_equal(b, x > 5)
    single = in_row_blocks(lambda rows: x[rows] + 1.0, 23, 5)
    np.testing.assert_array_equal(single, x + 1.0)
