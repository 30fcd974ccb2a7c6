"""Observation models ``p(z_t | x_t)``."""

from __future__ import annotations

from typing import Any

import numpy as np

from smc._checks import as_matrix, check_states
from smc.gaussian import GaussianKernel, as_covariance
from smc.interfaces import recenter_parts

__all__ = ["LinearGaussianLikelihood", "ProductLikelihood"]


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


class ProductLikelihood:
    """Independent observation terms fused: ``log p(z | x) = sum_k w_k log p_k(z | x)``.

    Implements :class:`smc.Likelihood`. Use it to add a term of another kind (a keypoint
    detector's, say) to an existing likelihood; a weight below 1 tempers its term.

    Parameters
    ----------
    terms : sequence of (Likelihood, float)
        The terms and their weights (positive).

    Examples
    --------
    >>> import numpy as np, smc
    >>> a = smc.LinearGaussianLikelihood(np.eye(1), np.eye(1))
    >>> both = ProductLikelihood([(a, 1.0), (a, 0.5)])
    >>> x = np.zeros((3, 1)); z = np.ones(1)
    >>> np.allclose(both.log_likelihood(x, z), 1.5 * a.log_likelihood(x, z))
    True
    """

    def __init__(self, terms: Any) -> None:
        terms = list(terms)
        if not terms:
            raise ValueError("ProductLikelihood needs at least one (likelihood, weight) term")
        checked = []
        for i, term in enumerate(terms):
            try:
                lik, weight = term
            except (TypeError, ValueError):
                raise TypeError(f"terms[{i}] must be a (likelihood, weight) pair") from None
            if not callable(getattr(lik, "log_likelihood", None)):
                raise TypeError(f"terms[{i}] has no log_likelihood(states, observation) method")
            try:
                weight = float(weight)
            except (TypeError, ValueError):
                raise ValueError(
                    f"terms[{i}] weight must be a positive number, got {weight!r}"
                ) from None
            if not (np.isfinite(weight) and weight > 0):
                raise ValueError(f"terms[{i}] weight must be a positive number, got {weight}")
            checked.append((lik, weight))
        self.terms = checked

    def recenter(self, particles: Any) -> None:
        """Pass the filter's weighted set on to the terms that follow it
        (:class:`smc.interfaces.Recentred`)."""
        recenter_parts([lik for lik, _ in self.terms], particles)

    def log_likelihood(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """``(N, D) -> (N,)``: the weighted sum of the terms' log likelihoods."""
        total = None
        for lik, weight in self.terms:
            value = weight * np.asarray(lik.log_likelihood(states, observation), dtype=float)
            total = value if total is None else total + value
        return total
