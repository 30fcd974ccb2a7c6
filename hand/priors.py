"""The paper's dynamics ``p(X_{t+1} | X_t) = N(A X_t, Sigma_2)`` for any tracker state space."""

from __future__ import annotations

import numpy as np

from hand._gaussian import Gaussian, as_covariance, check_covariance
from hand.state_space import StateSpace

__all__ = ["GaussianAXPrior"]


class GaussianAXPrior:
    """Linear-Gaussian transition prior on ``[pose | articulation]`` states.

    The articulation follows ``N(A X_t + c, Sigma_2)``; the global pose diffuses on its own,
    ``N(pose_t, Sigma_pose)``. Together this is one linear-Gaussian transition
    ``N(F x_t + c, Q)`` with ``F = blockdiag(I, A)`` and ``Q = blockdiag(Sigma_pose, Sigma_2)``
    (exposed as :attr:`transition_matrix`, :attr:`transition_offset`, :attr:`noise_cov` for
    Kalman-filter oracles). Implements :class:`smc.TransitionPrior`.

    Parameters
    ----------
    state_space
        The tracker state layout (supplies the pose and articulation dimensions).
    cov
        ``Sigma_2``: ``(k, k)`` articulation covariance.
    A
        ``(k, k)`` drift matrix (default identity: a random walk).
    pose_cov
        ``(p, p)`` pose-diffusion covariance; required when the state space has a pose.
    offset
        ``(k,)`` constant added to ``A X_t`` (default zeros).

    Examples
    --------
    >>> space = StateSpace.joint_space(("a", "b"), pose="none")
    >>> prior = GaussianAXPrior.from_sigmas(space, articulation_sigma=2.0)
    >>> prior.sample(np.zeros((3, 2)), np.random.default_rng(0)).shape
    (3, 2)
    """

    def __init__(
        self,
        state_space: StateSpace,
        cov: np.ndarray,
        A: np.ndarray | None = None,
        pose_cov: np.ndarray | None = None,
        offset: np.ndarray | None = None,
    ) -> None:
        if not isinstance(state_space, StateSpace):
            raise TypeError(f"state_space must be a StateSpace, got {type(state_space).__name__}")
        self.state_space = state_space
        k, p = state_space.articulation_dim, state_space.pose_dim
        self.cov = check_covariance(cov, k, "cov (Sigma_2)")
        self.A = np.eye(k) if A is None else np.asarray(A, dtype=float)
        if self.A.shape != (k, k) or not np.all(np.isfinite(self.A)):
            raise ValueError(f"A must be a finite ({k}, {k}) matrix, got shape {self.A.shape}")
        if p and pose_cov is None:
            raise ValueError(f"pose_cov is required: the state space has a {p}-D pose")
        self.pose_cov = check_covariance(np.zeros((0, 0)) if p == 0 else pose_cov, p, "pose_cov")
        self.offset = np.zeros(k) if offset is None else np.asarray(offset, dtype=float)
        if self.offset.shape != (k,):
            raise ValueError(f"offset must have shape ({k},), got {self.offset.shape}")
        d = p + k
        self.transition_matrix = np.eye(d)
        self.transition_matrix[p:, p:] = self.A
        self.transition_offset = np.concatenate([np.zeros(p), self.offset])
        self.noise_cov = np.zeros((d, d))
        self.noise_cov[:p, :p] = self.pose_cov
        self.noise_cov[p:, p:] = self.cov
        self._noise = Gaussian(self.noise_cov)

    @classmethod
    def from_sigmas(
        cls,
        state_space: StateSpace,
        articulation_sigma: float | np.ndarray,
        pose_sigma: float | np.ndarray | None = None,
        A: np.ndarray | None = None,
    ) -> GaussianAXPrior:
        """Diagonal covariances from per-dimension standard deviations (scalars broadcast).

        ``pose_sigma`` is in the pose's own units: pixels for tx/ty, radians for the rotation,
        log units for the scale.
        """
        k, p = state_space.articulation_dim, state_space.pose_dim
        cov = as_covariance(articulation_sigma, k, "articulation_sigma")
        if p and pose_sigma is None:
            raise ValueError(f"pose_sigma is required: the state space has a {p}-D pose")
        pose_cov = as_covariance(pose_sigma, p, "pose_sigma") if p else None
        return cls(state_space, cov, A=A, pose_cov=pose_cov)

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.state_space.dim

    def _check(self, x: np.ndarray, name: str) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise ValueError(f"{name} must be (N, {self.dim}), got shape {x.shape}")
        return x

    def mean(self, states: np.ndarray) -> np.ndarray:
        """Conditional mean ``F x + c`` of the next state, ``(N, D)``."""
        x = self._check(states, "states")
        return x @ self.transition_matrix.T + self.transition_offset

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw one child per parent: ``(N, D) -> (N, D)``."""
        return self._noise.sample(self.mean(states), rng)

    def log_density(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Pairwise ``log p(new[m] | old[n])`` as ``(M, N)`` (Cholesky-whitened matmuls)."""
        return self._noise.log_pdf_pairwise(self._check(new, "new"), self.mean(old))

    def log_density_paired(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Paired ``log p(new[i] | old[i])`` as ``(N,)``."""
        new = self._check(new, "new")
        old = self._check(old, "old")
        if new.shape[0] != old.shape[0]:
            raise ValueError(f"new and old must have the same rows, got {new.shape} {old.shape}")
        return self._noise.log_pdf_paired(new, self.mean(old))
