"""The two weighting schemes: standard (path) and marginal (mixture) importance weights.

Notation: ``w^k`` the normalised previous weights, ``x^k`` the previous particles, ``a(n)``
the parent of new particle ``n``.

* standard: ``log w_n = log carried_n + log p(x_n | x^{a(n)}) - log q(x_n | x^{a(n)})
  + log p(z | x_n)``;
* marginal (Klaas, de Freitas & Doucet 2005; eq. 9 of Wu, Lin & Huang 2001):
  ``log w_n = -log N + log f(x_n) - log g(x_n) + log p(z | x_n)`` with
  ``f = sum_k w^k p(. | x^k)`` and ``g`` the mixture the children were drawn from,
  ``sum_k w^k q(. | x^k)`` after resampling, ``(1/N) sum_k q(. | x^k)`` without.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["WEIGHTINGS", "log_mixture_density", "default_block_size"]

#: The names accepted by ``ParticleFilter(weighting=...)``.
WEIGHTINGS: tuple[str, ...] = ("standard", "marginal")

#: Upper bound on the entries of one pairwise block (2**20 float64 = 8 MiB).
MAX_BLOCK_ENTRIES = 2**20


def default_block_size(n_components: int) -> int:
    """Rows per block so that a ``(rows, n_components)`` block has <= 2**20 entries.

    Parameters
    ----------
    n_components : int
        Number of mixture components (columns of a block).

    Returns
    -------
    int
        Block size, at least 1.
    """
    return max(1, MAX_BLOCK_ENTRIES // max(1, n_components))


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
    m = points.shape[0]
    k = log_mix_weights.shape[0]
    out = np.empty(m)
    for start in range(0, m, block_size):
        stop = min(m, start + block_size)
        block = np.asarray(pairwise(points[start:stop]), dtype=np.float64)
        if block.shape != (stop - start, k):
            raise ValueError(
                f"pairwise log_density must return shape ({stop - start}, {k}), got {block.shape}"
            )
        block = block + log_mix_weights
        peak = np.max(block, axis=1)
        if np.isnan(peak).any():
            raise ValueError("pairwise log_density returned NaN")
        safe = np.where(np.isfinite(peak), peak, 0.0)
        block -= safe[:, None]
        np.exp(block, out=block)
        with np.errstate(divide="ignore"):
            out[start:stop] = np.log(block.sum(axis=1)) + safe
    return out
