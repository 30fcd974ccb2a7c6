"""Partitioned sampling (MacCormick & Isard, ECCV 2000): one group of dimensions at a time."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smc.errors import DegenerateWeightsError
from smc.logmath import log_sum_exp
from smc.proposals import proposes_from_prior
from smc.updates._tempering import Cloud, as_settings, temper
from smc.updates.base import (
    FrameContext,
    UpdateResult,
    check_partitions_in_range,
    require_methods,
    require_standard,
    validate_partitions,
)
from smc.updates.importance import ImportanceUpdate
from smc.updates.tempered import TemperedUpdate

__all__ = ["PartitionedUpdate"]


def _known_dim(*plugins: Any) -> int | None:
    for p in plugins:
        d = getattr(p, "dim", None)
        if isinstance(d, int | np.integer) and not isinstance(d, bool):
            return int(d)
    return None


class PartitionedUpdate:
    """Partitioned sampling over ordered groups of state dimensions.

    With groups ``G_1, ..., G_K`` and importance functions ``g_j`` (column ``j`` of
    ``likelihood.log_likelihood_parts(states, z) -> (N, K)``, in log), frame ``t`` runs, for
    ``j = 1..K``: draw a full child ``x' ~ q(. | parent)`` (the prior for the bootstrap
    proposal) and copy its ``G_j`` columns into the particle (all columns for ``j = 1``);
    multiply the weight by ``g_j(x)`` and by ``prod_{i<j} g_i(x) / g_i(x_before)`` (the
    earlier parts at the new versus the previous state; exactly 1 when each part depends only
    on its own group); resample by weight before the next group (each particle carries its
    parent along). After group ``K`` the final correction
    ``log w += log p(z | x) - sum_j log g_j(x)`` (``+ log p(x|parent) - log q(x|parent)``
    for a non-bootstrap proposal) makes the weighted set target the exact posterior; the
    parts need not be the exact factors of the likelihood nor sum to it. The frame's
    log-evidence increment is the sum of the stage log normalisers (the final correction
    included): unbiased.

    Frame 0 is the plain importance step (``initial`` need not factorise).

    Parameters
    ----------
    partitions : list of list of int
        Ordered, disjoint, non-empty groups of state-dimension indices. Dimensions in no
        group are proposed (and, with ``tempered``, moved) with the first group.
    tempered : TemperedUpdate, optional
        Temper within each group: raise ``g_j`` from exponent 0 to 1 in adaptive stages
        with the settings of ``tempered``, moving only group ``j``'s dimensions with MCMC
        invariant for ``q(x | parent) prod_{i<j} g_i(x) g_j(x)^beta``.

    Notes
    -----
    The scheme is exact when the proposal (the prior, for the bootstrap) factorises across
    the groups given the parent, ``q(x | x') = prod_j q_j(x_{G_j} | x')``: block-diagonal
    dynamics, e.g. a :class:`smc.LinearGaussianPrior` whose ``A`` maps each group's parent
    coordinates anywhere but whose ``Q`` is block-diagonal over the groups. Requires
    ``weighting="standard"``. Cost per frame: ``N`` (part) evaluations per stage plus ``N``
    for the final full likelihood, so ``(K + 1) N`` without tempering; a likelihood that
    computes all parts in one call is charged ``N`` per call.

    Examples
    --------
    >>> import numpy as np, smc
    >>> class Parts(smc.LinearGaussianLikelihood):
    ...     def log_likelihood_parts(self, states, z):
    ...         return -0.5 * (states - z) ** 2 / 0.5  # H = I, R = 0.5 I
    >>> pf = smc.ParticleFilter(
    ...     initial=smc.GaussianInitial(np.zeros(2), np.eye(2)),
    ...     prior=smc.LinearGaussianPrior(np.eye(2), 0.1 * np.eye(2)),
    ...     likelihood=Parts(np.eye(2), 0.5 * np.eye(2)),
    ...     update=smc.PartitionedUpdate([[0], [1]]), n_particles=100, seed=0)
    >>> _ = pf.step(np.zeros(2))
    >>> diag = pf.step(np.zeros(2))
    >>> diag.stages, diag.n_likelihood_evals
    (2, 300)
    """

    def __init__(self, partitions: list[list[int]], tempered: TemperedUpdate | None = None) -> None:
        self.partitions = validate_partitions(partitions, "partitions")
        if tempered is not None and not isinstance(tempered, TemperedUpdate):
            raise TypeError(
                f"tempered must be a smc.TemperedUpdate or None, got {type(tempered).__name__}"
            )
        self.tempered = tempered
        self._checked_dim: int | None = None

    @property
    def n_parts(self) -> int:
        """Number of groups ``K``."""
        return len(self.partitions)

    def _check_dim(self, dim: int) -> None:
        if self._checked_dim != dim:
            check_partitions_in_range(self.partitions, dim, "partitions")
            self._checked_dim = dim

    def check(
        self, *, initial: Any, prior: Any, likelihood: Any, proposal: Any, weighting: str
    ) -> None:
        """Require the standard weighting, ``log_likelihood_parts`` and indices in range.

        The arguments are those of :meth:`smc.updates.Update.check`.

        Raises
        ------
        ValueError
            If ``weighting != "standard"`` or a partition index is out of range for the
            plug-ins' ``dim``.
        TypeError
            If the likelihood lacks ``log_likelihood_parts`` (or, with ``tempered``, the
            prior or proposal its paired density).
        """
        require_standard("PartitionedUpdate", weighting)
        require_methods(
            likelihood,
            "likelihood",
            ["log_likelihood_parts"],
            "PartitionedUpdate weights group j by column j of "
            "log_likelihood_parts(states, observation) -> (N, K)",
        )
        if self.tempered is not None:
            from_prior = proposes_from_prior(proposal)
            plugin, name = (prior, "prior") if from_prior else (proposal, "proposal")
            require_methods(
                plugin,
                name,
                ["log_density_paired"],
                "the tempered moves of PartitionedUpdate target its paired density",
            )
        dim = _known_dim(prior, likelihood, initial, proposal)
        if dim is not None:
            self._check_dim(dim)
        from_prior = proposes_from_prior(proposal)
        sampler, name = (prior, "prior") if from_prior else (proposal, "proposal")
        factorises = getattr(sampler, "factorises_over", None)
        groups = [list(g) for g in self.partitions]
        if dim is not None:  # dimensions in no group are proposed with the first one
            covered = {c for g in groups for c in g}
            groups[0] += [c for c in range(dim) if c not in covered]
        if callable(factorises) and not factorises(groups):
            raise ValueError(
                f"PartitionedUpdate needs a {name} that factorises across the partitions "
                f"given the parent (block-diagonal dynamics); {type(sampler).__name__} "
                f"says it does not for partitions {[list(g) for g in self.partitions]}"
            )

    @staticmethod
    def _earlier_parts_ratio(s_new: np.ndarray, s_prev: np.ndarray) -> np.ndarray:
        """``log prod_{i<j} g_i(x_new) / g_i(x_before)``: 0 when each part sees only its
        own group; needed when parts depend on later groups' dimensions (occlusion)."""
        with np.errstate(invalid="ignore"):
            return np.where(np.isneginf(s_new), -np.inf, s_new - s_prev)

    def update(self, ctx: FrameContext) -> UpdateResult:
        """Sample the groups in order, then correct to the full likelihood.

        Parameters
        ----------
        ctx : FrameContext
            The frame's context.

        Returns
        -------
        UpdateResult
            The weighted set, the summed stage log normalisers and the number of stages.
        """
        if ctx.is_first:
            return ImportanceUpdate().update(ctx)
        parents = ctx.parents
        assert parents is not None and ctx.dim is not None
        dim = ctx.dim
        self._check_dim(dim)
        k = self.n_parts
        n = parents.shape[0]
        groups = [np.asarray(g, dtype=np.int64) for g in self.partitions]
        covered = np.zeros(dim, dtype=bool)
        for g in groups:
            covered[g] = True
        move_dims = [np.concatenate([groups[0], np.flatnonzero(~covered)]), *groups[1:]]

        if ctx.from_prior:

            def log_b(states: np.ndarray, par: np.ndarray | None) -> np.ndarray:
                assert par is not None
                return ctx.log_transition(states, par)
        else:

            def log_b(states: np.ndarray, par: np.ndarray | None) -> np.ndarray:
                assert par is not None
                return ctx.log_proposal(states, par)

        ancestors = ctx.ancestors
        log_w = ctx.log_carried.copy()
        total = ctx.log_carried_total
        increment = 0.0
        stages = 0
        betas: list[float] = []
        x = parents  # replaced at j = 0
        s_prev = np.zeros(n)  # sum_{i<j} log g_i at the current state
        s_cur = np.zeros(n)  # sum_{i<=j} log g_i at the current state
        for j in range(k):
            fresh = ctx.propose(parents)
            if j == 0:
                x = fresh
            else:
                x = x.copy()
                x[:, groups[j]] = fresh[:, groups[j]]
            parts = ctx.log_likelihood_parts(x, k)
            s_new = parts[:, :j].sum(axis=1)
            if j > 0:  # the earlier parts at the refreshed state versus the previous one
                log_w = log_w + self._earlier_parts_ratio(s_new, s_prev)
            g = parts[:, j]
            if self.tempered is None:
                log_w = log_w + g
                new_total = float(log_sum_exp(log_w))
                increment += new_total - total
                total = new_total
                stages += 1
                betas.append(1.0)
                s_cur = s_new + g
            else:
                jtotal = float(log_sum_exp(log_w))
                increment += jtotal - total

                def evaluate(
                    states: np.ndarray, par: np.ndarray | None, j: int = j
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
                    p = ctx.log_likelihood_parts(states, k)
                    return log_b(states, par), p[:, :j].sum(axis=1), p[:, j]

                settings = as_settings(self.tempered)
                cloud = Cloud(
                    x,
                    parents,
                    ancestors,
                    log_w,
                    log_b(x, parents) if settings.moves_per_stage else np.zeros(n),
                    s_new,
                    g,
                )
                inc, jbetas = temper(ctx, cloud, settings, evaluate, log_b, move_dims[j])
                increment += inc
                x, parents, ancestors, log_w = cloud.x, cloud.parents, cloud.ancestors, cloud.log_w
                assert parents is not None
                total = float(log_sum_exp(log_w))
                stages += len(jbetas)
                betas.extend(jbetas)
                s_cur = cloud.fixed + cloud.tempered
            if j < k - 1:
                if total == -math.inf:
                    raise DegenerateWeightsError(ctx.frame, f"after partitions[{j}]")
                idx = ctx.resample(log_w)
                x, parents, s_prev = x[idx], parents[idx], s_cur[idx]
                if ancestors is not None:
                    ancestors = ancestors[idx]
                log_w = np.full(n, -math.log(n))
                total = 0.0
        with np.errstate(invalid="ignore"):  # -inf - -inf where the weight is already 0
            correction = self._final_correction(ctx, x, parents, s_cur)
            log_w = np.where(np.isneginf(log_w), -np.inf, log_w + correction)
        increment += float(log_sum_exp(log_w)) - total
        return UpdateResult(
            x, log_w, increment, ancestors=ancestors, stages=stages, betas=tuple(betas)
        )

    def _final_correction(
        self, ctx: FrameContext, x: np.ndarray, parents: np.ndarray, log_parts_sum: np.ndarray
    ) -> np.ndarray:
        """``log p(z|x) - sum_j log g_j(x)`` (``+ log p - log q`` for a non-bootstrap
        proposal): what turns the parts' importance weights into the posterior's."""
        correction = ctx.log_likelihood(x) - log_parts_sum
        if not ctx.from_prior:
            correction = correction + (
                ctx.log_transition(x, parents) - ctx.log_proposal(x, parents)
            )
        return correction

    def __repr__(self) -> str:
        groups = [list(g) for g in self.partitions]
        return f"PartitionedUpdate(partitions={groups}, tempered={self.tempered!r})"
