"""Vectorised resampling schemes driven by a :class:`numpy.random.Generator`.

Each scheme is a pure function ``(weights, rng, n=None) -> ancestors`` plus a small class
wrapping it (the :class:`smc.Resampler` plug-in form). All of them

* accept non-negative weights with any positive, finite sum (they normalise internally), so
  weights that sum to 1 only within float error are fine;
* never select a particle of zero weight;
* run in O(N) compiled passes (numba), no Python loop and no search;
* return ``int64`` ancestor indices in ascending order (the ancestors are exchangeable, so the
  order carries no information a filter would use).

The stratified and systematic schemes are computed from offspring *counts*: the number of
points ``(j + U_j) / n`` below each cumulative weight has a closed form, so no search is
needed. Multinomial draws are generated sorted (exponential spacings) and matched to the
cumulative weights by one merge. The random numbers come from the ``Generator`` in the
same calls and amounts as before the compiled passes, and the arithmetic is the same, so a
seed gives the same ancestors bit for bit.
"""

from __future__ import annotations

import threading
from typing import ClassVar

import numba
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


_jit = numba.njit(cache=True, nogil=True)
_SCRATCH = threading.local()


def _scratch(slot: int, size: int) -> np.ndarray:
    """A float64 work buffer of ``size`` entries, kept per thread and grown as needed.

    Fresh multi-megabyte temporaries cost page faults on every call (about as much as the
    resampling itself at N = 1e6), so the random numbers and the cumulative counts are
    written into buffers that live between calls: up to three per thread, as large as the
    largest N resampled.
    """
    bufs = getattr(_SCRATCH, "bufs", None)
    if bufs is None:
        bufs = _SCRATCH.bufs = [np.empty(0), np.empty(0), np.empty(0)]
    if bufs[slot].shape[0] < size:
        bufs[slot] = np.empty(size)
    return bufs[slot][:size]


# The kernels below never store the cumulative weights: they recompute the running sum
# (in ``np.cumsum``'s order) in the pass that needs it, so at N = 1e6 each call reads the
# weights twice and writes the ancestors once. ``c_i = run_i / total`` is the normalised CDF
# of ``np.cumsum(w) / np.cumsum(w)[-1]`` bit for bit (its last entry exactly 1).


@_jit
def _total(w: np.ndarray) -> float:
    """The last entry of ``np.cumsum(w)`` (a sequential sum)."""
    total = 0.0
    for i in range(w.shape[0]):
        total += w[i]
    return total


@_jit
def _fill(out: np.ndarray, start: int, stop: int, value: int) -> None:
    for j in range(start, stop):
        out[j] = value


@_jit
def _cumsum_inplace(s: np.ndarray) -> None:
    total = 0.0
    for j in range(s.shape[0]):
        total += s[j]
        s[j] = total


@_jit
def _multinomial(w: np.ndarray, s: np.ndarray, n: int, cp: np.ndarray) -> np.ndarray:
    """``n`` sorted i.i.d. draws with probabilities ``w`` from ``n + 1`` standard
    exponentials ``s`` (overwritten); ``cp`` is ``N + 2`` entries of scratch space.

    Their cumulative sums divided by the last are ``n`` sorted uniforms ``u_j`` (no sort
    needed); ancestor ``j`` is ``#{i : c_i <= u_j}`` (``searchsorted(side="right")``), found
    by a branch-free merge run from both ends at once (two independent chains: the lower
    half of the draws forwards, the upper half backwards). A ``u_j`` rounded to exactly 1.0
    (probability ~1e-16) takes the last particle of positive weight, the first whose
    ``c_i`` is 1.
    """
    big = w.shape[0]
    # cp[1 + i] = c_i, with sentinels cp[0] = -inf and cp[N + 1] = +inf; both cumulative
    # sums in one loop (two independent chains), then both scalings in one loop
    both = min(n + 1, big)
    ss = 0.0
    total = 0.0
    for i in range(both):
        ss += s[i]
        s[i] = ss
        total += w[i]
        cp[i + 1] = total
    for i in range(both, n + 1):
        ss += s[i]
        s[i] = ss
    for i in range(both, big):
        total += w[i]
        cp[i + 1] = total
    inv = 1.0 / s[n]
    both = min(n, big)
    for i in range(both):
        s[i] *= inv
        cp[i + 1] = cp[i + 1] / total
    for i in range(both, n):
        s[i] *= inv
    for i in range(both, big):
        cp[i + 1] = cp[i + 1] / total
    cp[0] = -np.inf
    cp[big + 1] = np.inf
    out = np.empty(n, dtype=np.int64)
    half = n // 2
    fi, fj = 0, 0  # forwards: fi = #{c <= u} so far, draws 0 .. half - 1
    bi, bj = big, n - 1  # backwards: draws n - 1 .. half
    while fj < half and bj >= half:
        ft = cp[fi + 1] <= s[fj]
        out[fj] = fi
        fi += ft
        fj += 1 - ft
        bt = cp[bi] > s[bj]
        out[bj] = bi
        bi -= bt
        bj -= 1 - bt
    while fj < half:
        ft = cp[fi + 1] <= s[fj]
        out[fj] = fi
        fi += ft
        fj += 1 - ft
    while bj >= half:
        bt = cp[bi] > s[bj]
        out[bj] = bi
        bi -= bt
        bj -= 1 - bt
    if out[n - 1] >= big:  # u == 1.0
        last = 0
        while cp[last + 1] < 1.0:
            last += 1
        for j in range(n):
            if out[j] >= big:
                out[j] = last
    return out


@_jit
def _from_counts(k: np.ndarray, m: int) -> np.ndarray:
    """Ancestors from ``k[i]`` = number of draws with ancestor <= i (non-decreasing, ``k[-2]
    == m``; ``k[-1]`` a sentinel > m): draw ``j`` descends from the first ``i`` with ``k[i]
    > j``, found by a branch-free merge of the counts with ``0 .. m - 1`` run from both ends
    at once (two independent chains)."""
    out = np.empty(m, dtype=np.int64)
    half = m // 2
    fi, fj = 0, 0  # forwards over draws 0 .. half - 1
    bi, bj = k.shape[0] - 2, m - 1  # backwards over draws m - 1 .. half
    while fj < half and bj >= half:
        ft = k[fi] <= fj
        out[fj] = fi
        fi += ft
        fj += 1 - ft
        bt = (bi > 0) & (k[bi - 1] > bj)
        out[bj] = bi
        bi -= bt
        bj -= 1 - bt
    while fj < half:
        ft = k[fi] <= fj
        out[fj] = fi
        fi += ft
        fj += 1 - ft
    while bj >= half:
        bt = (bi > 0) & (k[bi - 1] > bj)
        out[bj] = bi
        bi -= bt
        bj -= 1 - bt
    return out


@_jit
def _stratified(w: np.ndarray, u: np.ndarray, m: int, k: np.ndarray) -> np.ndarray:
    """Ancestors from the counts ``k_i = floor(m c_i) + [u[floor(m c_i)] < frac(m c_i)]``
    (``u[m]`` is a sentinel > 1, so ``k_{N-1} = m``); ``k`` is ``N + 1`` int64 of scratch."""
    total = _total(w)
    n = w.shape[0]
    run = 0.0
    for i in range(n):
        run += w[i]
        x = (run / total) * m
        ki = int(x)  # floor, since x >= 0
        x -= ki
        k[i] = ki + (u[ki] < x)
    k[n] = m + 1
    return _from_counts(k, m)


@_jit
def _systematic(w: np.ndarray, shift: float, m: int, k: np.ndarray) -> np.ndarray:
    """Ancestors from the counts ``k_i = max(ceil(m c_i - U), 0)`` (``k_{N-1} = m``); ``k``
    is ``N + 1`` int64 of scratch."""
    total = _total(w)
    n = w.shape[0]
    run = 0.0
    for i in range(n):
        run += w[i]
        k[i] = max(int(np.ceil((run / total) * m - shift)), 0)
    k[n - 1] = m
    k[n] = m + 1
    return _from_counts(k, m)


@_jit
def _residual_counts(w: np.ndarray, scale: float) -> tuple[int, float]:
    """``sum_i floor(scale w_i)`` and the sequential sum of the fractional parts."""
    copies = 0
    frac_total = 0.0
    for i in range(w.shape[0]):
        nw = w[i] * scale
        base = np.floor(nw)
        copies += int(base)
        frac_total += nw - base
    return copies, frac_total


@_jit
def _residual(
    w: np.ndarray, scale: float, frac_total: float, s: np.ndarray, rest: int, m: int,
    c: np.ndarray, k: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """``floor(scale w_i)`` copies of each particle plus ``rest`` multinomial draws with
    probabilities proportional to the fractional parts (from ``rest + 1`` exponentials
    ``s``, overwritten), as ``m`` ascending ancestors; ``c`` (float) and ``k`` (int64) are
    ``N + 1`` entries of scratch space.

    The draws are counted per particle by one branch-free merge of their sorted uniforms
    with the fractional parts' CDF (as :func:`_multinomial` assigns them); a draw rounded to
    u == 1.0 goes to the first particle whose CDF is 1.
    """
    n = w.shape[0]
    for i in range(n + 1):
        k[i] = 0
    if rest > 0:
        _cumsum_inplace(s)
        inv = 1.0 / s[rest]
        for j in range(rest):
            s[j] *= inv
        run = 0.0
        for i in range(n):
            nw = w[i] * scale
            run += nw - np.floor(nw)
            c[i] = run
        for i in range(n):
            c[i] = c[i] / frac_total
        c[n] = np.inf  # sentinel
        i = 0
        j = 0
        while j < rest:
            take = c[i] <= s[j]
            k[i] += 1 - take
            i += take
            j += 1 - take
        if k[n] > 0:  # u == 1.0
            last = 0
            while c[last] < 1.0:
                last += 1
            k[last] += k[n]
    # k_i = number of draws with ancestor <= i
    done = 0
    for i in range(n):
        done += int(np.floor(w[i] * scale)) + k[i]
        k[i] = done
    k[n] = m + 1
    return _from_counts(k, m)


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
    m = _n_draws(n, w.shape[0])
    s = rng.standard_exponential(out=_scratch(0, m + 1))
    return _multinomial(w, s, m, _scratch(1, w.shape[0] + 2))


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
    u = _scratch(0, m + 1)
    rng.random(out=u[:m])
    u[m] = 2.0  # sentinel: the count at c == 1 is exactly m
    return _stratified(w, u, m, _scratch(1, w.shape[0] + 1).view(np.int64))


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
    # #{j >= 0 : j + U < n c} = ceil(n c - U)
    return _systematic(w, rng.random(), m, _scratch(1, w.shape[0] + 1).view(np.int64))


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
    scale = m / float(np.sum(w))
    copies, frac_total = _residual_counts(w, scale)
    rest = m - int(copies)
    if rest < 0:  # impossible unless m is astronomically large; guard the invariant
        raise ArithmeticError("residual resampling: deterministic counts exceed n")
    s = rng.standard_exponential(out=_scratch(0, rest + 1)) if rest > 0 else np.zeros(1)
    big = w.shape[0] + 1
    return _residual(
        w, scale, frac_total, s, rest, m, _scratch(1, big), _scratch(2, big).view(np.int64)
    )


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
