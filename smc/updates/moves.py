"""MCMC rejuvenation moves for the tempered updates: :class:`MoveTarget` and the default kernel.

A move kernel is any callable ``move(states, log_target, target, rng) -> states`` that leaves
``target`` invariant, vectorised over particles: ``states (N, D)`` are the current particles,
``log_target (N,)`` their current log target densities, ``target`` a :class:`MoveTarget` and
``rng`` the filter's generator. :func:`random_walk_metropolis` is the default.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["MoveTarget", "MoveKernel", "random_walk_metropolis", "safe_cholesky"]

#: ``move(states (N, D), log_target (N,), target, rng) -> new states (N, D)``.
MoveKernel = Callable[[np.ndarray, np.ndarray, "MoveTarget", np.random.Generator], np.ndarray]


def safe_cholesky(cov: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of a covariance, with a small ridge if it is (near) singular.

    Parameters
    ----------
    cov : numpy.ndarray
        ``(d, d)`` symmetric positive semi-definite matrix.

    Returns
    -------
    numpy.ndarray
        ``(d, d)`` lower-triangular ``L`` with ``L L^T`` close to ``cov``.

    Examples
    --------
    >>> safe_cholesky(np.zeros((2, 2))).shape
    (2, 2)
    """
    c = 0.5 * (cov + cov.T)
    d = c.shape[0]
    level = float(np.mean(np.abs(np.diag(c)))) if d else 0.0
    ridge = 1e-10 * level if level > 0.0 else 1e-12
    for _ in range(8):
        try:
            return np.linalg.cholesky(c + ridge * np.eye(d))
        except np.linalg.LinAlgError:
            ridge *= 100.0
    vals, vecs = np.linalg.eigh(c)
    return vecs * np.sqrt(np.clip(vals, 1e-12, None))


class MoveTarget:
    """The tempered target a move must leave invariant, for particle ``i``:

    ``log pi_i(x) = log b(x | parent_i) + fixed(x) + beta * tempered(x)``

    with ``b`` the transition density ``p(x | parent)`` (``q`` inside
    :class:`smc.PartitionedUpdate` with a non-bootstrap proposal, the initial density at
    frame 0), ``tempered`` the log likelihood (or the current partition's part) and ``fixed``
    the parts of earlier partitions (zero for :class:`smc.TemperedUpdate`).

    Parameters
    ----------
    beta : float
        The current likelihood exponent in ``(0, 1)``.
    dims : numpy.ndarray
        The state columns a move may change.
    cov : numpy.ndarray
        ``(len(dims), len(dims))`` proposal covariance: the scaled covariance of the
        weighted particle cloud on ``dims``.
    parents : numpy.ndarray or None
        ``(N, D)`` parent of each particle (``None`` at frame 0).
    evaluate : callable
        ``evaluate(states, parents) -> (log_b, fixed, tempered)``; counts the likelihood
        evaluations.
    transition : callable
        ``transition(states, parents) -> log_b`` (no likelihood evaluation).
    """

    def __init__(
        self,
        *,
        beta: float,
        dims: np.ndarray,
        cov: np.ndarray,
        parents: np.ndarray | None,
        evaluate: Callable[[np.ndarray, np.ndarray | None], tuple[Any, Any, Any]],
        transition: Callable[[np.ndarray, np.ndarray | None], np.ndarray],
    ) -> None:
        self.beta = float(beta)
        self.dims = np.asarray(dims, dtype=np.int64)
        self.cov = np.asarray(cov, dtype=np.float64)
        self.parents = parents
        self._evaluate = evaluate
        self._transition = transition
        self._chol: np.ndarray | None = None
        self.last: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    @property
    def chol(self) -> np.ndarray:
        """Lower Cholesky factor of :attr:`cov` (computed once)."""
        if self._chol is None:
            self._chol = safe_cholesky(self.cov)
        return self._chol

    def combine(self, log_b: np.ndarray, fixed: np.ndarray, tempered: np.ndarray) -> np.ndarray:
        """``log_b + fixed + beta * tempered``, ``-inf`` where any term is ``-inf``.

        Parameters
        ----------
        log_b, fixed, tempered : numpy.ndarray
            ``(N,)`` terms.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log target densities.
        """
        return log_b + fixed + self.beta * tempered

    def log_density(self, states: np.ndarray) -> np.ndarray:
        """Log target density of every row of ``states`` (``N`` likelihood evaluations).

        Parameters
        ----------
        states : numpy.ndarray
            ``(N, D)`` states, row ``i`` paired with ``parents[i]``.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log densities (``-inf`` outside the support).
        """
        x = np.asarray(states, dtype=np.float64)
        log_b, fixed, tempered = self._evaluate(x, self.parents)
        self.last = (x, log_b, fixed, tempered)
        return self.combine(log_b, fixed, tempered)

    def log_transition(self, states: np.ndarray) -> np.ndarray:
        """``log b(states[i] | parent_i)`` alone (no likelihood evaluation).

        Useful for kernels that propose from the dynamics, whose acceptance ratio then
        needs only the likelihood terms.

        Parameters
        ----------
        states : numpy.ndarray
            ``(N, D)`` states.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log densities.
        """
        return self._transition(np.asarray(states, dtype=np.float64), self.parents)


def random_walk_metropolis(
    states: np.ndarray, log_target: np.ndarray, target: MoveTarget, rng: np.random.Generator
) -> np.ndarray:
    """One random-walk Metropolis step per particle on ``target.dims``, vectorised.

    Proposes ``x* = x + L e`` on the target's columns (``L L^T = target.cov``,
    ``e ~ N(0, I)``) and accepts with probability ``min(1, pi(x*) / pi(x))``; the proposal
    is symmetric, so the step leaves every particle's target invariant.

    Parameters
    ----------
    states : numpy.ndarray
        ``(N, D)`` current particles.
    log_target : numpy.ndarray
        ``(N,)`` their log target densities.
    target : MoveTarget
        The tempered target.
    rng : numpy.random.Generator
        Source of randomness.

    Returns
    -------
    numpy.ndarray
        ``(N, D)`` particles after the step (rejected rows equal the input rows).
    """
    n = states.shape[0]
    dims = target.dims
    proposed = states.copy()
    proposed[:, dims] += rng.standard_normal((n, dims.shape[0])) @ target.chol.T
    log_proposed = target.log_density(proposed)
    log_u = np.log(rng.random(n))
    with np.errstate(invalid="ignore"):
        accept = log_u < log_proposed - log_target
    return np.where(accept[:, None], proposed, states)
