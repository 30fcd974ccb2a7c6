"""The importance update: one reweighting of the proposed children by the likelihood."""

from __future__ import annotations

from typing import Any

from smc.logmath import log_sum_exp
from smc.updates.base import FrameContext, UpdateResult
from smc.weighting import marginal_log_weights, standard_log_weights

__all__ = ["ImportanceUpdate"]


class ImportanceUpdate:
    """Sequential importance sampling: the filter's default (``update=None``).

    Frame 0 weights the draws of ``initial`` by the likelihood; each later frame proposes
    one child per parent and weights it with the filter's scheme (standard path weights or
    marginal mixture weights, see :mod:`smc.weighting`). One stage, ``N`` likelihood
    evaluations per frame.

    Examples
    --------
    >>> import numpy as np, smc
    >>> pf = smc.ParticleFilter(
    ...     initial=smc.GaussianInitial(np.zeros(1), np.eye(1)),
    ...     prior=smc.LinearGaussianPrior(np.eye(1), 0.1 * np.eye(1)),
    ...     likelihood=smc.LinearGaussianLikelihood(np.eye(1), np.eye(1)),
    ...     update=smc.ImportanceUpdate(), n_particles=100, seed=0)
    >>> pf.step(np.zeros(1)).n_likelihood_evals
    100
    """

    def check(
        self, *, initial: Any, prior: Any, likelihood: Any, proposal: Any, weighting: str
    ) -> None:
        """Nothing beyond the filter's own checks (see :meth:`smc.updates.Update.check`)."""

    def update(self, ctx: FrameContext) -> UpdateResult:
        """Propose, then weight by the likelihood (and ``p / q`` or ``f / g``).

        Parameters
        ----------
        ctx : FrameContext
            The frame's context.

        Returns
        -------
        UpdateResult
            The children, their log weights and the evidence increment
            ``logsumexp(log w) - logsumexp(carried)``.
        """
        if ctx.parents is None:
            x = ctx.sample_initial()
            log_lik = ctx.log_likelihood(x)
            # carried weights are uniform, 1/N each: their log-sum-exp is 0
            log_w = standard_log_weights(ctx.log_carried, log_lik)
            return UpdateResult(x, log_w, float(log_sum_exp(log_w)) - 0.0)
        prev = ctx.previous
        assert prev is not None
        old = prev.states
        new = ctx.propose(ctx.parents)
        log_lik = ctx.log_likelihood(new)
        if ctx.weighting == "standard":
            log_p = log_q = None
            if not ctx.from_prior:
                log_p = ctx.log_transition(new, ctx.parents)
                log_q = ctx.log_proposal(new, ctx.parents)
            log_w = standard_log_weights(ctx.log_carried, log_lik, log_p, log_q)
            carried_total = ctx.log_carried_total
        else:
            log_w = marginal_log_weights(
                new,
                log_lik,
                prev.log_weights,
                ctx.resampled,
                lambda b: ctx.prior.log_density(b, old),
                lambda b: ctx.proposal.log_density(b, old, ctx.observation, ctx.prior),
                ctx.block_size,
            )
            carried_total = 0.0
        return UpdateResult(new, log_w, float(log_sum_exp(log_w)) - carried_total)

    def __repr__(self) -> str:
        return "ImportanceUpdate()"
