"""The two weighting schemes: standard (path) and marginal (mixture) importance weights.

Notation: ``w^k`` the normalised previous weights, ``x^k`` the previous particles, ``a(n)``
the parent of new particle ``n``.

* standard (:func:`standard_log_weights`): ``log w_n = log carried_n + log p(z | x_n)
  + log p(x_n | x^{a(n)}) - log q(x_n | x^{a(n)})``;
* marginal (:func:`marginal_log_weights`; Klaas, de Freitas & Doucet 2005; eq. 9 of Wu,
  Lin & Huang 2001): ``log w_n = -log N + log f(x_n) - log g(x_n) + log p(z | x_n)`` with
  ``f = sum_k w^k p(. | x^k)`` and ``g`` the mixture the children were drawn from,
  ``sum_k w^k q(. | x^k)`` after resampling, ``(1/N) sum_k q(. | x^k)`` without.

The marginal scheme's mixtures cost ``O(N^2)`` pairwise densities; they, and every other
pairwise computation of :mod:`smc` and :mod:`hand`, run in row blocks of at most
:data:`MAX_BLOCK_ENTRIES` entries (:func:`default_block_size`) through one loop,
:func:`in_row_blocks`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar

import numpy as np

__all__ = [
    "WEIGHTINGS",
    "MAX_BLOCK_ENTRIES",
    "default_block_size",
    "in_row_blocks",
    "log_mixture_density",
    "standard_log_weights",
    "marginal_log_weights",
    "redraw_ancestors",
]

#: The names accepted by ``ParticleFilter(weighting=...)``.
WEIGHTINGS: tuple[str, ...] = ("standard", "marginal")

#: Upper bound on the entries of one pairwise block (2**20 float64 = 8 MiB).
MAX_BLOCK_ENTRIES = 2**20

_Out = TypeVar("_Out", np.ndarray, tuple[np.ndarray, ...])


def default_block_size(n_components: int) -> int:
    """Rows per block so that a ``(rows, n_components)`` block has <= 2**20 entries.

    Parameters
    ----------
    n_components : int
        Number of mixture components (columns of a block; entries per row in general).

    Returns
    -------
    int
        Block size, at least 1.
    """
    return max(1, MAX_BLOCK_ENTRIES // max(1, n_components))


def in_row_blocks(fn: Callable[[slice], _Out], n_rows: int, block_size: int) -> _Out:
    """Evaluate ``fn`` on consecutive row slices and stack the results along axis 0.

    The one blocked loop of the package: memory stays bounded by a block whatever the
    number of rows. When everything fits in one block ``fn`` is called once and its
    result returned as it is.

    Parameters
    ----------
    fn : callable
        ``fn(rows: slice) -> array (B, ...)`` or a tuple of such arrays, ``B`` the length
        of the slice; the same row must give the same result in any block.
    n_rows : int
        Number of rows ``M``.
    block_size : int
        Rows per block (>= 1).

    Returns
    -------
    numpy.ndarray or tuple of numpy.ndarray
        ``(M, ...)``, what ``fn`` returns, for all the rows.
    """
    if n_rows <= block_size:
        return fn(slice(0, n_rows))
    outs: tuple[np.ndarray, ...] = ()
    is_tuple = False
    for start in range(0, n_rows, block_size):
        rows = slice(start, min(n_rows, start + block_size))
        part = fn(rows)
        is_tuple = isinstance(part, tuple)
        parts = part if isinstance(part, tuple) else (part,)
        if not outs:
            outs = tuple(np.empty((n_rows, *p.shape[1:]), dtype=p.dtype) for p in parts)
        for out, p in zip(outs, parts, strict=True):
            out[rows] = p
    return outs if is_tuple else outs[0]  # type: ignore[return-value]


def log_mixture_density(
    pairwise: Callable[[np.ndarray], np.ndarray],
    points: np.ndarray,
    log_mix_weights: np.ndarray,
    block_size: int,
) -> np.ndarray:
    """``log sum_k exp(log_mix_weights[k] + pairwise(points)[m, k])`` in row blocks.

    Memory stays bounded by ``block_size * K`` entries whatever the number of points.

    Parameters
    ----------
    pairwise : callable
        ``pairwise(points_block (B, D)) -> (B, K)`` log component densities.
    points : numpy.ndarray
        ``(M, D)`` points at which the mixture is evaluated.
    log_mix_weights : numpy.ndarray
        ``(K,)`` normalised log mixture weights.
    block_size : int
        Rows per block.

    Returns
    -------
    numpy.ndarray
        ``(M,)`` log mixture densities (``-inf`` where every component density is zero).

    Raises
    ------
    ValueError
        If ``pairwise`` returns the wrong shape or NaN.
    """
    k = log_mix_weights.shape[0]
    if points.shape[0] == 0:
        return np.empty(0)

    def block(rows: slice) -> np.ndarray:
        b = np.asarray(pairwise(points[rows]), dtype=np.float64)
        size = rows.stop - rows.start
        if b.shape != (size, k):
            raise ValueError(f"pairwise log_density must return shape ({size}, {k}), got {b.shape}")
        b = b + log_mix_weights
        peak = np.max(b, axis=1)
        if np.isnan(peak).any():
            raise ValueError("pairwise log_density returned NaN")
        safe = np.where(np.isfinite(peak), peak, 0.0)
        b -= safe[:, None]
        np.exp(b, out=b)
        with np.errstate(divide="ignore"):
            return np.log(b.sum(axis=1)) + safe

    return in_row_blocks(block, points.shape[0], block_size)


def standard_log_weights(
    log_carried: np.ndarray,
    log_likelihood: np.ndarray | None = None,
    log_transition: np.ndarray | None = None,
    log_proposal: np.ndarray | None = None,
) -> np.ndarray:
    """Standard (path) log weights ``log carried + log p(z | x) + log p - log q``.

    Parameters
    ----------
    log_carried : numpy.ndarray
        ``(N,)`` log weights carried from the parents (``-log N`` each after resampling).
    log_likelihood : numpy.ndarray, optional
        ``(N,)`` ``log p(z | x_n)``; omitted, the weights stop before the likelihood (a
        tempered or partitioned update adds it in stages).
    log_transition, log_proposal : numpy.ndarray, optional
        ``(N,)`` paired ``log p(x_n | x^{a(n)})`` and ``log q(x_n | x^{a(n)})``; both
        omitted for a proposal that draws from the prior (they cancel).

    Returns
    -------
    numpy.ndarray
        ``(N,)`` unnormalised log weights (a new array).
    """
    log_w = log_carried.copy() if log_likelihood is None else log_carried + log_likelihood
    if log_transition is not None or log_proposal is not None:
        if log_transition is None or log_proposal is None:
            raise ValueError("log_transition and log_proposal go together")
        log_w = log_w + (log_transition - log_proposal)
    return log_w


def marginal_log_weights(
    new: np.ndarray,
    log_likelihood: np.ndarray,
    log_prev: np.ndarray,
    resampled: bool,
    transition_pairwise: Callable[[np.ndarray], np.ndarray],
    proposal_pairwise: Callable[[np.ndarray], np.ndarray],
    block_size: int | None = None,
    log_f: np.ndarray | None = None,
) -> np.ndarray:
    """Marginal (mixture) log weights ``-log N + log f(x_n) - log g(x_n) + log p(z | x_n)``.

    Parameters
    ----------
    new : numpy.ndarray
        ``(N, D)`` children.
    log_likelihood : numpy.ndarray
        ``(N,)`` ``log p(z | x_n)``.
    log_prev : numpy.ndarray
        ``(N,)`` normalised log weights of the previous particles.
    resampled : bool
        Whether the parents were drawn by resampling (then ``g`` mixes with the previous
        weights, else uniformly).
    transition_pairwise, proposal_pairwise : callable
        ``(B, D) -> (B, N)`` pairwise ``log p(new_block | previous)`` and
        ``log q(new_block | previous)``.
    block_size : int, optional
        Rows per block (default :func:`default_block_size` of ``N``).
    log_f : numpy.ndarray, optional
        ``(N,)`` ``log f(x_n)`` when already computed (:func:`redraw_ancestors` returns
        it); ``transition_pairwise`` is then not called.

    Returns
    -------
    numpy.ndarray
        ``(N,)`` unnormalised log weights (NaN where ``f`` and ``g`` both vanish).
    """
    n = log_prev.shape[0]
    log_n = math.log(n)
    block = block_size or default_block_size(n)
    # f: the predictive mixture under the previous weights
    if log_f is None:
        log_f = log_mixture_density(transition_pairwise, new, log_prev, block)
    # g: the mixture the children were really drawn from
    log_g_mix = log_prev if resampled else np.full(n, -log_n)
    log_g = log_mixture_density(proposal_pairwise, new, log_g_mix, block)
    with np.errstate(invalid="ignore"):
        return (log_f - log_g) + log_likelihood - log_n


def redraw_ancestors(
    new: np.ndarray,
    log_prev: np.ndarray,
    transition_pairwise: Callable[[np.ndarray], np.ndarray],
    rng: np.random.Generator,
    block_size: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A parent for each child from its conditional ``P(a = k | x_n) ∝ w^k p(x_n | x^k)``.

    With the marginal weights the children target ``f(x) p(z | x)``; drawing each child's
    parent from this conditional makes the pairs ``(x_n, a_n)`` target the joint
    ``w^a p(x | x^a) p(z | x)`` with the same weights, so that moves which keep
    ``p(x | parent) p(z | x)^b`` invariant (a tempered update) stay exact. A child drawn
    far from its own parent (by an observation-driven proposal) gets the parent that
    explains it best instead of keeping one that makes it nearly impossible.

    Parameters
    ----------
    new : numpy.ndarray
        ``(M, D)`` children.
    log_prev : numpy.ndarray
        ``(N,)`` normalised log weights of the previous particles.
    transition_pairwise : callable
        ``(B, D) -> (B, N)`` pairwise ``log p(new_block | previous)``.
    rng : numpy.random.Generator
        One uniform per child.
    block_size : int, optional
        Rows per block (default :func:`default_block_size` of ``N``).

    Returns
    -------
    ancestors : numpy.ndarray
        ``(M,)`` int64 indices into the previous particles.
    log_f : numpy.ndarray
        ``(M,)`` ``log sum_k w^k p(x_n | x^k)``, the normaliser of each conditional (the
        predictive mixture of :func:`marginal_log_weights`, computed on the way).
    """
    n = log_prev.shape[0]
    block = block_size or default_block_size(n)
    u = rng.random(new.shape[0])

    def draw(rows: slice) -> tuple[np.ndarray, np.ndarray]:
        b = np.asarray(transition_pairwise(new[rows]), dtype=np.float64) + log_prev
        peak = np.max(b, axis=1, keepdims=True)
        if not np.all(np.isfinite(peak)):
            raise ValueError("a child has zero prior density under every previous particle")
        cdf = np.cumsum(np.exp(b - peak), axis=1)
        pick = (cdf < (u[rows] * cdf[:, -1])[:, None]).sum(axis=1)
        return np.minimum(pick, n - 1).astype(np.int64), np.log(cdf[:, -1]) + peak[:, 0]

    if new.shape[0] == 0:
        return np.empty(0, dtype=np.int64), np.empty(0)
    return in_row_blocks(draw, new.shape[0], block)
