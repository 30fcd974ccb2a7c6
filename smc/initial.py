"""Initial distributions (the state at the first frame, before any observation)."""

from __future__ import annotations

import numpy as np

from smc._checks import as_vector, check_states, positive_int
from smc.gaussian import GaussianKernel, as_covariance

__all__ = ["GaussianInitial"]


class GaussianInitial:
    """``x_0 ~ N(mean, cov)``: an :class:`smc.Initial` plug-in.

    Parameters
    ----------
    mean : array_like
        ``(D,)`` mean.
    cov : array_like or float
        ``(D, D)`` symmetric positive-definite covariance, its diagonal ``(D,)``, or an
        isotropic variance.

    Examples
    --------
    >>> import numpy as np
    >>> init = GaussianInitial(np.zeros(2), np.eye(2))
    >>> init.sample(5, np.random.default_rng(0)).shape
    (5, 2)
    """

    def __init__(self, mean: object, cov: object) -> None:
        self.mean = as_vector(mean, "mean")
        self.cov = as_covariance(cov, "cov", dim=self.mean.shape[0])
        self._kernel = GaussianKernel(self.cov, "cov")

    @property
    def dim(self) -> int:
        """State dimension ``D``."""
        return int(self.mean.shape[0])

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``n`` states.

        Parameters
        ----------
        n : int
            Number of states.
        rng : numpy.random.Generator
            Source of randomness.

        Returns
        -------
        numpy.ndarray
            ``(n, D)`` states.
        """
        n = positive_int(n, "n")
        out = self._kernel.noise(n, rng)
        out += self.mean
        return out

    def log_density(self, states: np.ndarray) -> np.ndarray:
        """``log N(states[i]; mean, cov)``.

        Parameters
        ----------
        states : numpy.ndarray
            ``(N, D)`` states.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log densities.
        """
        x = check_states(states, "states", self.dim)
        return self._kernel.log_density_paired(x, self.mean)

    def __repr__(self) -> str:
        return f"GaussianInitial(dim={self.dim})"
