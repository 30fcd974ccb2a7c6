"""Adaptive likelihood tempering inside a frame (SMC-sampler steps, Del Moral et al. 2006)."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from smc._checks import positive_int
from smc.logmath import log_sum_exp
from smc.updates._tempering import Cloud, as_settings, check_chain_length, temper
from smc.updates.base import FrameContext, UpdateResult, require_methods
from smc.updates.importance import ImportanceUpdate
from smc.updates.moves import MoveKernel, random_walk_metropolis
from smc.weighting import WEIGHTINGS, marginal_log_weights, redraw_ancestors

__all__ = ["TemperedUpdate", "CRITERIA"]

#: The names accepted by ``TemperedUpdate(criterion=...)``.
CRITERIA: tuple[str, ...] = ("ess", "cess")


class TemperedUpdate:
    """Move from the predicted particles to the posterior through likelihood powers.

    Within frame ``t`` the children ``x ~ q(. | parent)`` start with the standard weights
    without the likelihood, ``carried * p(x | parent) / q(x | parent)``. Then for
    ``0 = b_0 < b_1 < ... < b_K = 1`` each stage multiplies the weights by
    ``p(z | x)^(b_k - b_{k-1})``, with ``b_k`` chosen by a bracketing search so that the criterion
    keeps ``target_ess``; unless ``b_k = 1`` it then resamples (the filter's resampler; each
    particle carries its parent along) and applies ``n_moves`` MCMC moves that leave
    ``p(x | parent_i) p(z | x)^b_k`` invariant for particle ``i``. After stage 0 the
    proposal is not needed. The frame's log-evidence increment is the sum over stages
    (stage 0 included) of ``logsumexp(new log w) - logsumexp(old log w)``: unbiased for the
    evidence, as in any SMC sampler with a fixed schedule (the adaptive schedule adds an
    ``O(1/N)`` bias).

    Frame 0 is tempered too when ``initial`` has ``log_density(states) -> (N,)`` (target
    ``p_0(x) p(z | x)^b``, stage-0 weights uniform); otherwise frame 0 is the plain
    importance step.

    Parameters
    ----------
    target_ess : float, optional
        Fraction in ``(0, 1)`` of ``N`` that each stage's criterion keeps.
    criterion : {"ess", "cess"}, optional
        ``"ess"``: the ESS of the stage's incremental weights ``p(z|x)^(b_k - b_{k-1})``
        (the ESS of the new weights when the current ones are uniform, as after every
        internal resampling). ``"cess"``: the conditional ESS of Zhou, Johansen & Aston
        (2016), ``(sum w u)^2 / (sum w u^2)`` with ``w`` the current normalised weights and
        ``u`` the incremental ones.
    n_moves : int, optional
        MCMC moves after each intermediate stage (``0`` = resample only).
    max_stages : int, optional
        At most this many stages per frame; the last one jumps to ``b = 1``.
    scale : float or None, optional
        Random-walk step: proposal covariance ``scale**2 * C`` with ``C`` the weighted
        covariance of the cloud. ``None`` (default) starts at ``2.38 / sqrt(D)`` and adapts
        it within the frame towards an acceptance rate of 0.234.
    move : callable, optional
        Custom MCMC kernel ``move(states, log_target, target, rng) -> states`` (see
        :mod:`smc.updates.moves`); default :func:`~smc.updates.moves.random_walk_metropolis`.
    chain_length : int or None, optional
        Waste-free SMC (Dau & Chopin 2022): at each intermediate stage resample only
        ``N / chain_length`` particles, run each as an MCMC chain of ``chain_length - 1``
        moves and keep *every* state of every chain as a particle (``N`` again, equally
        weighted; ``n_moves`` is then unused). A stage costs ``(P - 1) N / P`` likelihood
        evaluations (``P = chain_length``), about ``N``, against the standard stage's
        ``n_moves * N``, and the chains' intermediate states are not thrown away. It is a
        standard SMC sampler over the ``N / P`` chains (a chain weighted by the mean of its
        states' weights), so the evidence stays unbiased up to the adaptation, as in the
        standard stage; the random-walk scale is held fixed within a stage and adapted
        between stages. ``chain_length`` must divide ``N``. ``None`` (default): the
        standard resample-move stage.

    Notes
    -----
    Requires a prior with ``log_density_paired``. With ``weighting="marginal"`` stage 0
    weighs the children by the marginal (mixture) weights of :mod:`smc.weighting` and
    redraws each child's parent from ``P(a | x) ∝ w^a p(x | x^a)``
    (:func:`smc.weighting.redraw_ancestors`): the moves then keep ``p(x | a) p(z | x)^b``
    invariant for the pairs the weights are for. That is what an observation-driven
    proposal (:class:`smc.ObservationDrivenProposal`) needs: with the standard weights a
    child drawn from the image is judged against the parent whose row it took, nearly
    always a poor one, and dies; here it is judged against the mixture over all parents
    and keeps the parent that explains it. Cost per
    frame: ``N`` likelihood evaluations for stage 1 plus ``N`` per MCMC move (reported as
    ``FrameDiagnostics.n_likelihood_evals``).

    Examples
    --------
    >>> import numpy as np, smc
    >>> pf = smc.ParticleFilter(
    ...     initial=smc.GaussianInitial(np.zeros(1), np.eye(1)),
    ...     prior=smc.LinearGaussianPrior(np.eye(1), 0.1 * np.eye(1)),
    ...     likelihood=smc.LinearGaussianLikelihood(np.eye(1), 0.01 * np.eye(1)),
    ...     update=smc.TemperedUpdate(), n_particles=200, seed=0)
    >>> diag = pf.step(np.ones(1))
    >>> diag.stages > 1, diag.betas[-1]
    (True, 1.0)
    """

    def __init__(
        self,
        target_ess: float = 0.5,
        criterion: str = "ess",
        n_moves: int = 2,
        max_stages: int = 100,
        scale: float | None = None,
        move: MoveKernel | None = None,
        chain_length: int | None = None,
    ) -> None:
        if chain_length is not None:
            wrong = f"chain_length must be an integer >= 2 or None, got {chain_length!r}"
            if isinstance(chain_length, bool) or not isinstance(chain_length, numbers.Integral):
                raise TypeError(wrong)
            if chain_length < 2:
                raise ValueError(wrong)
        if isinstance(target_ess, bool) or not isinstance(target_ess, numbers.Real):
            raise TypeError(f"target_ess must be a number in (0, 1), got {target_ess!r}")
        if not 0.0 < float(target_ess) < 1.0:
            raise ValueError(f"target_ess must be in (0, 1), got {target_ess!r}")
        if not isinstance(criterion, str) or criterion not in CRITERIA:
            raise ValueError(f"criterion must be one of {list(CRITERIA)}, got {criterion!r}")
        if isinstance(n_moves, bool) or not isinstance(n_moves, numbers.Integral):
            raise TypeError(f"n_moves must be an integer >= 0, got {n_moves!r}")
        if n_moves < 0:
            raise ValueError(f"n_moves must be an integer >= 0, got {n_moves!r}")
        if scale is not None:
            if isinstance(scale, bool) or not isinstance(scale, numbers.Real):
                raise TypeError(f"scale must be a positive number or None, got {scale!r}")
            if not (math.isfinite(float(scale)) and float(scale) > 0.0):
                raise ValueError(f"scale must be a positive finite number, got {scale!r}")
        if move is not None and not callable(move):
            raise TypeError(
                f"move must be callable as move(states, log_target, target, rng), "
                f"got {type(move).__name__}"
            )
        self.target_ess = float(target_ess)
        self.criterion = criterion
        self.n_moves = int(n_moves)
        self.max_stages = positive_int(max_stages, "max_stages")
        self.scale = None if scale is None else float(scale)
        self.move: MoveKernel = random_walk_metropolis if move is None else move
        self.chain_length = None if chain_length is None else int(chain_length)

    @property
    def moves_per_stage(self) -> int:
        """MCMC moves applied per intermediate stage: ``n_moves`` to every particle, or, for a
        waste-free update, ``chain_length - 1`` along each chain."""
        return as_settings(self).moves_per_stage

    def check_particles(self, n_particles: int) -> None:
        """Refuse a ``chain_length`` that does not divide ``n_particles`` (ValueError).

        Runs at every tempered frame; call it to find out before a run.
        """
        check_chain_length(self.chain_length, n_particles)

    def check(
        self, *, initial: Any, prior: Any, likelihood: Any, proposal: Any, weighting: str
    ) -> None:
        """Require ``prior.log_density_paired`` (and, for the marginal weighting, the
        pairwise ``prior.log_density`` and ``proposal.log_density``).

        The arguments are those of :meth:`smc.updates.Update.check`.

        Raises
        ------
        ValueError
            If ``weighting`` is not one of :data:`smc.weighting.WEIGHTINGS`.
        TypeError
            If the prior lacks ``log_density_paired`` (or, for the marginal weighting, the
            prior or the proposal lacks the pairwise ``log_density``).
        """
        if weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
        if weighting == "marginal":
            require_methods(
                prior, "prior", ["log_density"], "the marginal weights mix p over all parents"
            )
            require_methods(
                proposal,
                "proposal",
                ["log_density"],
                "the marginal weights mix q over all parents",
            )
        require_methods(
            prior,
            "prior",
            ["log_density_paired"],
            "TemperedUpdate's moves target p(x | parent) p(z | x)^beta",
        )

    def update(self, ctx: FrameContext) -> UpdateResult:
        """Temper the frame's likelihood from exponent 0 to 1.

        Parameters
        ----------
        ctx : FrameContext
            The frame's context.

        Returns
        -------
        UpdateResult
            The final weighted set, the summed stage log normalisers, the number of stages
            and their exponents.
        """
        if ctx.is_first:
            if not callable(getattr(ctx.initial, "log_density", None)):
                return ImportanceUpdate().update(ctx)
            x = ctx.sample_initial()

            def transition(states: np.ndarray, parents: np.ndarray | None) -> np.ndarray:
                return ctx.log_initial(states)

            log_w = ctx.log_carried.copy()
        else:
            parents = ctx.parents
            assert parents is not None
            ancestors = ctx.ancestors
            x = ctx.propose(parents)

            def transition(states: np.ndarray, parents: np.ndarray | None) -> np.ndarray:
                assert parents is not None
                return ctx.log_transition(states, parents)

            if ctx.weighting == "marginal":
                log_w, parents, ancestors = _marginal_start(ctx, x)
            else:
                log_w = ctx.base_log_weights(x, parents)
        # stage 0, the proposal correction p / q: zero up to rounding with the bootstrap
        increment = float(log_sum_exp(log_w)) - ctx.log_carried_total

        def evaluate(
            states: np.ndarray, parents: np.ndarray | None
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return (
                transition(states, parents),
                np.zeros(states.shape[0]),
                ctx.log_likelihood(states),
            )

        log_lik = ctx.log_likelihood(x)
        n = x.shape[0]
        parents = None if ctx.is_first else parents
        ancestors = None if ctx.is_first else ancestors
        settings = as_settings(self)
        log_b = transition(x, parents) if settings.moves_per_stage else np.zeros(n)
        cloud = Cloud(x, parents, ancestors, log_w, log_b, np.zeros(n), log_lik)
        inc, betas = temper(ctx, cloud, settings, evaluate, transition, np.arange(x.shape[1]))
        return UpdateResult(
            cloud.x,
            cloud.log_w,
            increment + inc,
            ancestors=cloud.ancestors,
            stages=len(betas),
            betas=tuple(betas),
        )

    def __repr__(self) -> str:
        return (
            f"TemperedUpdate(target_ess={self.target_ess}, criterion={self.criterion!r}, "
            f"n_moves={self.n_moves}, max_stages={self.max_stages}, scale={self.scale}"
            + (")" if self.chain_length is None else f", chain_length={self.chain_length})")
        )


def _marginal_start(
    ctx: FrameContext, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stage 0 with the marginal weights: ``(log w without the likelihood, parents,
    ancestors)``, each child's parent redrawn from ``P(a | x) ∝ w^a p(x | x^a)``
    (:func:`smc.weighting.redraw_ancestors`), so that the moves' targets
    ``p(x | parent) p(z | x)^b`` are those of the joint the weights are for."""
    prev = ctx.previous
    assert prev is not None
    old = prev.states

    def transition(b: np.ndarray) -> np.ndarray:
        return ctx.prior.log_density(b, old)

    # one pass over the pairwise prior densities: the parents and the mixture f
    ancestors, log_f = redraw_ancestors(x, prev.log_weights, transition, ctx.rng, ctx.block_size)
    log_w = marginal_log_weights(
        x,
        np.zeros(x.shape[0]),
        prev.log_weights,
        ctx.resampled,
        transition,
        lambda b: ctx.proposal.log_density(b, old, ctx.observation, ctx.prior),
        ctx.block_size,
        log_f=log_f,
    )
    return log_w, old[ancestors], ancestors
