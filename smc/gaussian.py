"""A Gaussian kernel with a fixed covariance: sampling and vectorised log densities.

The building block of the linear-Gaussian plug-ins, exposed so that other plug-ins
(e.g. a mixture proposal) can reuse the paired and pairwise densities.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_triangular

__all__ = ["GaussianKernel", "as_covariance"]


def as_covariance(value: object, name: str, dim: int | None = None) -> np.ndarray:
    """Turn a scalar, a vector of variances or a matrix into a ``(D, D)`` covariance.

    Parameters
    ----------
    value : scalar, array_like (D,) or array_like (D, D)
        An isotropic variance (needs ``dim``), the diagonal, or the full symmetric matrix.
    name : str
        Argument name used in error messages.
    dim : int, optional
        Expected dimension ``D``.

    Returns
    -------
    numpy.ndarray
        ``(D, D)`` float64 symmetric matrix.

    Raises
    ------
    ValueError
        If the value is not finite, has the wrong shape, or is not symmetric.
    """
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number or a numeric array, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if arr.ndim == 0:
        if dim is None:
            raise ValueError(f"{name} is a scalar, so the dimension must be known")
        arr = np.eye(dim) * float(arr)
    elif arr.ndim == 1:
        arr = np.diag(arr)
    elif arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be a square (D, D) matrix, got shape {arr.shape}")
    if dim is not None and arr.shape[0] != dim:
        raise ValueError(f"{name} must be ({dim}, {dim}), got shape {arr.shape}")
    if not np.allclose(arr, arr.T, rtol=1e-10, atol=1e-12):
        raise ValueError(f"{name} must be symmetric")
    return 0.5 * (arr + arr.T)


class GaussianKernel:
    """``N(x; m, S)`` for a fixed covariance ``S`` and any means ``m``, vectorised.

    Parameters
    ----------
    cov : array_like
        ``(D, D)`` symmetric positive-definite covariance, or its diagonal ``(D,)``.
    name : str, optional
        Argument name used in error messages.

    Attributes
    ----------
    cov : numpy.ndarray
        ``(D, D)`` covariance.
    chol : numpy.ndarray
        Lower Cholesky factor ``L`` with ``L @ L.T == cov``.
    whitener : numpy.ndarray
        ``L^{-1}``: ``whitener @ (x - m)`` is standard normal.
    log_norm : float
        Log normalising constant ``-D/2 log(2 pi) - log det L``.

    Examples
    --------
    >>> import numpy as np
    >>> k = GaussianKernel(np.eye(2))
    >>> round(float(k.log_density_paired(np.zeros((1, 2)), np.zeros((1, 2)))[0]), 6)
    -1.837877
    """

    def __init__(self, cov: object, name: str = "cov") -> None:
        self.cov = as_covariance(cov, name)
        try:
            self.chol = np.linalg.cholesky(self.cov)
        except np.linalg.LinAlgError as exc:
            raise ValueError(f"{name} must be positive definite") from exc
        d = self.cov.shape[0]
        self.whitener = solve_triangular(self.chol, np.eye(d), lower=True)
        self.log_norm = -0.5 * d * math.log(2.0 * math.pi) - float(
            np.sum(np.log(np.diag(self.chol)))
        )

    @property
    def dim(self) -> int:
        """Dimension ``D`` of the kernel."""
        return int(self.cov.shape[0])

    def noise(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``n`` zero-mean vectors with covariance ``cov``.

        Parameters
        ----------
        n : int
            Number of draws.
        rng : numpy.random.Generator
            Source of randomness.

        Returns
        -------
        numpy.ndarray
            ``(n, D)`` draws.
        """
        z = rng.standard_normal((n, self.dim))
        return z @ self.chol.T

    def log_density_paired(self, x: np.ndarray, means: np.ndarray) -> np.ndarray:
        """``log N(x[i]; means[i], cov)`` for every row.

        Parameters
        ----------
        x, means : numpy.ndarray
            ``(N, D)`` points and their means (``means`` may also broadcast, e.g. ``(D,)``).

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log densities.
        """
        e = (x - means) @ self.whitener.T
        return self.log_norm - 0.5 * np.einsum("ij,ij->i", e, e)

    def log_density_whitened_pairwise(self, wx: np.ndarray, wm: np.ndarray) -> np.ndarray:
        """Pairwise log densities from already whitened points and means.

        Parameters
        ----------
        wx : numpy.ndarray
            ``(M, D)`` whitened points ``x @ whitener.T``.
        wm : numpy.ndarray
            ``(N, D)`` whitened means ``m @ whitener.T``.

        Returns
        -------
        numpy.ndarray
            ``(M, N)``: entry ``[i, j]`` is ``log N(x[i]; m[j], cov)``.
        """
        # Centre both sets on a common point so the expansion |a|^2 + |b|^2 - 2 a.b keeps
        # its precision when the states are far from the origin.
        centre = wm.mean(axis=0) if wm.shape[0] else 0.0
        a = wx - centre
        b = wm - centre
        d2 = np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :]
        d2 -= 2.0 * (a @ b.T)
        np.maximum(d2, 0.0, out=d2)
        d2 *= -0.5
        d2 += self.log_norm
        return d2

    def log_density_pairwise(self, x: np.ndarray, means: np.ndarray) -> np.ndarray:
        """``log N(x[i]; means[j], cov)`` for every pair.

        Parameters
        ----------
        x : numpy.ndarray
            ``(M, D)`` points.
        means : numpy.ndarray
            ``(N, D)`` means.

        Returns
        -------
        numpy.ndarray
            ``(M, N)`` log densities.
        """
        return self.log_density_whitened_pairwise(x @ self.whitener.T, means @ self.whitener.T)
