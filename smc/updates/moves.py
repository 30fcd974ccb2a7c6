"""MCMC rejuvenation moves for the tempered updates: :class:`MoveTarget` and the default kernel.

A move kernel is any callable ``move(states, log_target, target, rng) -> states`` that leaves
``target`` invariant, vectorised over particles: ``states (N, D)`` are the current particles,
``log_target (N,)`` their current log target densities, ``target`` a :class:`MoveTarget` and
``rng`` the filter's generator. :func:`random_walk_metropolis` is the default;
:class:`IndependentMetropolis` mixes it with independent proposals from a Gaussian fitted to
the cloud (Chopin 2002).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.linalg import solve_triangular

__all__ = [
    "MoveTarget", "MoveKernel", "random_walk_metropolis", "IndependentMetropolis",
    "safe_cholesky",
]  # fmt: skip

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
    cloud_mean, cloud_cov : numpy.ndarray or None
        The weighted cloud's mean ``(len(dims),)`` and unscaled covariance on ``dims``
        before the stage's resampling (fixed for the stage's moves; ``None`` where the
        caller has none). Kernels that propose independently of the current state use them.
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
        cloud_mean: np.ndarray | None = None,
        cloud_cov: np.ndarray | None = None,
    ) -> None:
        self.beta = float(beta)
        self.dims = np.asarray(dims, dtype=np.int64)
        self.cov = np.asarray(cov, dtype=np.float64)
        self.cloud_mean = None if cloud_mean is None else np.asarray(cloud_mean, np.float64)
        self.cloud_cov = None if cloud_cov is None else np.asarray(cloud_cov, np.float64)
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


class IndependentMetropolis:
    """Independent Metropolis-Hastings proposals from the cloud's Gaussian, mixed with the walk.

    Each particle, independently, with probability ``fraction`` proposes
    ``x* ~ N(m, inflation^2 C)`` on the target's columns, ``m`` and ``C`` the weighted mean
    and covariance of the cloud before the stage's resampling (:attr:`MoveTarget.cloud_mean`,
    :attr:`MoveTarget.cloud_cov`), and accepts with probability
    ``min(1, pi(x*) g(x) / (pi(x) g(x*)))``, ``g`` that Gaussian's density; the other
    particles take a :func:`random_walk_metropolis` step. Both kernels leave each particle's
    target invariant and the choice does not depend on the state, so the mixture does too.
    Where the tempered target is close to Gaussian, the independent proposals are accepted
    often and land anywhere in it, while the walk's steps are short: the particles
    decorrelate in fewer moves. This is the move of Chopin (2002), "A sequential particle
    filter method for static models" (Biometrika 89), for the tempered targets of a frame.

    Parameters
    ----------
    fraction : float
        Probability in ``(0, 1]`` that a particle proposes independently.
    inflation : float
        Spread of the proposal relative to the cloud (``>= 1`` keeps its tails at least as
        wide as the target's, which the acceptance ratio needs to mix well).

    Examples
    --------
    >>> import numpy as np, smc
    >>> from smc.updates.moves import IndependentMetropolis
    >>> pf = smc.ParticleFilter(
    ...     initial=smc.GaussianInitial(np.zeros(2), np.eye(2)),
    ...     prior=smc.LinearGaussianPrior(np.eye(2), 0.1 * np.eye(2)),
    ...     likelihood=smc.LinearGaussianLikelihood(np.eye(2), 0.01 * np.eye(2)),
    ...     update=smc.TemperedUpdate(move=IndependentMetropolis()), n_particles=200, seed=0)
    >>> diag = pf.step(np.ones(2))
    >>> diag.betas[-1]
    1.0
    """

    def __init__(self, fraction: float = 0.5, inflation: float = 1.5) -> None:
        for name, value, low in (("fraction", fraction, 0.0), ("inflation", inflation, 0.0)):
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise TypeError(f"{name} must be a number, got {value!r}")
            if not (np.isfinite(value) and value > low):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        if fraction > 1.0:
            raise ValueError(f"fraction must be in (0, 1], got {fraction!r}")
        self.fraction = float(fraction)
        self.inflation = float(inflation)

    def __call__(
        self,
        states: np.ndarray,
        log_target: np.ndarray,
        target: MoveTarget,
        rng: np.random.Generator,
    ) -> np.ndarray:
        if target.cloud_mean is None or target.cloud_cov is None:
            raise ValueError(
                "IndependentMetropolis needs the cloud's mean and covariance "
                "(MoveTarget.cloud_mean, cloud_cov); this update does not provide them"
            )
        n = states.shape[0]
        dims = target.dims
        d = dims.shape[0]
        chol = self.inflation * safe_cholesky(target.cloud_cov)
        independent = rng.random(n) < self.fraction
        noise = rng.standard_normal((n, d))
        proposed = states.copy()
        walk = states[:, dims] + noise @ target.chol.T
        fresh = target.cloud_mean + noise @ chol.T
        proposed[:, dims] = np.where(independent[:, None], fresh, walk)
        log_proposed = target.log_density(proposed)
        # log g(x) - log g(x*) for the independent rows (the walk is symmetric)
        z_now = _whiten(chol, states[:, dims] - target.cloud_mean)
        correction = np.where(independent, 0.5 * (np.sum(noise**2, axis=1) - z_now), 0.0)
        log_u = np.log(rng.random(n))
        with np.errstate(invalid="ignore"):
            accept = log_u < log_proposed - log_target + correction
        return np.where(accept[:, None], proposed, states)

    def __repr__(self) -> str:
        return f"IndependentMetropolis(fraction={self.fraction}, inflation={self.inflation})"


def _whiten(chol: np.ndarray, centred: np.ndarray) -> np.ndarray:
    """``|L^-1 x|^2`` per row of ``centred (N, d)`` for the lower factor ``L``."""
    z = solve_triangular(chol, centred.T, lower=True)
    return np.sum(z * z, axis=0)
