"""A Gaussian kernel with a fixed covariance: sampling and vectorised log densities.

The building block of the linear-Gaussian plug-ins and of the hand package's priors and
proposals, exposed so that other plug-ins (e.g. a mixture proposal) can reuse the paired
and pairwise densities.

One convention throughout: a scalar or a vector given as a covariance is a *variance* (the
diagonal), never a standard deviation; callers holding sigmas square them first
(:func:`covariance_from_sigmas`). Pairwise densities are computed in whitened coordinates
with matrix products, ``|u - v|^2 = |u|^2 + |v|^2 - 2 u.v`` (:func:`sq_dist`), never as an
``(M, N, D)`` tensor.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_triangular

__all__ = [
    "LOG_2PI",
    "GaussianKernel",
    "as_covariance",
    "check_covariance",
    "covariance_from_sigmas",
    "sq_dist",
]

#: ``log(2 pi)``.
LOG_2PI = math.log(2.0 * math.pi)


def _check_symmetric(arr: np.ndarray, name: str, dim: int | None) -> None:
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be a square (D, D) matrix, got shape {arr.shape}")
    if dim is not None and arr.shape[0] != dim:
        raise ValueError(f"{name} must be ({dim}, {dim}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    scale = max(1.0, float(np.abs(arr).max(initial=0.0)))
    if not np.allclose(arr, arr.T, rtol=1e-10, atol=1e-12 * scale):
        raise ValueError(f"{name} must be symmetric")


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
        ``(D, D)`` float64 symmetric matrix (a matrix is averaged with its transpose).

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
    _check_symmetric(arr, name, dim)
    return 0.5 * (arr + arr.T)


def check_covariance(cov: object, name: str, dim: int | None = None) -> np.ndarray:
    """Validate a symmetric positive-definite ``(D, D)`` matrix and return it unchanged.

    Unlike :func:`as_covariance` the matrix is not averaged with its transpose: one computed
    as ``P^T C P`` (symmetric only to rounding) keeps its bits, and so does every density
    computed from its Cholesky factor.

    Parameters
    ----------
    cov : array_like
        ``(D, D)`` matrix (``D = 0`` allowed).
    name : str
        Argument name used in error messages.
    dim : int, optional
        Expected dimension ``D``.

    Returns
    -------
    numpy.ndarray
        The matrix as float64.

    Raises
    ------
    ValueError
        If it has the wrong shape, is not finite, not symmetric or not positive definite.
    """
    c = np.asarray(cov, dtype=np.float64)
    _check_symmetric(c, name, dim)
    if c.shape[0]:
        try:
            np.linalg.cholesky(c)
        except np.linalg.LinAlgError:
            raise ValueError(f"{name} must be positive definite") from None
    return c


def covariance_from_sigmas(sigma: object, name: str, dim: int) -> np.ndarray:
    """Diagonal ``(dim, dim)`` covariance from a scalar or per-dimension standard deviations.

    Parameters
    ----------
    sigma : float or array_like (dim,)
        Positive standard deviations (a scalar applies to every dimension).
    name : str
        Argument name used in error messages.
    dim : int
        Dimension ``D``.

    Returns
    -------
    numpy.ndarray
        ``diag(sigma^2)``.

    Raises
    ------
    ValueError
        If a sigma is not positive and finite or the vector has the wrong length.
    """
    s = np.asarray(sigma, dtype=np.float64)
    if s.ndim > 1 or (s.ndim == 1 and s.shape != (dim,)):
        raise ValueError(f"{name} must be a scalar or {dim} sigmas, got shape {s.shape}")
    if not (np.all(np.isfinite(s)) and np.all(s > 0)):
        raise ValueError(f"{name} must be positive, got {s.tolist()}")
    return as_covariance(np.square(s), name, dim)


def sq_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise squared distances ``(M, D), (N, D) -> (M, N)`` by matrix products.

    Both sides are centred on the mean of ``b`` first, so the expansion keeps its precision
    far from the origin, and row blocks of ``a`` give bit-identical results.

    Parameters
    ----------
    a, b : numpy.ndarray
        ``(M, D)`` and ``(N, D)`` points.

    Returns
    -------
    numpy.ndarray
        ``(M, N)``, clipped at 0.
    """
    if a.shape[1] == 0:
        return np.zeros((a.shape[0], b.shape[0]))
    centre = b.mean(axis=0) if b.shape[0] else np.zeros(b.shape[1])
    a = a - centre
    b = b - centre
    d = a @ (-2.0 * b).T  # in place from here: (M, N) temporaries dominate the cost
    d += (a * a).sum(1)[:, None]
    d += (b * b).sum(1)[None, :]
    return np.maximum(d, 0.0, out=d)


class GaussianKernel:
    """``N(x; m, S)`` for a fixed covariance ``S`` and any means ``m``, vectorised.

    Parameters
    ----------
    cov : array_like
        ``(D, D)`` symmetric positive-definite covariance (used as given, see
        :func:`check_covariance`), or its diagonal ``(D,)``. ``D = 0`` is allowed (every
        density is then 1).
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
        if np.ndim(cov) < 2:
            cov = as_covariance(cov, name)
        try:
            self.cov = np.asarray(cov, dtype=np.float64)
            _check_symmetric(self.cov, name, None)
            self.chol = np.linalg.cholesky(self.cov)
        except np.linalg.LinAlgError as exc:
            raise ValueError(f"{name} must be positive definite") from exc
        d = self.cov.shape[0]
        # L^{-1} once: whitening is then one matrix product (solve_triangular on (D, N)
        # right-hand sides is much slower for the small dimensions used here).
        self.whitener = solve_triangular(self.chol, np.eye(d), lower=True)
        self.log_norm = -0.5 * d * LOG_2PI - float(np.sum(np.log(np.diag(self.chol))))

    @property
    def dim(self) -> int:
        """Dimension ``D`` of the kernel."""
        return int(self.cov.shape[0])

    def whiten(self, x: np.ndarray) -> np.ndarray:
        """``L^{-1} x`` row-wise: ``(N, D) -> (N, D)``."""
        return x @ self.whitener.T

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

    def sample(self, means: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One draw around each row of ``means (N, D)``: ``means + noise(N, rng)``."""
        return means + self.noise(means.shape[0], rng)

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
        e = self.whiten(x - means)
        return self.log_norm - 0.5 * (e * e).sum(axis=1)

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
        return self.log_norm - 0.5 * sq_dist(wx, wm)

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
        return self.log_density_whitened_pairwise(self.whiten(x), self.whiten(means))
