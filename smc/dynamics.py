"""Transition priors ``p(x_t | x_{t-1})``."""

from __future__ import annotations

import numpy as np

from smc._checks import as_matrix, check_states
from smc.gaussian import GaussianKernel, as_covariance

__all__ = ["LinearGaussianPrior", "is_block_diagonal"]


def is_block_diagonal(cov: object, groups: list[list[int]]) -> bool:
    """Whether ``cov`` has no entries between dimensions of different groups.

    Dimensions in no group count as one more group.

    Examples
    --------
    >>> is_block_diagonal(np.diag([1.0, 2.0, 3.0]), [[0], [1, 2]])
    True
    >>> is_block_diagonal(np.ones((2, 2)), [[0], [1]])
    False
    """
    c = np.asarray(cov, dtype=float)
    label = np.full(c.shape[0], -1)
    for j, g in enumerate(groups):
        label[np.asarray(g, dtype=np.int64)] = j
    return bool(np.all(c[label[:, None] != label[None, :]] == 0.0))


class LinearGaussianPrior:
    """``x_t ~ N(A x_{t-1}, Q)``: a :class:`smc.TransitionPrior` plug-in.

    Parameters
    ----------
    A : array_like
        ``(D, D)`` transition matrix (a scalar for a 1-D model).
    Q : array_like or float
        ``(D, D)`` symmetric positive-definite process-noise covariance, its diagonal, or
        an isotropic variance.

    Examples
    --------
    >>> import numpy as np
    >>> prior = LinearGaussianPrior(0.9 * np.eye(2), 0.1 * np.eye(2))
    >>> x = np.zeros((3, 2))
    >>> prior.log_density(prior.sample(x, np.random.default_rng(0)), x).shape
    (3, 3)
    """

    def __init__(self, A: object, Q: object) -> None:
        self.A = as_matrix(A, "A", (None, None))
        if self.A.shape[0] != self.A.shape[1]:
            raise ValueError(f"A must be square (D, D), got shape {self.A.shape}")
        self.Q = as_covariance(Q, "Q", dim=self.A.shape[0])
        self._kernel = GaussianKernel(self.Q, "Q")
        # whitened means: L^{-1} A x, so pairwise densities need one small matmul per side
        self._whitened_A = self._kernel.whitener @ self.A

    @property
    def dim(self) -> int:
        """State dimension ``D``."""
        return int(self.A.shape[0])

    def factorises_over(self, groups: list[list[int]]) -> bool:
        """Whether ``x' | x`` factorises across ``groups``: ``Q`` block-diagonal over them
        (``A`` may mix the parent's coordinates)."""
        return is_block_diagonal(self.Q, groups)

    def mean(self, states: np.ndarray) -> np.ndarray:
        """Predicted means ``A x`` of the children of ``states``.

        Parameters
        ----------
        states : numpy.ndarray
            ``(N, D)`` parent states.

        Returns
        -------
        numpy.ndarray
            ``(N, D)`` means.
        """
        return check_states(states, "states", self.dim) @ self.A.T

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw one child per parent.

        Parameters
        ----------
        states : numpy.ndarray
            ``(N, D)`` parents.
        rng : numpy.random.Generator
            Source of randomness.

        Returns
        -------
        numpy.ndarray
            ``(N, D)`` children.
        """
        x = check_states(states, "states", self.dim)
        out = self._kernel.noise(x.shape[0], rng)
        out += x @ self.A.T
        return out

    def log_density(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Pairwise ``log p(new[m] | old[n])``.

        Parameters
        ----------
        new : numpy.ndarray
            ``(M, D)`` children.
        old : numpy.ndarray
            ``(N, D)`` parents.

        Returns
        -------
        numpy.ndarray
            ``(M, N)`` log densities.
        """
        new = check_states(new, "new", self.dim)
        old = check_states(old, "old", self.dim)
        k = self._kernel
        return k.log_density_whitened_pairwise(new @ k.whitener.T, old @ self._whitened_A.T)

    def log_density_paired(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Paired ``log p(new[i] | old[i])``.

        Parameters
        ----------
        new, old : numpy.ndarray
            ``(N, D)`` children and their parents.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log densities.
        """
        new = check_states(new, "new", self.dim)
        old = check_states(old, "old", self.dim)
        if new.shape[0] != old.shape[0]:
            raise ValueError(
                f"new and old must have the same length, got {new.shape} and {old.shape}"
            )
        return self._kernel.log_density_paired(new, old @ self.A.T)

    def __repr__(self) -> str:
        return f"LinearGaussianPrior(dim={self.dim})"
