"""Numerically stable log-space helpers (log-sum-exp, log-add-exp, normalisation, ESS)."""

from __future__ import annotations

import numpy as np

__all__ = ["log_sum_exp", "log_add_exp", "normalise_log_weights", "ess_from_log_weights"]


def log_sum_exp(a: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """``log(sum(exp(a)))`` without overflow, along ``axis`` (all elements if ``None``).

    Entries equal to ``-inf`` contribute nothing; a slice whose entries are all ``-inf``
    gives ``-inf`` (not NaN).

    Parameters
    ----------
    a : numpy.ndarray
        Log values.
    axis : int, optional
        Axis to reduce; ``None`` reduces everything and returns a float.

    Returns
    -------
    float or numpy.ndarray
        The reduced log-sum-exp.

    Examples
    --------
    >>> import numpy as np
    >>> round(float(log_sum_exp(np.log([1.0, 2.0, 3.0]))), 12) == round(float(np.log(6.0)), 12)
    True
    """
    a = np.asarray(a, dtype=np.float64)
    if axis is None:
        if a.size == 0:
            return float("-inf")
        m = float(np.max(a))
        if not np.isfinite(m):
            return m  # all -inf gives -inf; +inf and NaN propagate
        return m + float(np.log(np.sum(np.exp(a - m))))
    m = np.max(a, axis=axis, keepdims=True)
    safe = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(a - safe), axis=axis, keepdims=True)) + safe
    return np.squeeze(out, axis=axis)


def log_add_exp(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``log(exp(a) + exp(b))`` elementwise, several times faster than ``np.logaddexp``.

    ``max + log(1 + exp(-|a - b|))`` with ``log`` instead of ``log1p``: the absolute error is
    a few ulps of 1, far below the precision of log densities of magnitude ~1-1000.

    Parameters
    ----------
    a, b : numpy.ndarray
        Log values of the same shape (``-inf`` allowed).

    Returns
    -------
    numpy.ndarray
        A new array; ``-inf`` where both are ``-inf``.

    Examples
    --------
    >>> import numpy as np
    >>> out = log_add_exp(np.log([1.0]), np.log([3.0]))
    >>> round(float(out[0]), 12) == round(float(np.log(4.0)), 12)
    True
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


def normalise_log_weights(log_weights: np.ndarray) -> tuple[np.ndarray, float]:
    """Shift log weights so that their exponentials sum to one.

    Parameters
    ----------
    log_weights : numpy.ndarray
        ``(N,)`` unnormalised log weights, at least one finite.

    Returns
    -------
    normalised : numpy.ndarray
        ``(N,)`` log weights with ``log_sum_exp(normalised) == 0`` (to rounding).
    log_total : float
        ``log_sum_exp(log_weights)``, the log of the normalising constant.
    """
    total = log_sum_exp(log_weights)
    return log_weights - total, float(total)


def ess_from_log_weights(log_weights: np.ndarray) -> float:
    """Effective sample size ``(sum w)^2 / sum w^2`` of (unnormalised) log weights.

    Parameters
    ----------
    log_weights : numpy.ndarray
        ``(N,)`` log weights; need not be normalised.

    Returns
    -------
    float
        A value in ``[1, N]`` (``0.0`` when every weight is zero, i.e. every log weight
        is ``-inf``).

    Raises
    ------
    ValueError
        If a log weight is NaN or ``+inf`` (the weights are then undefined, not zero).

    Examples
    --------
    >>> import numpy as np
    >>> ess_from_log_weights(np.zeros(10))
    10.0
    """
    lw = np.asarray(log_weights, dtype=np.float64)
    if np.isnan(lw).any() or np.isposinf(lw).any():
        bad = int(np.flatnonzero(np.isnan(lw) | np.isposinf(lw))[0])
        raise ValueError(
            f"log_weights must not hold NaN or +inf: entry {bad} is {float(lw.flat[bad])} "
            "(the effective sample size is undefined)"
        )
    m = float(np.max(lw)) if lw.size else float("-inf")
    if m == -np.inf:
        return 0.0
    w = np.exp(lw - m)
    s = float(np.sum(w))
    return s * s / float(np.dot(w, w))
