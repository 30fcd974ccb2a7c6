"""The particle filter: composes the plug-ins, weights, resamples and tracks the evidence."""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from smc._checks import is_numeric_array, positive_int
from smc.errors import DegenerateWeightsError
from smc.logmath import log_sum_exp
from smc.particle_set import ParticleSet
from smc.proposals import BootstrapProposal, proposes_from_prior
from smc.resampling import SystematicResampler
from smc.smoothing import ParticleHistory
from smc.updates.base import (
    FrameContext,
    UpdateResult,
    check_ancestors_output,
    check_states_output,
    check_vector_output,
)
from smc.updates.importance import ImportanceUpdate
from smc.weighting import WEIGHTINGS

__all__ = ["ParticleFilter", "FilterResult", "FrameDiagnostics", "Callback"]


@dataclass(frozen=True)
class FrameDiagnostics:
    """What one :meth:`ParticleFilter.step` did.

    Parameters
    ----------
    frame : int
        0-based index of the frame.
    ess : float
        Effective sample size of the new weighted set.
    resampled : bool
        Whether the parents of this frame's particles were drawn by resampling (decided
        from the previous frame's ESS; always ``False`` at frame 0).
    log_evidence_increment : float
        ``log p(z_t | z_{0:t-1})`` estimate of this frame.
    log_evidence : float
        Running ``log p(z_{0:t})`` estimate after this frame.
    time_s : float
        Wall-clock seconds the step took.
    stages : int, optional
        Stages the update used: tempering stages, partitions (plus their tempering stages)
        or annealing layers; 1 for the importance update.
    n_likelihood_evals : int, optional
        Per-particle likelihood evaluations spent in the frame (``N`` for the importance
        update; every MCMC proposal and every partial-likelihood evaluation counts). ``0``
        when not recorded.
    betas : tuple of float, optional
        The likelihood exponent reached at the end of each stage: ``(1.0,)`` for the
        importance update, the exponent of the current group's part for
        :class:`PartitionedUpdate`, each layer's exponent for :class:`AnnealedUpdate`.
    """

    frame: int
    ess: float
    resampled: bool
    log_evidence_increment: float
    log_evidence: float
    time_s: float
    stages: int = 1
    n_likelihood_evals: int = 0
    betas: tuple[float, ...] = ()


#: ``callback(frame_index, particle_set, diagnostics) -> bool | None``; ``True`` stops a run.
Callback = Callable[[int, ParticleSet, FrameDiagnostics], "bool | None"]


@dataclass(frozen=True, eq=False)
class FilterResult:
    """Per-frame output of :meth:`ParticleFilter.run`.

    Parameters
    ----------
    means : numpy.ndarray
        ``(T, D)`` weighted means.
    covs : numpy.ndarray
        ``(T, D, D)`` weighted covariances.
    ess : numpy.ndarray
        ``(T,)`` effective sample sizes.
    resampled : numpy.ndarray
        ``(T,)`` bool, whether frame ``t``'s parents were drawn by resampling.
    log_evidence_increments : numpy.ndarray
        ``(T,)`` per-frame ``log p(z_t | z_{0:t-1})`` estimates.
    times : numpy.ndarray
        ``(T,)`` seconds per step.
    final_particles : ParticleSet
        The weighted particle set after the last processed frame.
    stopped_early : bool
        Whether the callback stopped the run before the observations ran out.
    stages : numpy.ndarray, optional
        ``(T,)`` int, stages the update used per frame (default: ones).
    n_likelihood_evals : numpy.ndarray, optional
        ``(T,)`` int, per-particle likelihood evaluations per frame (default: zeros, i.e.
        not recorded).
    betas : tuple of tuple of float, optional
        Per frame, the likelihood exponent reached at the end of each stage.
    history : ParticleHistory or None, optional
        Every frame's weighted set since the last reset, when the filter was built with
        ``store_history=True`` (input of :func:`smc.backward_simulation`); else ``None``.
    """

    means: np.ndarray
    covs: np.ndarray
    ess: np.ndarray
    resampled: np.ndarray
    log_evidence_increments: np.ndarray
    times: np.ndarray
    final_particles: ParticleSet
    stopped_early: bool = False
    stages: np.ndarray | None = None
    n_likelihood_evals: np.ndarray | None = None
    betas: tuple[tuple[float, ...], ...] = field(default=())
    history: ParticleHistory | None = None

    def __post_init__(self) -> None:
        t = int(np.shape(self.means)[0])
        if self.stages is None:
            object.__setattr__(self, "stages", np.ones(t, dtype=np.int64))
        if self.n_likelihood_evals is None:
            object.__setattr__(self, "n_likelihood_evals", np.zeros(t, dtype=np.int64))

    @property
    def log_evidence(self) -> float:
        """Estimate of ``log p(z_{0:T-1})``: the sum of the increments of this run (NaN
        when the update gives no evidence estimate, e.g. :class:`smc.AnnealedUpdate`)."""
        return float(np.sum(self.log_evidence_increments))

    @property
    def log_evidence_path(self) -> np.ndarray:
        """``(T,)`` running log evidence after each frame."""
        return np.cumsum(self.log_evidence_increments)

    @property
    def n_frames(self) -> int:
        """Number of frames processed ``T``."""
        return int(self.means.shape[0])


def _require(obj: object, name: str, methods: Iterable[str], role: str) -> None:
    missing = [m for m in methods if not callable(getattr(obj, m, None))]
    if missing:
        raise TypeError(
            f"{name} must implement smc.{role} (missing method(s) {', '.join(missing)}), "
            f"got {type(obj).__name__}"
        )


class ParticleFilter:
    """Sequential importance sampling with ESS-triggered resampling.

    Frame 0 draws the particles from ``initial`` and weights them by the likelihood. Each
    later frame (1) resamples the previous set if its ESS is below ``ess_threshold * N``
    (always for ``ess_threshold >= 1``, never for ``0``), (2) proposes one child per parent,
    (3) weights the children with the chosen scheme and (4) adds
    ``logsumexp(new log weights) - logsumexp(carried log weights)`` to the log evidence.

    Parameters
    ----------
    initial : Initial
        Distribution of the first frame's state.
    prior : TransitionPrior
        Dynamics ``p(x_t | x_{t-1})``.
    likelihood : Likelihood
        Observation model ``p(z_t | x_t)``.
    proposal : Proposal, optional
        Importance distribution; default :class:`BootstrapProposal` (the prior). A proposal
        whose class sets ``proposes_from_prior = True`` in the same class body that defines
        its ``propose`` lets the standard scheme skip the (cancelling) prior/proposal density
        terms (a subclass overriding ``propose`` does not inherit it; see
        :func:`smc.proposals.proposes_from_prior`).
    resampler : Resampler, optional
        Ancestor sampler; default :class:`SystematicResampler`.
    n_particles : int, optional
        Number of particles ``N >= 1``.
    weighting : {"standard", "marginal"}, optional
        ``"standard"``: path weights ``w p / q``. ``"marginal"``: mixture weights
        ``f / g`` (O(N^2), computed in blocks of ``block_size`` rows).
    ess_threshold : float, optional
        Resample when ``ESS < ess_threshold * N``; in ``[0, 1]``, ``1`` = every frame.
    seed : int, numpy.random.SeedSequence, numpy.random.Generator or None, optional
        Randomness. An int or seed sequence (or ``None``, which draws fresh entropy once) is
        remembered, so :meth:`reset` and :meth:`run` replay bit-identically; a Generator is
        used as it is and not replayed.
    block_size : int, optional
        Rows per pairwise block in the marginal scheme (default: about 2**20 / N, so a
        block holds about 8 MiB).
    update : Update, optional
        How the children meet the observation: ``None`` (default) is the importance update
        (:class:`ImportanceUpdate`, step 3 above); :class:`TemperedUpdate`,
        :class:`PartitionedUpdate` and :class:`AnnealedUpdate` replace steps 2-4 of every
        frame (the resampling decision of step 1 stays in the filter). See
        :mod:`smc.updates`.
    store_history : bool, optional
        Keep every frame's weighted set (states, normalised log weights, ancestors) in
        :attr:`history`, for :func:`smc.backward_simulation`. Off by default: it holds
        ``T N (D + 2)`` numbers of 8 bytes (19 MB for 100 frames of 1000 particles of 22
        dimensions). Long sequences can use :class:`smc.FixedLagSmoother` instead, which
        keeps ``L + 1`` frames.

    Examples
    --------
    >>> import numpy as np, smc
    >>> pf = smc.ParticleFilter(
    ...     initial=smc.GaussianInitial(np.zeros(1), np.eye(1)),
    ...     prior=smc.LinearGaussianPrior(np.eye(1), 0.1 * np.eye(1)),
    ...     likelihood=smc.LinearGaussianLikelihood(np.eye(1), np.eye(1)),
    ...     n_particles=200, seed=0)
    >>> result = pf.run(np.zeros((5, 1)))
    >>> result.means.shape, result.covs.shape, result.ess.shape
    ((5, 1), (5, 1, 1), (5,))
    """

    def __init__(
        self,
        *,
        initial: Any,
        prior: Any,
        likelihood: Any,
        proposal: Any = None,
        resampler: Any = None,
        n_particles: int = 1000,
        weighting: str = "standard",
        ess_threshold: float = 0.5,
        seed: int | np.random.SeedSequence | np.random.Generator | None = None,
        block_size: int | None = None,
        update: Any = None,
        store_history: bool = False,
    ) -> None:
        if not isinstance(store_history, bool):
            raise TypeError(f"store_history must be True or False, got {store_history!r}")
        self.store_history = store_history
        self.n_particles = positive_int(n_particles, "n_particles")
        if not isinstance(weighting, str) or weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {list(WEIGHTINGS)}, got {weighting!r}")
        self.weighting = weighting
        if isinstance(ess_threshold, bool) or not isinstance(ess_threshold, numbers.Real):
            raise TypeError(f"ess_threshold must be a number in [0, 1], got {ess_threshold!r}")
        if not 0.0 <= float(ess_threshold) <= 1.0:
            raise ValueError(f"ess_threshold must be in [0, 1], got {ess_threshold!r}")
        self.ess_threshold = float(ess_threshold)
        self.block_size = None if block_size is None else positive_int(block_size, "block_size")

        proposal = BootstrapProposal() if proposal is None else proposal
        resampler = SystematicResampler() if resampler is None else resampler
        from_prior = proposes_from_prior(proposal)
        _require(initial, "initial", ["sample"], "Initial")
        _require(likelihood, "likelihood", ["log_likelihood"], "Likelihood")
        needs = {
            "standard": [] if from_prior else ["log_density_paired"],
            "marginal": ["log_density"],
        }[weighting]
        _require(prior, "prior", ["sample", *needs], "TransitionPrior")
        _require(proposal, "proposal", ["propose", *needs], "Proposal")
        if not callable(resampler):
            raise TypeError(
                f"resampler must be callable as resampler(weights, rng), "
                f"got {type(resampler).__name__}"
            )
        self._check_dims(initial=initial, prior=prior, likelihood=likelihood, proposal=proposal)
        update = ImportanceUpdate() if update is None else update
        if not callable(getattr(update, "update", None)):
            raise TypeError(
                "update must implement smc.Update (an update(ctx) method), "
                f"got {type(update).__name__}"
            )
        check = getattr(update, "check", None)
        if callable(check):
            check(
                initial=initial,
                prior=prior,
                likelihood=likelihood,
                proposal=proposal,
                weighting=weighting,
            )
        self.update = update
        self.initial = initial
        self.prior = prior
        self.likelihood = likelihood
        self.proposal = proposal
        self.resampler = resampler
        self._from_prior = from_prior

        if isinstance(seed, np.random.Generator):
            self._seed_seq: np.random.SeedSequence | None = None
            self._rng = seed
        elif seed is None or isinstance(seed, np.random.SeedSequence):
            self._seed_seq = seed if seed is not None else np.random.SeedSequence()
            self._rng = np.random.default_rng(self._seed_seq)
        elif isinstance(seed, numbers.Integral) and not isinstance(seed, bool) and seed >= 0:
            self._seed_seq = np.random.SeedSequence(int(seed))
            self._rng = np.random.default_rng(self._seed_seq)
        else:
            raise TypeError(
                "seed must be a non-negative int, a numpy SeedSequence, a numpy Generator "
                f"or None, got {seed!r}"
            )
        self._particles: ParticleSet | None = None
        self._frame = -1
        self._log_evidence = 0.0
        self._history: list[ParticleSet] | None = [] if store_history else None

    @staticmethod
    def _check_dims(**plugins: Any) -> None:
        dims = {
            name: int(d)
            for name, p in plugins.items()
            if isinstance(d := getattr(p, "dim", None), numbers.Integral)
        }
        if len(set(dims.values())) > 1:
            listing = ", ".join(f"{k}.dim={v}" for k, v in dims.items())
            raise ValueError(f"the plug-ins disagree on the state dimension: {listing}")

    # ------------------------------------------------------------------ state
    @property
    def particles(self) -> ParticleSet | None:
        """The current weighted particle set (``None`` before the first frame)."""
        return self._particles

    @property
    def frame(self) -> int:
        """Index of the last processed frame (``-1`` before the first)."""
        return self._frame

    @property
    def log_evidence(self) -> float:
        """Running estimate of ``log p(z_{0:frame})``."""
        return self._log_evidence

    @property
    def history(self) -> ParticleHistory | None:
        """Every frame's weighted set since the last reset (``store_history=True``).

        ``None`` when the filter does not store its history or before the first frame.
        """
        if not self._history:
            return None
        return ParticleHistory(tuple(self._history))

    @property
    def rng(self) -> np.random.Generator:
        """The generator every random draw of the filter comes from."""
        return self._rng

    def reset(self, seed: int | np.random.SeedSequence | np.random.Generator | None = None) -> None:
        """Forget every frame; optionally re-seed.

        Parameters
        ----------
        seed : int, numpy.random.SeedSequence, numpy.random.Generator or None, optional
            New seed. ``None`` restarts the generator from the remembered seed (a
            bit-identical replay), or keeps using the Generator given at construction.
        """
        if seed is not None:
            if isinstance(seed, np.random.Generator):
                self._seed_seq, self._rng = None, seed
            elif isinstance(seed, np.random.SeedSequence):
                self._seed_seq = seed
            elif isinstance(seed, numbers.Integral) and not isinstance(seed, bool) and seed >= 0:
                self._seed_seq = np.random.SeedSequence(int(seed))
            else:
                raise TypeError(
                    "seed must be a non-negative int, a numpy SeedSequence, a numpy "
                    f"Generator or None, got {seed!r}"
                )
        if self._seed_seq is not None:
            self._rng = np.random.default_rng(self._seed_seq)
        self._particles = None
        self._frame = -1
        self._log_evidence = 0.0
        if self._history is not None:
            self._history = []

    # ------------------------------------------------------------------ checks
    def _states(self, states: Any, source: str, frame: int, dim: int | None) -> np.ndarray:
        return check_states_output(states, self.n_particles, source, frame, dim)

    def _vector(self, values: Any, source: str, frame: int) -> np.ndarray:
        return check_vector_output(values, self.n_particles, source, frame)

    def _ancestors(self, ancestors: Any, frame: int) -> np.ndarray:
        return check_ancestors_output(ancestors, self.n_particles, frame)

    @staticmethod
    def _check_observation(observation: Any, frame: int) -> None:
        if is_numeric_array(observation) and not np.all(np.isfinite(observation)):
            raise ValueError(f"observation at frame {frame} must be finite (got NaN or inf)")

    # ------------------------------------------------------------------ stepping
    def step(self, observation: Any) -> FrameDiagnostics:
        """Advance the filter by one frame.

        Parameters
        ----------
        observation : object
            The frame's observation, passed unchanged to the likelihood and proposal.
            Numeric arrays and numbers must be finite; other objects are not inspected.

        Returns
        -------
        FrameDiagnostics
            ESS, resampling flag, evidence increment and timing of the frame. The new
            weighted set is :attr:`particles`.

        Raises
        ------
        DegenerateWeightsError
            If every weight of the frame is zero. The filter's state is left unchanged,
            its generator included (it is rewound to where it was before the frame), so
            stepping again replays the frame's draws.
        ValueError
            On a non-finite numeric observation or a plug-in returning wrong shapes, NaN
            or ``+inf``.
        """
        frame = self._frame + 1
        self._check_observation(observation, frame)
        start = time.perf_counter()
        rng_state = self._rng.bit_generator.state
        try:
            if self._particles is None:
                ctx = self._first(observation, frame)
            else:
                ctx = self._advance(self._particles, observation, frame)
            out = self.update.update(ctx)
            if not isinstance(out, UpdateResult):
                raise TypeError(
                    f"frame {frame}: update.update must return an smc.UpdateResult, "
                    f"got {type(out).__name__}"
                )
            new_set, increment = self._finish(out, ctx, frame)
        except BaseException:
            # a failed frame leaves no trace: the generator is rewound, so stepping again
            # (after changing a plug-in, say) replays the draws of this frame
            self._rng.bit_generator.state = rng_state
            raise
        elapsed = time.perf_counter() - start
        self._particles = new_set
        if self._history is not None:
            self._history.append(new_set)
        self._frame = frame
        self._log_evidence += increment
        return FrameDiagnostics(
            frame=frame,
            ess=new_set.ess,
            resampled=new_set.resampled,
            log_evidence_increment=increment,
            log_evidence=self._log_evidence,
            time_s=elapsed,
            stages=int(out.stages),
            n_likelihood_evals=int(ctx.n_likelihood_evals),
            betas=tuple(float(b) for b in out.betas),
        )

    def _finish(
        self, out: UpdateResult, ctx: FrameContext, frame: int
    ) -> tuple[ParticleSet, float]:
        # a private copy: the array a plug-in returned may be its own (reused) buffer, and
        # the frozen particle set must neither freeze it nor change when it is reused
        states = np.array(
            self._states(out.states, "update.update (states)", frame, ctx.dim), copy=True
        )
        log_w = np.array(out.log_weights, dtype=np.float64)  # a private copy, normalised below
        if log_w.shape != (self.n_particles,):
            raise ValueError(
                f"frame {frame}: update.update must return ({self.n_particles},) log weights, "
                f"got shape {log_w.shape}"
            )
        if np.isnan(log_w).any() or np.isposinf(log_w).any():
            raise ValueError(
                f"frame {frame}: the importance weights are NaN or +inf; the prior and "
                "proposal log densities are inconsistent (e.g. the proposal gives density "
                "zero to a state it proposed)"
            )
        total = float(log_sum_exp(log_w))
        if total == -math.inf:
            raise DegenerateWeightsError(frame)
        log_w -= total
        ancestors = ctx.ancestors if out.ancestors is None else out.ancestors
        if ancestors is not None:
            ancestors = np.array(ancestors, dtype=np.int64)
            ancestors.flags.writeable = False
        states.flags.writeable = False
        log_w.flags.writeable = False
        increment = float(out.log_evidence_increment)
        return ParticleSet(states, log_w, ancestors, ctx.resampled), increment

    def _context(self, observation: Any, frame: int, **state: Any) -> FrameContext:
        return FrameContext(
            frame=frame,
            observation=observation,
            n_particles=self.n_particles,
            initial=self.initial,
            prior=self.prior,
            likelihood=self.likelihood,
            proposal=self.proposal,
            resampler=self.resampler,
            rng=self._rng,
            weighting=self.weighting,
            from_prior=self._from_prior,
            block_size=self.block_size,
            **state,
        )

    def _first(self, observation: Any, frame: int) -> FrameContext:
        n = self.n_particles
        return self._context(
            observation,
            frame,
            previous=None,
            parents=None,
            ancestors=None,
            resampled=False,
            log_carried=np.full(n, -math.log(n)),
            log_carried_total=0.0,
        )

    def _advance(self, prev: ParticleSet, observation: Any, frame: int) -> FrameContext:
        n = self.n_particles
        old = prev.states
        log_prev = prev.log_weights  # normalised by _finish
        w_prev = prev.weights
        resample = self.ess_threshold >= 1.0 or (
            1.0 / float(np.dot(w_prev, w_prev)) < self.ess_threshold * n
        )
        if resample:
            ancestors = self._ancestors(self.resampler(w_prev, self._rng), frame)
            parents = old[ancestors]
            log_carried = np.full(n, -math.log(n))
            log_carried_total = 0.0
        else:
            ancestors = np.arange(n, dtype=np.int64)
            parents = old
            log_carried = log_prev
            log_carried_total = float(log_sum_exp(log_prev))
        return self._context(
            observation,
            frame,
            previous=prev,
            parents=parents,
            ancestors=ancestors,
            resampled=resample,
            log_carried=log_carried,
            log_carried_total=log_carried_total,
        )

    # ------------------------------------------------------------------ running
    def run(
        self,
        observations: Any,
        callback: Callback | None = None,
        reset: bool = True,
    ) -> FilterResult:
        """Filter a whole sequence of observations.

        Parameters
        ----------
        observations : array_like or iterable
            A ``(T, ...)`` numeric array (one row per frame) or any iterable of per-frame
            observation objects.
        callback : callable, optional
            ``callback(frame_index, particle_set, diagnostics)`` after every frame; a true
            return value stops the run. The callback may use the frame's observation (the
            iterable is advanced only after it returns), so observations can be produced
            lazily, one frame at a time, by a generator.
        reset : bool, optional
            Start from frame 0 with the remembered seed (default). ``False`` continues from
            the current state.

        Returns
        -------
        FilterResult
            Per-frame means, covariances, ESS, resampling flags, evidence increments and
            times; ``log_evidence`` is their sum over this call.

        Raises
        ------
        ValueError
            If ``observations`` is empty, not finite (numeric arrays) or the wrong shape
            for the likelihood.
        DegenerateWeightsError
            If a frame's weights all vanish.

        Notes
        -----
        Before every frame, a prior, proposal or likelihood implementing
        :class:`smc.interfaces.Recentred` receives ``recenter(particles)`` with the current
        weighted set (``None`` before the first frame); plug-ins without ``recenter`` are not
        touched, so their runs are as before.
        """
        if isinstance(observations, np.ndarray):
            if observations.ndim == 0:
                raise ValueError("observations must have a leading frame axis, got a scalar")
            if observations.shape[0] == 0:
                raise ValueError("observations must contain at least one frame")
            if is_numeric_array(observations):
                bad = ~np.isfinite(observations.reshape(observations.shape[0], -1)).all(axis=1)
                if bad.any():
                    raise ValueError(
                        f"observations must be finite: frame {int(np.argmax(bad))} has NaN or inf"
                    )
        elif isinstance(observations, str | bytes) or not isinstance(observations, Iterable):
            raise TypeError(
                "observations must be an array (T, ...) or an iterable of per-frame objects, "
                f"got {type(observations).__name__}"
            )
        if callback is not None and not callable(callback):
            raise TypeError(f"callback must be callable, got {type(callback).__name__}")
        if reset:
            self.reset()
        means: list[np.ndarray] = []
        covs: list[np.ndarray] = []
        ess: list[float] = []
        resampled: list[bool] = []
        increments: list[float] = []
        times: list[float] = []
        stages: list[int] = []
        evals: list[int] = []
        betas: list[tuple[float, ...]] = []
        stopped = False
        centred = _recentred(self.prior, self.proposal, self.likelihood)
        for observation in observations:
            for plugin in centred:
                plugin.recenter(self._particles)
            diag = self.step(observation)
            ps = self._particles
            assert ps is not None
            means.append(ps.mean)
            covs.append(ps.cov)
            ess.append(diag.ess)
            resampled.append(diag.resampled)
            increments.append(diag.log_evidence_increment)
            times.append(diag.time_s)
            stages.append(diag.stages)
            evals.append(diag.n_likelihood_evals)
            betas.append(diag.betas)
            if callback is not None and callback(diag.frame, ps, diag):
                stopped = True
                break
        if not means:
            raise ValueError("observations must contain at least one frame")
        assert self._particles is not None
        return FilterResult(
            means=np.stack(means),
            covs=np.stack(covs),
            ess=np.asarray(ess),
            resampled=np.asarray(resampled, dtype=bool),
            log_evidence_increments=np.asarray(increments),
            times=np.asarray(times),
            final_particles=self._particles,
            stopped_early=stopped,
            stages=np.asarray(stages, dtype=np.int64),
            n_likelihood_evals=np.asarray(evals, dtype=np.int64),
            betas=tuple(betas),
            history=self.history,
        )

    def __repr__(self) -> str:
        return (
            f"ParticleFilter(n_particles={self.n_particles}, weighting={self.weighting!r}, "
            f"ess_threshold={self.ess_threshold}, proposal={self.proposal!r}, "
            f"resampler={self.resampler!r}, update={self.update!r})"
        )


def _recentred(*plugins: Any) -> list[Any]:
    """The distinct plug-ins among ``plugins`` with a callable ``recenter`` (Recentred)."""
    out: list[Any] = []
    for p in plugins:
        if callable(getattr(p, "recenter", None)) and not any(p is q for q in out):
            out.append(p)
    return out
