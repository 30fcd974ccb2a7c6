"""The weighted particle set carried from frame to frame."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from smc.logmath import log_sum_exp

__all__ = ["ParticleSet"]


@dataclass(frozen=True, eq=False)
class ParticleSet:
    """Weighted particles of one frame.

    Only the states and log weights are stored; normalised weights, ESS, mean and
    covariance are derived from them.

    Parameters
    ----------
    states : numpy.ndarray
        ``(N, D)`` float64 particle states.
    log_weights : numpy.ndarray
        ``(N,)`` log weights (unnormalised allowed; the filter stores them normalised).
    ancestors : numpy.ndarray or None, optional
        ``(N,)`` index of each particle's parent in the previous set (``None`` at the first
        frame).
    resampled : bool, optional
        Whether the parents were drawn by resampling (otherwise particle ``i`` descends
        from previous particle ``i``).

    Examples
    --------
    >>> import numpy as np
    >>> ps = ParticleSet(np.array([[0.0], [2.0]]), np.log([0.25, 0.75]))
    >>> round(float(ps.mean[0]), 6), round(ps.ess, 6)
    (1.5, 1.6)
    """

    states: np.ndarray
    log_weights: np.ndarray
    ancestors: np.ndarray | None = None
    resampled: bool = False

    def __post_init__(self) -> None:
        states = np.asarray(self.states, dtype=np.float64)
        log_weights = np.asarray(self.log_weights, dtype=np.float64)
        if states.ndim != 2:
            raise ValueError(f"states must have shape (N, D), got {states.shape}")
        if log_weights.shape != (states.shape[0],):
            raise ValueError(
                f"log_weights must have shape ({states.shape[0]},), got {log_weights.shape}"
            )
        if self.ancestors is not None:
            ancestors = np.asarray(self.ancestors)
            if ancestors.shape != (states.shape[0],):
                raise ValueError(
                    f"ancestors must have shape ({states.shape[0]},), got {ancestors.shape}"
                )
            object.__setattr__(self, "ancestors", ancestors)
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "log_weights", log_weights)
        object.__setattr__(self, "resampled", bool(self.resampled))

    @property
    def n_particles(self) -> int:
        """Number of particles ``N``."""
        return int(self.states.shape[0])

    @property
    def dim(self) -> int:
        """State dimension ``D``."""
        return int(self.states.shape[1])

    @cached_property
    def log_normaliser(self) -> float:
        """``log sum exp(log_weights)``."""
        return float(log_sum_exp(self.log_weights))

    @cached_property
    def weights(self) -> np.ndarray:
        """``(N,)`` normalised weights (sum to one)."""
        if not np.isfinite(self.log_normaliser):
            raise ValueError("log_weights has no finite entry, so the weights are undefined")
        w = np.exp(self.log_weights - self.log_normaliser)
        w /= w.sum()
        w.flags.writeable = False
        return w

    @property
    def ess(self) -> float:
        """Effective sample size ``1 / sum w_i^2``, in ``[1, N]``."""
        w = self.weights
        return float(1.0 / np.dot(w, w))

    @property
    def mean(self) -> np.ndarray:
        """``(D,)`` weighted mean of the states."""
        return self.weights @ self.states

    @property
    def cov(self) -> np.ndarray:
        """``(D, D)`` weighted covariance ``sum_i w_i (x_i - m)(x_i - m)^T``."""
        w = self.weights
        centred = self.states - w @ self.states
        return (centred * w[:, None]).T @ centred

    def __repr__(self) -> str:
        return (
            f"ParticleSet(n_particles={self.n_particles}, dim={self.dim}, "
            f"ess={self.ess:.1f}, resampled={self.resampled})"
        )
