"""The paper's dynamics ``p(X_{t+1} | X_t) = N(A X_t, Sigma_2)`` for any tracker state space."""

from __future__ import annotations

import numpy as np

from hand.tracking.state_space import StateSpace
from smc.dynamics import is_block_diagonal
from smc.gaussian import LOG_2PI, GaussianKernel, check_covariance, covariance_from_sigmas
from smc.logmath import log_sum_exp
from smc.updates.base import check_partitions_in_range, validate_partitions
from smc.weighting import default_block_size, in_row_blocks


def checked_drift_and_pose_cov(
    state_space: StateSpace, A: np.ndarray | None, pose_cov: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """The articulation drift ``A`` (identity by default) and the pose covariance, checked
    against the state space (shared by the AX prior and the manifold proposal)."""
    art_dim, pose_dim = state_space.articulation_dim, state_space.pose_dim
    drift = np.eye(art_dim) if A is None else np.asarray(A, dtype=float)
    if drift.shape != (art_dim, art_dim) or not np.all(np.isfinite(drift)):
        raise ValueError(
            f"A must be a finite ({art_dim}, {art_dim}) matrix, got shape {drift.shape}"
        )
    if pose_dim and pose_cov is None:
        raise ValueError(f"pose_cov is required: the state space has a {pose_dim}-D pose")
    pose = check_covariance(np.zeros((0, 0)) if pose_dim == 0 else pose_cov, "pose_cov", pose_dim)
    return drift, pose

__all__ = ["GaussianAXPrior", "GaussianScaleMixturePrior", "ScaleMixturePrior"]


class _StatePrior:
    """Shared plumbing of the priors: the state dimension and the input checks."""

    state_space: StateSpace

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.state_space.dim

    def _check(self, x: np.ndarray, name: str) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise ValueError(f"{name} must be (N, {self.dim}), got shape {x.shape}")
        return x

    @staticmethod
    def _check_tails(tail_prob: float, tail_scale: float) -> tuple[float, float]:
        if not 0.0 <= float(tail_prob) < 1.0:
            raise ValueError(f"tail_prob must be in [0, 1), got {tail_prob}")
        if not float(tail_scale) >= 1.0:
            raise ValueError(f"tail_scale must be >= 1, got {tail_scale}")
        return float(tail_prob), float(tail_scale)


class GaussianAXPrior(_StatePrior):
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
        art_dim, pose_dim = state_space.articulation_dim, state_space.pose_dim
        self.cov = check_covariance(cov, "cov (Sigma_2)", art_dim)
        #: ``(k, k)`` drift of the articulation (the paper's ``A``; keyword ``A``).
        self.drift, self.pose_cov = checked_drift_and_pose_cov(state_space, A, pose_cov)
        self.offset = np.zeros(art_dim) if offset is None else np.asarray(offset, dtype=float)
        if self.offset.shape != (art_dim,):
            raise ValueError(f"offset must have shape ({art_dim},), got {self.offset.shape}")
        dim = pose_dim + art_dim
        self.transition_matrix = np.eye(dim)
        self.transition_matrix[pose_dim:, pose_dim:] = self.drift
        self.transition_offset = np.concatenate([np.zeros(pose_dim), self.offset])
        self.noise_cov = np.zeros((dim, dim))
        self.noise_cov[:pose_dim, :pose_dim] = self.pose_cov
        self.noise_cov[pose_dim:, pose_dim:] = self.cov
        self._noise = GaussianKernel(self.noise_cov)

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
        art_dim, pose_dim = state_space.articulation_dim, state_space.pose_dim
        cov = covariance_from_sigmas(articulation_sigma, "articulation_sigma", art_dim)
        if pose_dim and pose_sigma is None:
            raise ValueError(f"pose_sigma is required: the state space has a {pose_dim}-D pose")
        pose_cov = covariance_from_sigmas(pose_sigma, "pose_sigma", pose_dim) if pose_dim else None
        return cls(state_space, cov, A=A, pose_cov=pose_cov)

    def factorises_over(self, groups: list[list[int]]) -> bool:
        """Whether the transition density factorises across ``groups`` given the parent.

        True when the noise covariance has no entries between different groups (the
        drift may mix the parent's coordinates; the groups' draws stay independent).
        """
        return is_block_diagonal(self.noise_cov, groups)

    def mean(self, states: np.ndarray) -> np.ndarray:
        """Conditional mean ``F x + c`` of the next state, ``(N, D)``."""
        states = self._check(states, "states")
        return states @ self.transition_matrix.T + self.transition_offset

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw one child per parent: ``(N, D) -> (N, D)``."""
        return self._noise.sample(self.mean(states), rng)

    def log_density(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Pairwise ``log p(new[m] | old[n])`` as ``(M, N)`` (Cholesky-whitened matmuls)."""
        return self._noise.log_density_pairwise(self._check(new, "new"), self.mean(old))

    def log_density_paired(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Paired ``log p(new[i] | old[i])`` as ``(N,)``."""
        new = self._check(new, "new")
        old = self._check(old, "old")
        if new.shape[0] != old.shape[0]:
            raise ValueError(f"new and old must have the same rows, got {new.shape} {old.shape}")
        return self._noise.log_density_paired(new, self.mean(old))


class ScaleMixturePrior(_StatePrior):
    """Heavy-tailed random walk with optional per-group resets to a natural distribution.

    Each dimension moves by a two-component Gaussian scale mixture, ``x_t[d] = x_{t-1}[d] +
    sigma_d e_d`` with independent ``e_d ~ (1 - rho) N(0, 1) + rho N(0, kappa^2)``: most
    frames move by about ``sigma``, and a fraction ``rho`` of the joints in a frame jumps by
    about ``kappa sigma`` (real hand motion is fast in bursts: per joint and frame the
    recorded test motion's 95th percentile is 3.4 degrees and its maximum 26 degrees).

    With ``reset_groups``, each group of dimensions (e.g. a finger's four joints) is, with
    probability ``reset_prob``, drawn afresh from ``N(reset_mean_g, reset_cov_gg)`` (the
    natural-motion model's distribution of that finger) instead of moving from its parent: a
    track that lost a finger can find it again without a separate recovery mechanism, and
    the density stays exact (a two-component mixture per group).

    The density factorises over the groups (and over the dimensions outside any group), so
    it is block-diagonal for a partition of the state into those groups: the partitioned
    update's requirement. Implements :class:`smc.TransitionPrior`.

    Parameters
    ----------
    state_space
        The tracker state layout.
    sigmas
        ``(D,)`` per-dimension sigma of the core component, in state units.
    tail_prob
        ``rho`` in ``[0, 1)``: probability that a dimension takes the wide component.
    tail_scale
        ``kappa >= 1``: the wide component's sigma as a multiple of ``sigmas``.
    reset_groups
        Disjoint groups of state-column indices that may reset (default: none).
    reset_prob
        Probability per group and frame of a reset, in ``[0, 1)``.
    reset_mean, reset_cov
        ``(D,)`` (or ``(M, D)``: an equal-weight mixture of ``M`` Gaussians, e.g. centred on
        the natural-motion model's basis configurations) and ``(D, D)``: the reset
        distribution (only each group's block is used).

    Examples
    --------
    >>> space = StateSpace.joint_space(("a", "b"), pose="none")
    >>> prior = ScaleMixturePrior(space, [2.0, 2.0], tail_prob=0.1, tail_scale=5.0)
    >>> prior.sample(np.zeros((4, 2)), np.random.default_rng(0)).shape
    (4, 2)
    """

    def __init__(
        self,
        state_space: StateSpace,
        sigmas: np.ndarray,
        tail_prob: float = 0.1,
        tail_scale: float = 5.0,
        reset_groups: list[list[int]] | None = None,
        reset_prob: float = 0.0,
        reset_mean: np.ndarray | None = None,
        reset_cov: np.ndarray | None = None,
    ) -> None:
        if not isinstance(state_space, StateSpace):
            raise TypeError(f"state_space must be a StateSpace, got {type(state_space).__name__}")
        self.state_space = state_space
        dim = state_space.dim
        sigmas = np.asarray(sigmas, dtype=float).reshape(-1)
        if sigmas.shape != (dim,) or not np.all(np.isfinite(sigmas)) or not np.all(sigmas > 0):
            raise ValueError(f"sigmas must be {dim} positive finite numbers, got {sigmas.tolist()}")
        tail_prob, tail_scale = self._check_tails(tail_prob, tail_scale)
        if not 0.0 <= float(reset_prob) < 1.0:
            raise ValueError(f"reset_prob must be in [0, 1), got {reset_prob}")
        self.sigmas = sigmas
        self.tail_prob = float(tail_prob)
        self.tail_scale = float(tail_scale)
        self.reset_prob = float(reset_prob)
        groups = [] if reset_groups is None or self.reset_prob == 0.0 else reset_groups
        self._groups = []
        if groups:
            valid = validate_partitions(groups, "reset_groups")
            check_partitions_in_range(valid, dim, "reset_groups")
            self._groups = [np.asarray(group, dtype=np.int64) for group in valid]
        self._resets: list[tuple[np.ndarray, np.ndarray, GaussianKernel]] = []
        if self._groups:
            means = np.atleast_2d(np.asarray(reset_mean, dtype=float))
            if (reset_mean is None or means.ndim != 2 or means.shape[1] != dim
                    or means.shape[0] == 0):  # fmt: skip
                raise ValueError(
                    f"reset_mean must be a ({dim},) vector or an (M, {dim}) array of mixture "
                    "means with reset_groups"
                )
            if not np.all(np.isfinite(means)):
                raise ValueError("reset_mean must be finite")
            if reset_cov is None:
                raise ValueError(f"reset_cov must be a ({dim}, {dim}) covariance with reset_groups")
            cov = np.asarray(reset_cov, dtype=float)
            if cov.shape != (dim, dim):
                raise ValueError(f"reset_cov must be ({dim}, {dim}), got shape {cov.shape}")
            for number, group in enumerate(self._groups):
                block = check_covariance(
                    cov[np.ix_(group, group)], f"reset_cov block {number}", len(group)
                )
                self._resets.append((group, means[:, group], GaussianKernel(block)))
        grouped = np.zeros(dim, dtype=bool)
        for group in self._groups:
            grouped[group] = True
        self._ungrouped = np.flatnonzero(~grouped)
        half_log_2pi = 0.5 * LOG_2PI
        self._log_core = np.log1p(-self.tail_prob) - half_log_2pi
        log_tail_prob = np.log(self.tail_prob) if self.tail_prob > 0 else -np.inf
        self._log_tail = log_tail_prob - half_log_2pi - np.log(self.tail_scale)
        self._log_sigmas = np.log(sigmas)

    def factorises_over(self, groups: list[list[int]]) -> bool:
        """Whether the density factorises across ``groups``: every reset group lies inside
        one of them (the per-dimension walk factorises over any grouping)."""
        sets = [set(int(c) for c in g) for g in groups]
        return all(any(set(group.tolist()) <= s for s in sets) for group in self._groups)

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw one child per parent: ``(N, D) -> (N, D)``."""
        states = self._check(states, "states")
        n = states.shape[0]
        scale = np.where(rng.random(states.shape) < self.tail_prob, self.tail_scale, 1.0)
        out = states + rng.standard_normal(states.shape) * scale * self.sigmas
        for group, means, kernel in self._resets:
            reset = rng.random(n) < self.reset_prob
            pick = rng.integers(means.shape[0], size=n) if means.shape[0] > 1 else 0
            fresh = kernel.sample(np.broadcast_to(means[pick], (n, group.size)), rng)
            out[:, group] = np.where(reset[:, None], fresh, out[:, group])
        return out

    def _walk(self, steps: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Per-row log density of standardised steps ``steps[..., cols]`` (summed over cols)."""
        steps = steps[..., cols]
        half_sq = -0.5 * steps * steps
        core = self._log_core + half_sq
        if self.tail_prob > 0.0:
            wide = self._log_tail + half_sq / (self.tail_scale * self.tail_scale)
            core = np.logaddexp(core, wide)
        return (core - self._log_sigmas[cols]).sum(axis=-1)

    def _log(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """``log p(new | old)`` broadcast over leading axes (last axis = state)."""
        steps = (new - old) / self.sigmas
        out = self._walk(steps, self._ungrouped)
        log_keep = np.log1p(-self.reset_prob)
        log_reset = np.log(self.reset_prob) if self.reset_prob > 0 else -np.inf
        for group, means, kernel in self._resets:
            flat = new[..., group].reshape(-1, group.size)
            components = np.stack(
                [kernel.log_density_paired(flat, centre[None]) for centre in means], axis=1
            )
            fresh = log_sum_exp(components, axis=1) - np.log(means.shape[0])
            fresh = np.broadcast_to(fresh.reshape(new.shape[:-1]), out.shape)
            out = out + np.logaddexp(log_keep + self._walk(steps, group), log_reset + fresh)
        return out

    def log_density_paired(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Paired ``log p(new[i] | old[i])`` as ``(N,)``."""
        new = self._check(new, "new")
        old = self._check(old, "old")
        if new.shape[0] != old.shape[0]:
            raise ValueError(f"new and old must have the same rows, got {new.shape} {old.shape}")
        return self._log(new, old)

    def log_density(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Pairwise ``log p(new[m] | old[n])`` as ``(M, N)`` (in row blocks of ~8 MiB)."""
        new = self._check(new, "new")
        old = self._check(old, "old")
        # the (rows, N, D) temporaries bound the block, not the (rows, N) result
        return in_row_blocks(
            lambda rows: self._log(new[rows, None, :], old[None, :, :]),
            new.shape[0],
            default_block_size(old.shape[0] * self.dim),
        )


class GaussianScaleMixturePrior(_StatePrior):
    """Random walk whose step is a two-scale Gaussian mixture with a full covariance.

    ``x_t = x_{t-1} + s e`` with ``e ~ N(0, Sigma)`` and ``s = 1`` with probability ``1 - rho``,
    ``s = kappa`` otherwise (one scale per particle and frame: the whole hand bursts
    together). With ``Sigma`` shaped by the natural-motion model (wide along the learned
    synergies, narrow off them) the learned space guides the search without confining it:
    a hand off the subspace is reached, only more slowly. Unlike
    :class:`ScaleMixturePrior` the density does not factorise over groups of dimensions, so
    it does not suit the partitioned update. Implements :class:`smc.TransitionPrior`.

    Parameters
    ----------
    state_space
        The tracker state layout.
    cov
        ``(D, D)`` covariance of the core step.
    tail_prob, tail_scale
        ``rho`` in ``[0, 1)`` and ``kappa >= 1``.

    Examples
    --------
    >>> space = StateSpace.joint_space(("a", "b"), pose="none")
    >>> prior = GaussianScaleMixturePrior(space, np.diag([4.0, 1.0]), 0.1, 4.0)
    >>> prior.sample(np.zeros((3, 2)), np.random.default_rng(0)).shape
    (3, 2)
    """

    def __init__(
        self, state_space: StateSpace, cov: np.ndarray, tail_prob: float = 0.1,
        tail_scale: float = 4.0,
    ) -> None:  # fmt: skip
        if not isinstance(state_space, StateSpace):
            raise TypeError(f"state_space must be a StateSpace, got {type(state_space).__name__}")
        self.state_space = state_space
        self.cov = check_covariance(cov, "cov", state_space.dim)
        self.tail_prob, self.tail_scale = self._check_tails(tail_prob, tail_scale)
        self._core = GaussianKernel(self.cov)
        self._wide = GaussianKernel(self.cov * self.tail_scale**2)

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw one child per parent: ``(N, D) -> (N, D)``."""
        states = self._check(states, "states")
        scale = np.where(rng.random(states.shape[0]) < self.tail_prob, self.tail_scale, 1.0)
        return states + (rng.standard_normal(states.shape) @ self._core.chol.T) * scale[:, None]

    def factorises_over(self, groups: list[list[int]]) -> bool:
        """Never across two or more groups: one burst scale is shared by the whole state."""
        return len([g for g in groups if len(g)]) <= 1

    def _mix(self, core: np.ndarray, wide: np.ndarray) -> np.ndarray:
        if self.tail_prob == 0.0:
            return core
        return np.logaddexp(np.log1p(-self.tail_prob) + core, np.log(self.tail_prob) + wide)

    def log_density_paired(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Paired ``log p(new[i] | old[i])`` as ``(N,)``."""
        new = self._check(new, "new")
        old = self._check(old, "old")
        if new.shape[0] != old.shape[0]:
            raise ValueError(f"new and old must have the same rows, got {new.shape} {old.shape}")
        return self._mix(
            self._core.log_density_paired(new, old), self._wide.log_density_paired(new, old)
        )

    def log_density(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Pairwise ``log p(new[m] | old[n])`` as ``(M, N)``."""
        new = self._check(new, "new")
        old = self._check(old, "old")
        return self._mix(
            self._core.log_density_pairwise(new, old), self._wide.log_density_pairwise(new, old)
        )
