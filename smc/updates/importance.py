"""The importance update: one reweighting of the proposed children by the likelihood."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smc.logmath import log_sum_exp
from smc.updates.base import FrameContext, UpdateResult
from smc.weighting import default_block_size, log_mixture_density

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
        n = ctx.n_particles
        if ctx.parents is None:
            x = ctx.sample_initial()
            log_lik = ctx.log_likelihood(x)
            # carried weights are uniform, 1/N each: their log-sum-exp is 0
            log_w = log_lik - math.log(n)
            return UpdateResult(x, log_w, float(log_sum_exp(log_w)) - 0.0)
        prev = ctx.previous
        assert prev is not None
        old = prev.states
        log_prev = prev.log_weights
        parents = ctx.parents
        new = ctx.propose(parents)
        log_lik = ctx.log_likelihood(new)
        log_n = math.log(n)
        if ctx.weighting == "standard":
            if ctx.resampled:
                log_w = log_lik - log_n
            else:
                log_w = log_lik + log_prev
            if not ctx.from_prior:
                log_p = ctx.log_transition(new, parents)
                log_q = ctx.log_proposal(new, parents)
                log_w = log_w + (log_p - log_q)
            carried_total = ctx.log_carried_total
        else:
            block = ctx.block_size or default_block_size(n)
            # f: the predictive mixture under the previous weights
            log_f = log_mixture_density(
                lambda b: ctx.prior.log_density(b, old), new, log_prev, block
            )
            # g: the mixture the children were really drawn from
            log_g_mix = log_prev if ctx.resampled else np.full(n, -log_n)
            log_g = log_mixture_density(
                lambda b: ctx.proposal.log_density(b, old, ctx.observation, ctx.prior),
                new,
                log_g_mix,
                block,
            )
            with np.errstate(invalid="ignore"):
                log_w = (log_f - log_g) + log_lik - log_n
            carried_total = 0.0
        return UpdateResult(new, log_w, float(log_sum_exp(log_w)) - carried_total)

    def __repr__(self) -> str:
        return "ImportanceUpdate()"
