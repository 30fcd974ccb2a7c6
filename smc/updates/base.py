"""What an update receives and returns: the frame context, the result and the protocol.

An *update* decides how the children of a frame meet its observation. The filter keeps the
resampling decision (ESS-triggered, before the update runs) and the bookkeeping (normalising,
the running evidence, diagnostics); the update turns the parents and their carried weights
into a weighted set of children and an estimate of the frame's log-evidence increment.

A :class:`FrameContext` gives the update validated, counted access to the plug-ins: every
call of :meth:`FrameContext.log_likelihood` or :meth:`FrameContext.log_likelihood_parts`
adds one evaluation per state to :attr:`FrameContext.n_likelihood_evals`, which the filter
reports per frame.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from smc.logmath import log_sum_exp
from smc.particle_set import ParticleSet
from smc.weighting import standard_log_weights

__all__ = [
    "Update",
    "FrameContext",
    "UpdateResult",
    "validate_partitions",
    "check_partitions_in_range",
    "weighted_covariance",
    "weighted_mean_and_covariance",
]


# ---------------------------------------------------------------------------- validators
def check_states_output(
    states: Any, n: int, source: str, frame: int, dim: int | None
) -> np.ndarray:
    """``states`` as a finite ``(n, dim)`` float array, or a ValueError naming ``source``."""
    x = np.asarray(states, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] != n or (dim is not None and x.shape[1] != dim):
        want = f"({n}, {dim if dim is not None else 'D'})"
        raise ValueError(f"frame {frame}: {source} must return shape {want}, got {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError(f"frame {frame}: {source} returned non-finite states")
    return x


def check_vector_output(values: Any, n: int, source: str, frame: int) -> np.ndarray:
    """``values`` as an ``(n,)`` float array without NaN or ``+inf``."""
    v = np.asarray(values, dtype=np.float64)
    if v.shape != (n,):
        raise ValueError(f"frame {frame}: {source} must return shape ({n},), got {v.shape}")
    if np.isnan(v).any():
        raise ValueError(f"frame {frame}: {source} returned NaN")
    if np.isposinf(v).any():
        raise ValueError(f"frame {frame}: {source} returned +inf")
    return v


def check_ancestors_output(ancestors: Any, n: int, frame: int) -> np.ndarray:
    """``ancestors`` as ``(n,)`` int64 indices in ``[0, n)``."""
    a = np.asarray(ancestors)
    if a.shape != (n,) or a.dtype.kind not in "iu":
        raise ValueError(
            f"frame {frame}: resampler must return ({n},) integer indices, "
            f"got shape {a.shape} dtype {a.dtype}"
        )
    if a.min() < 0 or a.max() >= n:
        raise ValueError(f"frame {frame}: resampler returned indices outside [0, {n})")
    return a.astype(np.int64, copy=False)


def validate_partitions(partitions: Any, name: str = "partitions") -> tuple[tuple[int, ...], ...]:
    """Ordered, disjoint, non-empty groups of non-negative state-dimension indices.

    Parameters
    ----------
    partitions : sequence of sequences of int
        The groups, e.g. ``[[0, 1], [2, 3]]``.
    name : str, optional
        The argument's name in error messages.

    Returns
    -------
    tuple of tuple of int
        The groups as tuples.

    Raises
    ------
    TypeError
        If it is not a sequence of sequences of integers.
    ValueError
        If it is empty, a group is empty, an index is negative or appears twice.

    Examples
    --------
    >>> validate_partitions([[0, 1], [3]])
    ((0, 1), (3,))
    """
    if isinstance(partitions, str | bytes) or not isinstance(partitions, Sequence):
        raise TypeError(f"{name} must be a list of lists of ints, got {partitions!r}")
    if len(partitions) == 0:
        raise ValueError(f"{name} must hold at least one group, got {partitions!r}")
    seen: dict[int, tuple[int, int]] = {}
    out = []
    for j, group in enumerate(partitions):
        if isinstance(group, str | bytes) or not isinstance(group, Sequence | np.ndarray):
            raise TypeError(f"{name}[{j}] must be a list of ints, got {group!r}")
        if len(group) == 0:
            raise ValueError(f"{name}[{j}] is empty; every group needs at least one index")
        idx = []
        for k, d in enumerate(group):
            if isinstance(d, bool) or not isinstance(d, numbers.Integral):
                raise TypeError(f"{name}[{j}][{k}] must be an int, got {d!r}")
            d = int(d)
            if d < 0:
                raise ValueError(f"{name}[{j}][{k}]={d} is negative")
            if d in seen:
                pj, pk = seen[d]
                raise ValueError(
                    f"{name}[{j}][{k}]={d} duplicates {name}[{pj}][{pk}]; the groups must "
                    "be disjoint"
                )
            seen[d] = (j, k)
            idx.append(d)
        out.append(tuple(idx))
    return tuple(out)


def check_partitions_in_range(
    partitions: tuple[tuple[int, ...], ...], dim: int, name: str = "partitions"
) -> None:
    """Raise a ValueError if an index of ``partitions`` is ``>= dim``.

    Parameters
    ----------
    partitions : tuple of tuple of int
        Groups from :func:`validate_partitions`.
    dim : int
        The state dimension ``D``.
    name : str, optional
        The argument's name in error messages.
    """
    for j, group in enumerate(partitions):
        for k, d in enumerate(group):
            if d >= dim:
                raise ValueError(f"{name}[{j}][{k}]={d} is out of range for a {dim}-D state")


# ---------------------------------------------------------------------------- numerics
def weighted_covariance(states: np.ndarray, log_weights: np.ndarray) -> np.ndarray:
    """``(d, d)`` covariance of ``states (N, d)`` under normalised ``exp(log_weights)``.

    Parameters
    ----------
    states : numpy.ndarray
        ``(N, d)`` points.
    log_weights : numpy.ndarray
        ``(N,)`` log weights (unnormalised allowed, at least one finite).

    Returns
    -------
    numpy.ndarray
        ``sum_i w_i (x_i - m)(x_i - m)^T`` with ``m`` the weighted mean.
    """
    return weighted_mean_and_covariance(states, log_weights)[1]


def weighted_mean_and_covariance(
    states: np.ndarray, log_weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(d,)`` weighted mean and ``(d, d)`` covariance of ``states (N, d)`` (see
    :func:`weighted_covariance`)."""
    w = np.exp(log_weights - log_sum_exp(log_weights))
    w /= w.sum()
    mean = w @ states
    centred = states - mean
    return mean, (centred * w[:, None]).T @ centred


# ---------------------------------------------------------------------------- context
class FrameContext:
    """Validated, counted access to the plug-ins for one frame's update.

    Built by :class:`smc.ParticleFilter` after its resampling decision; an update never
    builds one itself. Every random draw goes through :attr:`rng`, the filter's generator.

    Parameters
    ----------
    frame : int
        0-based frame index.
    observation : object
        The frame's observation.
    n_particles : int
        ``N``.
    initial, prior, likelihood, proposal, resampler : object
        The filter's plug-ins.
    rng : numpy.random.Generator
        The filter's generator.
    weighting : str
        The filter's weighting scheme (``"standard"`` or ``"marginal"``).
    from_prior : bool
        Whether the proposal proposes from the prior (its density terms cancel).
    previous : ParticleSet or None
        The previous frame's weighted set (``None`` at frame 0).
    parents : numpy.ndarray or None
        ``(N, D)`` parents after the filter's resampling decision (``None`` at frame 0).
    ancestors : numpy.ndarray or None
        ``(N,)`` index of each parent in ``previous`` (``None`` at frame 0).
    resampled : bool
        Whether the parents were drawn by resampling.
    log_carried : numpy.ndarray
        ``(N,)`` carried log weights: ``-log N`` after resampling and at frame 0, the
        previous normalised log weights otherwise.
    log_carried_total : float
        ``logsumexp(log_carried)`` (exactly ``0.0`` after resampling and at frame 0).
    block_size : int or None
        The filter's block size for pairwise densities.

    Attributes
    ----------
    n_likelihood_evals : int
        Per-state likelihood evaluations made through this context so far.
    """

    def __init__(
        self,
        *,
        frame: int,
        observation: Any,
        n_particles: int,
        initial: Any,
        prior: Any,
        likelihood: Any,
        proposal: Any,
        resampler: Any,
        rng: np.random.Generator,
        weighting: str,
        from_prior: bool,
        previous: ParticleSet | None,
        parents: np.ndarray | None,
        ancestors: np.ndarray | None,
        resampled: bool,
        log_carried: np.ndarray,
        log_carried_total: float,
        block_size: int | None = None,
    ) -> None:
        self.frame = frame
        self.observation = observation
        self.n_particles = n_particles
        self.initial = initial
        self.prior = prior
        self.likelihood = likelihood
        self.proposal = proposal
        self.resampler = resampler
        self.rng = rng
        self.weighting = weighting
        self.from_prior = from_prior
        self.previous = previous
        self.parents = parents
        self.ancestors = ancestors
        self.resampled = resampled
        self.log_carried = log_carried
        self.log_carried_total = log_carried_total
        self.block_size = block_size
        self.n_likelihood_evals = 0

    @property
    def is_first(self) -> bool:
        """Whether this is frame 0 (no parents: the states come from ``initial``)."""
        return self.parents is None

    @property
    def dim(self) -> int | None:
        """State dimension ``D`` (from the parents; ``None`` at frame 0)."""
        return None if self.parents is None else int(self.parents.shape[1])

    # ------------------------------------------------------------ plug-in calls
    def sample_initial(self) -> np.ndarray:
        """``N`` states from ``initial.sample``, validated: ``(N, D)``."""
        return check_states_output(
            self.initial.sample(self.n_particles, self.rng),
            self.n_particles,
            "initial.sample",
            self.frame,
            None,
        )

    def propose(self, parents: np.ndarray) -> np.ndarray:
        """One child per parent from the proposal, validated: ``(N, D) -> (N, D)``.

        Parameters
        ----------
        parents : numpy.ndarray
            ``(N, D)`` parents.

        Returns
        -------
        numpy.ndarray
            ``(N, D)`` children.
        """
        return check_states_output(
            self.proposal.propose(parents, self.observation, self.rng, self.prior),
            self.n_particles,
            "proposal.propose",
            self.frame,
            parents.shape[1],
        )

    def log_likelihood(self, states: np.ndarray) -> np.ndarray:
        """``log p(z | states[i])``, validated and counted (``len(states)`` evaluations).

        Parameters
        ----------
        states : numpy.ndarray
            ``(M, D)`` states.

        Returns
        -------
        numpy.ndarray
            ``(M,)`` log likelihoods (``-inf`` allowed, NaN and ``+inf`` rejected).
        """
        m = int(states.shape[0])
        self.n_likelihood_evals += m
        return check_vector_output(
            self.likelihood.log_likelihood(states, self.observation),
            m,
            "likelihood.log_likelihood",
            self.frame,
        )

    def log_likelihood_parts(self, states: np.ndarray, n_parts: int) -> np.ndarray:
        """``likelihood.log_likelihood_parts(states, z)``, validated and counted.

        Parameters
        ----------
        states : numpy.ndarray
            ``(M, D)`` states.
        n_parts : int
            Expected number of parts ``K`` (columns).

        Returns
        -------
        numpy.ndarray
            ``(M, K)`` log parts (``-inf`` allowed, NaN and ``+inf`` rejected).
        """
        m = int(states.shape[0])
        self.n_likelihood_evals += m
        parts = np.asarray(
            self.likelihood.log_likelihood_parts(states, self.observation), dtype=np.float64
        )
        source = "likelihood.log_likelihood_parts"
        if parts.shape != (m, n_parts):
            raise ValueError(
                f"frame {self.frame}: {source} must return shape ({m}, {n_parts}) "
                f"(one column per partition), got {parts.shape}"
            )
        if np.isnan(parts).any():
            raise ValueError(f"frame {self.frame}: {source} returned NaN")
        if np.isposinf(parts).any():
            raise ValueError(f"frame {self.frame}: {source} returned +inf")
        return parts

    def log_transition(self, new: np.ndarray, parents: np.ndarray) -> np.ndarray:
        """Paired ``log p(new[i] | parents[i])`` from the prior, validated: ``(M,)``."""
        return check_vector_output(
            self.prior.log_density_paired(new, parents),
            int(new.shape[0]),
            "prior.log_density_paired",
            self.frame,
        )

    def log_proposal(self, new: np.ndarray, parents: np.ndarray) -> np.ndarray:
        """Paired ``log q(new[i] | parents[i], z)`` from the proposal, validated: ``(M,)``."""
        return check_vector_output(
            self.proposal.log_density_paired(new, parents, self.observation, self.prior),
            int(new.shape[0]),
            "proposal.log_density_paired",
            self.frame,
        )

    def log_initial(self, states: np.ndarray) -> np.ndarray:
        """``initial.log_density(states)``, validated: ``(M,)``."""
        return check_vector_output(
            self.initial.log_density(states),
            int(states.shape[0]),
            "initial.log_density",
            self.frame,
        )

    def base_log_weights(self, new: np.ndarray, parents: np.ndarray) -> np.ndarray:
        """Standard weights without the likelihood: ``carried + log p - log q``.

        With a proposal that proposes from the prior the density terms cancel and this is
        the carried log weights alone.

        Parameters
        ----------
        new, parents : numpy.ndarray
            ``(N, D)`` children and their parents.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log weights.
        """
        if self.from_prior:
            return standard_log_weights(self.log_carried)
        return standard_log_weights(
            self.log_carried,
            log_transition=self.log_transition(new, parents),
            log_proposal=self.log_proposal(new, parents),
        )

    def resample(self, log_weights: np.ndarray) -> np.ndarray:
        """Ancestor indices drawn by the filter's resampler from ``exp(log_weights)``.

        Parameters
        ----------
        log_weights : numpy.ndarray
            ``(N,)`` log weights, unnormalised, at least one finite.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` int64 indices.
        """
        w = np.exp(log_weights - log_sum_exp(log_weights))
        w /= w.sum()
        return check_ancestors_output(self.resampler(w, self.rng), self.n_particles, self.frame)


@dataclass(frozen=True, eq=False)
class UpdateResult:
    """What an update returns for one frame.

    Parameters
    ----------
    states : numpy.ndarray
        ``(N, D)`` new particles.
    log_weights : numpy.ndarray
        ``(N,)`` their unnormalised log weights (the filter normalises them).
    log_evidence_increment : float
        Estimate of ``log p(z_t | z_{0:t-1})``; ``nan`` for an update that is not a
        consistent Bayesian update (the filter's evidence then becomes NaN).
    ancestors : numpy.ndarray or None, optional
        ``(N,)`` index of each particle's ancestor in the previous set; ``None`` keeps the
        context's ancestors (or none at frame 0).
    stages : int, optional
        Tempering stages, partitions or annealing layers used (1 for importance).
    betas : tuple of float, optional
        The likelihood exponent reached at the end of each stage.
    """

    states: np.ndarray
    log_weights: np.ndarray
    log_evidence_increment: float
    ancestors: np.ndarray | None = None
    stages: int = 1
    betas: tuple[float, ...] = (1.0,)


@runtime_checkable
class Update(Protocol):
    """How the children of a frame meet its observation (``ParticleFilter(update=...)``).

    ``update`` runs once per frame, after the filter's resampling decision, and returns the
    new weighted set (unnormalised log weights), the frame's log-evidence increment and the
    number of stages. ``check`` is optional: when present it runs once, when the filter is
    built, and raises on plug-ins the update cannot work with. The filter normalises the
    weights, accumulates the evidence and reports ``ctx.n_likelihood_evals``.
    """

    def check(
        self, *, initial: Any, prior: Any, likelihood: Any, proposal: Any, weighting: str
    ) -> None:
        """Raise ``TypeError``/``ValueError`` if the update cannot use these plug-ins."""
        ...

    def update(self, ctx: FrameContext) -> UpdateResult:
        """Turn the context's parents (or, at frame 0, ``initial``) into a weighted set."""
        ...


def require_methods(obj: Any, name: str, methods: Sequence[str], why: str) -> None:
    """TypeError naming ``name`` and ``why`` if ``obj`` lacks a callable in ``methods``."""
    missing = [m for m in methods if not callable(getattr(obj, m, None))]
    if missing:
        raise TypeError(
            f"{name} must implement {', '.join(missing)} ({why}), got {type(obj).__name__}"
        )


def require_standard(update: str, weighting: str) -> None:
    """ValueError unless ``weighting == "standard"``."""
    if weighting != "standard":
        raise ValueError(
            f"{update} supports weighting='standard' only: its stage weights are path "
            f"weights of each particle given its own parent, got weighting={weighting!r}"
        )
