"""Small Gaussian toolkit shared by the hand priors and proposals (private).

Pairwise log densities are computed in whitened coordinates with matrix products,
``|u - v|^2 = |u|^2 + |v|^2 - 2 u.v``, never as an ``(M, N, D)`` tensor. Both sides are
centred on a common point first so the expansion does not lose precision.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_triangular

LOG_2PI = float(np.log(2.0 * np.pi))


def as_covariance(value: float | np.ndarray, dim: int, name: str) -> np.ndarray:
    """A ``(dim, dim)`` SPD covariance from a scalar sigma, per-dimension sigmas or a matrix."""
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        if not v > 0:
            raise ValueError(f"{name} must be positive, got {float(v)}")
        return np.eye(dim) * float(v) ** 2
    if v.ndim == 1:
        if v.shape != (dim,) or not np.all(v > 0):
            raise ValueError(f"{name} must be {dim} positive sigmas, got {v.tolist()}")
        return np.diag(v**2)
    return check_covariance(v, dim, name)


def check_covariance(cov: np.ndarray, dim: int, name: str) -> np.ndarray:
    """Validate a symmetric positive-definite ``(dim, dim)`` matrix."""
    c = np.asarray(cov, dtype=float)
    if c.shape != (dim, dim):
        raise ValueError(f"{name} must be a ({dim}, {dim}) covariance, got shape {c.shape}")
    if not np.all(np.isfinite(c)) or not np.allclose(
        c, c.T, atol=1e-12 * max(1.0, float(np.abs(c).max(initial=0.0)))
    ):
        raise ValueError(f"{name} must be finite and symmetric")
    if dim:
        try:
            np.linalg.cholesky(c)
        except np.linalg.LinAlgError:
            raise ValueError(f"{name} must be positive definite") from None
    return c


def sq_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise squared distances ``(M, D), (N, D) -> (M, N)`` by matrix products."""
    if a.shape[1] == 0:
        return np.zeros((a.shape[0], b.shape[0]))
    # Centre on the column side: row blocks of ``a`` then give bit-identical results.
    centre = b.mean(axis=0) if b.shape[0] else np.zeros(b.shape[1])
    a = a - centre
    b = b - centre
    d = a @ (-2.0 * b).T  # in place from here: (M, N) temporaries dominate the cost
    d += (a * a).sum(1)[:, None]
    d += (b * b).sum(1)[None, :]
    return np.maximum(d, 0.0, out=d)


def log_add_exp(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``log(exp(a) + exp(b))`` elementwise, several times faster than ``np.logaddexp``.

    ``max + log(1 + exp(-|a - b|))`` with ``log`` instead of ``log1p``: the absolute error is
    a few ulps of 1, far below the precision of log densities of magnitude ~1-1000.
    """
    m = np.maximum(a, b)
    t = np.minimum(a, b)
    with np.errstate(invalid="ignore"):
        t -= m  # -|a - b|; nan where both are -inf
        np.exp(t, out=t)
        t += 1.0
        np.log(t, out=t)
        t += m
    if not np.isfinite(t).all():
        # both -inf: the sum of two zero densities is zero (not nan)
        t[np.isneginf(a) & np.isneginf(b)] = -np.inf
    return t


class Gaussian:
    """Zero-mean Gaussian noise ``N(0, cov)`` with whitening, sampling and log densities."""

    def __init__(self, cov: np.ndarray) -> None:
        self.cov = np.asarray(cov, dtype=float)
        self.dim = self.cov.shape[0]
        self.chol = np.linalg.cholesky(self.cov) if self.dim else np.zeros((0, 0))
        # L^{-1} once: whitening is then one matrix product (solve_triangular on (dim, N)
        # right-hand sides is orders of magnitude slower for the small dims used here).
        self.chol_inv = (
            solve_triangular(self.chol, np.eye(self.dim), lower=True) if self.dim else self.chol
        )
        logdet = 2.0 * float(np.log(np.diag(self.chol)).sum()) if self.dim else 0.0
        self.log_norm = -0.5 * (self.dim * LOG_2PI + logdet)

    def whiten(self, x: np.ndarray) -> np.ndarray:
        """``L^{-1} x`` row-wise for ``x (N, dim)``."""
        if self.dim == 0:
            return np.zeros((x.shape[0], 0))
        return x @ self.chol_inv.T

    def sample(self, mean: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One draw per row of ``mean (N, dim)``."""
        z = rng.standard_normal(mean.shape)
        return mean + z @ self.chol.T

    def log_pdf_pairwise(self, new: np.ndarray, means: np.ndarray) -> np.ndarray:
        """``log N(new[m]; means[n], cov)`` as ``(M, N)``."""
        return self.log_norm - 0.5 * sq_dist(self.whiten(new), self.whiten(means))

    def log_pdf_paired(self, new: np.ndarray, means: np.ndarray) -> np.ndarray:
        """``log N(new[i]; means[i], cov)`` as ``(N,)``."""
        u = self.whiten(new - means)
        return self.log_norm - 0.5 * (u * u).sum(axis=1)
