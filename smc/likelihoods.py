"""Observation models ``p(z_t | x_t)``."""

from __future__ import annotations

from typing import Any

import numpy as np

from smc._checks import as_matrix, check_states
from smc.gaussian import GaussianKernel, as_covariance

__all__ = ["LinearGaussianLikelihood"]


class LinearGaussianLikelihood:
    """``z_t ~ N(H x_t, R)``: a :class:`smc.Likelihood` plug-in.

    Parameters
    ----------
    H : array_like
        ``(dz, D)`` observation matrix.
    R : array_like or float
        ``(dz, dz)`` symmetric positive-definite observation-noise covariance, its
        diagonal, or an isotropic variance.

    Examples
    --------
    >>> import numpy as np
    >>> lik = LinearGaussianLikelihood(np.eye(2), 0.5)
    >>> lik.log_likelihood(np.zeros((4, 2)), np.array([0.1, -0.2])).shape
    (4,)
    """

    def __init__(self, H: object, R: object) -> None:
        self.H = as_matrix(H, "H", (None, None))
        self.R = as_covariance(R, "R", dim=self.H.shape[0])
        self._kernel = GaussianKernel(self.R, "R")
        self._whitened_H = self._kernel.whitener @ self.H

    @property
    def dim(self) -> int:
        """State dimension ``D`` (columns of ``H``)."""
        return int(self.H.shape[1])

    @property
    def obs_dim(self) -> int:
        """Observation dimension ``dz`` (rows of ``H``)."""
        return int(self.H.shape[0])

    def _observation(self, observation: Any) -> np.ndarray:
        try:
            z = np.asarray(observation, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"observation must be a numeric vector of length {self.obs_dim}, "
                f"got {type(observation).__name__}"
            ) from exc
        if z.ndim == 0 and self.obs_dim == 1:
            z = z.reshape(1)
        if z.shape != (self.obs_dim,):
            raise ValueError(f"observation must have shape ({self.obs_dim},), got {z.shape}")
        if not np.all(np.isfinite(z)):
            raise ValueError("observation must be finite")
        return z

    def log_likelihood(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """``log N(z; H x_n, R)`` for every particle.

        Parameters
        ----------
        states : numpy.ndarray
            ``(N, D)`` states.
        observation : array_like
            ``(dz,)`` observation ``z``.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log likelihoods.
        """
        x = check_states(states, "states", self.dim)
        z = self._observation(observation)
        k = self._kernel
        e = x @ self._whitened_H.T
        e -= k.whitener @ z
        return k.log_norm - 0.5 * np.einsum("ij,ij->i", e, e)

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Simulate one observation per state.

        Parameters
        ----------
        states : numpy.ndarray
            ``(N, D)`` states.
        rng : numpy.random.Generator
            Source of randomness.

        Returns
        -------
        numpy.ndarray
            ``(N, dz)`` observations.
        """
        x = check_states(states, "states", self.dim)
        out = self._kernel.noise(x.shape[0], rng)
        out += x @ self.H.T
        return out

    def __repr__(self) -> str:
        return f"LinearGaussianLikelihood(dim={self.dim}, obs_dim={self.obs_dim})"
