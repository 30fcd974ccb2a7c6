"""Vectorised resampling schemes driven by a :class:`numpy.random.Generator`.

Each scheme is a pure function ``(weights, rng, n=None) -> ancestors`` plus a small class
wrapping it (the :class:`smc.Resampler` plug-in form). All of them

* accept non-negative weights with any positive, finite sum (they normalise internally), so
  weights that sum to 1 only within float error are fine;
* never select a particle of zero weight;
* run in O(N) numpy passes (multinomial: O(N log N) for the search), no Python loop;
* return ``int64`` ancestor indices in ascending order (the ancestors are exchangeable, so the
  order carries no information a filter would use).

The stratified and systematic schemes are computed from offspring *counts*: the number of
points ``(j + U_j) / n`` below each cumulative weight has a closed form, so no search is
needed.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

__all__ = [
    "multinomial_resample",
    "stratified_resample",
    "systematic_resample",
    "residual_resample",
    "MultinomialResampler",
    "StratifiedResampler",
    "SystematicResampler",
    "ResidualResampler",
    "RESAMPLERS",
    "make_resampler",
    "offspring_counts",
]


def _weights_array(weights: object) -> np.ndarray:
    """Validate ``weights``: 1-D, non-empty, finite, non-negative, positive sum."""
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 1 or w.shape[0] == 0:
        raise ValueError(f"weights must be a non-empty 1-D array, got shape {w.shape}")
    total = float(np.sum(w))
    if not np.isfinite(total):
        raise ValueError("weights must be finite (got NaN or inf)")
    if total <= 0.0:
        raise ValueError("weights must have a positive sum (all weights are zero)")
    if float(np.min(w)) < 0.0:
        raise ValueError("weights must be non-negative")
    return w


def _n_draws(n: int | None, default: int) -> int:
    if n is None:
        return default
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    return int(n)


def _cdf(w: np.ndarray) -> np.ndarray:
    """Normalised cumulative weights with the last entry exactly 1."""
    c = np.cumsum(w)
    # x / x == 1 exactly, so the last entry (and trailing zero weights) are exactly 1
    c /= c[-1]
    return c


def _ancestors_from_boundaries(k: np.ndarray, n: int) -> np.ndarray:
    """Ancestors from ``k[i]`` = number of draws with ancestor <= i (``k[-1] == n``).

    Draw ``j`` belongs to the first particle ``i`` with ``k[i] > j``, i.e. its ancestor is
    ``#{i : k[i] <= j}``: a bincount followed by a cumulative sum.
    """
    return np.cumsum(np.bincount(k[:-1], minlength=n + 1)[:n])


def _multinomial_from_cdf(c: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` sorted i.i.d. draws from the CDF ``c`` (``c[-1] == 1``)."""
    # n + 1 exponential spacings give n sorted uniforms in O(n) (no sort needed)
    s = rng.standard_exponential(n + 1)
    np.cumsum(s, out=s)
    u = s[:n]
    u *= 1.0 / s[n]
    a = np.searchsorted(c, u, side="right")
    if a[-1] >= c.shape[0]:
        # u rounded to exactly 1.0 (probability ~1e-16): take the last particle of positive
        # weight, the one whose interval ends at 1.
        last = int(np.searchsorted(c, 1.0, side="left"))
        a[a >= c.shape[0]] = last
    return a


def multinomial_resample(
    weights: np.ndarray, rng: np.random.Generator, n: int | None = None
) -> np.ndarray:
    """Multinomial resampling: ``n`` i.i.d. draws with probabilities ``weights``.

    Parameters
    ----------
    weights : numpy.ndarray
        ``(N,)`` non-negative weights with a positive finite sum (normalised internally).
    rng : numpy.random.Generator
        Source of randomness.
    n : int, optional
        Number of draws (default ``N``).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` int64 ancestor indices in ``[0, N)``, ascending.

    Examples
    --------
    >>> import numpy as np
    >>> multinomial_resample(np.array([0.0, 1.0, 0.0]), np.random.default_rng(0)).tolist()
    [1, 1, 1]
    """
    w = _weights_array(weights)
    return _multinomial_from_cdf(_cdf(w), _n_draws(n, w.shape[0]), rng)


def stratified_resample(
    weights: np.ndarray, rng: np.random.Generator, n: int | None = None
) -> np.ndarray:
    """Stratified resampling: one uniform draw in each stratum ``[j/n, (j+1)/n)``.

    Parameters
    ----------
    weights : numpy.ndarray
        ``(N,)`` non-negative weights with a positive finite sum (normalised internally).
    rng : numpy.random.Generator
        Source of randomness.
    n : int, optional
        Number of draws (default ``N``).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` int64 ancestor indices in ``[0, N)``, ascending.

    Notes
    -----
    The number of points ``(j + U_j) / n`` below ``c`` is ``m + [U_m < n c - m]`` with
    ``m = floor(n c)``, so offspring counts follow from one gather, without a search.
    """
    w = _weights_array(weights)
    m = _n_draws(n, w.shape[0])
    u = np.empty(m + 1)
    rng.random(out=u[:m])
    u[m] = 2.0  # sentinel: the count at c == 1 is exactly m
    x = _cdf(w)
    x *= m
    k = x.astype(np.int64)  # floor, since x >= 0
    x -= k
    k += u[k] < x
    return _ancestors_from_boundaries(k, m)


def systematic_resample(
    weights: np.ndarray, rng: np.random.Generator, n: int | None = None
) -> np.ndarray:
    """Systematic resampling: the lattice ``(j + U) / n`` with a single uniform ``U``.

    Parameters
    ----------
    weights : numpy.ndarray
        ``(N,)`` non-negative weights with a positive finite sum (normalised internally).
    rng : numpy.random.Generator
        Source of randomness.
    n : int, optional
        Number of draws (default ``N``).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` int64 ancestor indices in ``[0, N)``, ascending. Particle ``i`` gets
        ``floor(n w_i)`` or ``ceil(n w_i)`` offspring.

    Examples
    --------
    >>> import numpy as np
    >>> systematic_resample(np.full(4, 0.25), np.random.default_rng(0)).tolist()
    [0, 1, 2, 3]
    """
    w = _weights_array(weights)
    m = _n_draws(n, w.shape[0])
    x = _cdf(w)
    x *= m
    x -= rng.random()
    # #{j >= 0 : j + U < n c} = ceil(n c - U)
    np.ceil(x, out=x)
    k = x.astype(np.int64)
    np.maximum(k, 0, out=k)
    k[-1] = m
    return _ancestors_from_boundaries(k, m)


def residual_resample(
    weights: np.ndarray, rng: np.random.Generator, n: int | None = None
) -> np.ndarray:
    """Residual resampling: ``floor(n w_i)`` copies of each particle, the rest multinomial.

    Parameters
    ----------
    weights : numpy.ndarray
        ``(N,)`` non-negative weights with a positive finite sum (normalised internally).
    rng : numpy.random.Generator
        Source of randomness.
    n : int, optional
        Number of draws (default ``N``).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` int64 ancestor indices in ``[0, N)``, ascending.

    Notes
    -----
    The remaining ``R = n - sum floor(n w_i)`` draws are multinomial with probabilities
    proportional to the fractional parts ``n w_i - floor(n w_i)``, so the expected number
    of offspring is exactly ``n w_i`` (filterpy 2.0.0's version is biased).
    """
    w = _weights_array(weights)
    m = _n_draws(n, w.shape[0])
    nw = w * (m / float(np.sum(w)))
    base = np.floor(nw)
    counts = base.astype(np.int64)
    rest = m - int(np.sum(counts))
    if rest > 0:
        frac = nw - base
        extra = _multinomial_from_cdf(_cdf(frac), rest, rng)
        counts += np.bincount(extra, minlength=w.shape[0])
    elif rest < 0:  # impossible unless m is astronomically large; guard the invariant
        raise ArithmeticError("residual resampling: deterministic counts exceed n")
    return np.repeat(np.arange(w.shape[0], dtype=np.int64), counts)


def offspring_counts(ancestors: np.ndarray, n_particles: int) -> np.ndarray:
    """Number of offspring of each of ``n_particles`` parents.

    Parameters
    ----------
    ancestors : numpy.ndarray
        ``(M,)`` or ``(R, M)`` integer ancestor indices (one row per resampling draw).
    n_particles : int
        Number of parents ``N``.

    Returns
    -------
    numpy.ndarray
        ``(N,)`` or ``(R, N)`` int64 counts.
    """
    a = np.asarray(ancestors, dtype=np.int64)
    if a.ndim == 1:
        return np.bincount(a, minlength=n_particles)
    rows = a.shape[0]
    flat = a + n_particles * np.arange(rows, dtype=np.int64)[:, None]
    return np.bincount(flat.ravel(), minlength=rows * n_particles).reshape(rows, n_particles)


class _FunctionResampler:
    """Shared plug-in wrapper around a resampling function."""

    name: ClassVar[str] = ""

    def __call__(self, weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw ``N`` ancestors from ``(N,)`` weights.

        Parameters
        ----------
        weights : numpy.ndarray
            ``(N,)`` non-negative weights with a positive finite sum.
        rng : numpy.random.Generator
            Source of randomness.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` int64 ancestor indices.
        """
        return type(self)._function(weights, rng)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self)

    def __hash__(self) -> int:
        return hash(type(self))


class MultinomialResampler(_FunctionResampler):
    """Multinomial resampling (:func:`multinomial_resample`) as a :class:`smc.Resampler`.

    Examples
    --------
    >>> import numpy as np
    >>> MultinomialResampler()(np.array([0.5, 0.5]), np.random.default_rng(1)).shape
    (2,)
    """

    name = "multinomial"
    _function = staticmethod(multinomial_resample)


class StratifiedResampler(_FunctionResampler):
    """Stratified resampling (:func:`stratified_resample`) as a :class:`smc.Resampler`."""

    name = "stratified"
    _function = staticmethod(stratified_resample)


class SystematicResampler(_FunctionResampler):
    """Systematic resampling (:func:`systematic_resample`) as a :class:`smc.Resampler`."""

    name = "systematic"
    _function = staticmethod(systematic_resample)


class ResidualResampler(_FunctionResampler):
    """Residual resampling (:func:`residual_resample`) as a :class:`smc.Resampler`."""

    name = "residual"
    _function = staticmethod(residual_resample)


#: Resampler classes by name.
RESAMPLERS: dict[str, type[_FunctionResampler]] = {
    cls.name: cls
    for cls in (MultinomialResampler, StratifiedResampler, SystematicResampler, ResidualResampler)
}


def make_resampler(name: str) -> _FunctionResampler:
    """Instantiate a resampler by name.

    Parameters
    ----------
    name : str
        One of ``"multinomial"``, ``"stratified"``, ``"systematic"``, ``"residual"``.

    Returns
    -------
    Resampler
        The resampler plug-in.

    Raises
    ------
    ValueError
        If the name is unknown.
    """
    try:
        return RESAMPLERS[name]()
    except KeyError:
        raise ValueError(
            f"unknown resampler {name!r}; expected one of {sorted(RESAMPLERS)}"
        ) from None
