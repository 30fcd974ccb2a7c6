"""The five plug-in interfaces of the SMC framework.

Every plug-in is vectorised over particles: states are ``(N, D)`` float64 arrays with a
leading particle axis. Interfaces are :class:`typing.Protocol` classes, so a user's plug-in is
any small class with the right methods; nothing forces inheritance.

Pairwise densities return ``(M, N)`` arrays: entry ``[m, n]`` is the log density of
``new[m]`` given ``old[n]``. The marginal weighting scheme needs them; the standard scheme
only needs the cheap paired form (``new[i]`` given ``old[i]``).

One optional interface, :class:`Recentred`, lets a prior, proposal or likelihood follow the
filter's estimate: :meth:`smc.ParticleFilter.run` calls its ``recenter(particles)`` before
every frame; a plug-in made of others passes it on with :func:`recenter_parts`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # the particle set is only named in annotations
    from smc.particle_set import ParticleSet

__all__ = [
    "Initial",
    "TransitionPrior",
    "Proposal",
    "Likelihood",
    "Resampler",
    "Recentred",
    "recenter_parts",
]


@runtime_checkable
class Initial(Protocol):
    """Distribution of the state at the first frame, before any observation."""

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``n`` states, shape ``(n, D)``."""
        ...


@runtime_checkable
class TransitionPrior(Protocol):
    """The dynamics ``p(x_t | x_{t-1})``."""

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw one child per parent: ``(N, D) -> (N, D)``."""
        ...

    def log_density(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Pairwise ``log p(new[m] | old[n])``: ``(M, D), (N, D) -> (M, N)``."""
        ...

    def log_density_paired(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Paired ``log p(new[i] | old[i])``: ``(N, D), (N, D) -> (N,)``."""
        ...


@runtime_checkable
class Proposal(Protocol):
    """The importance distribution ``q(x_t | x_{t-1}, z_t)``.

    The filter passes its ``prior`` to every call, so a proposal that reuses the dynamics
    (the bootstrap proposal *is* the prior) needs no wiring at construction time.
    """

    def propose(
        self,
        parents: np.ndarray,
        observation: Any,
        rng: np.random.Generator,
        prior: TransitionPrior,
    ) -> np.ndarray:
        """Draw one child per parent: ``(N, D) -> (N, D)``."""
        ...

    def log_density(
        self, new: np.ndarray, parents: np.ndarray, observation: Any, prior: TransitionPrior
    ) -> np.ndarray:
        """Pairwise ``log q(new[m] | parents[n], z)``: ``-> (M, N)``."""
        ...

    def log_density_paired(
        self, new: np.ndarray, parents: np.ndarray, observation: Any, prior: TransitionPrior
    ) -> np.ndarray:
        """Paired ``log q(new[i] | parents[i], z)``: ``-> (N,)``."""
        ...


@runtime_checkable
class Likelihood(Protocol):
    """The observation model ``p(z_t | x_t)``."""

    def log_likelihood(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """``log p(z | states[n])`` for every particle: ``(N, D) -> (N,)``."""
        ...


@runtime_checkable
class Resampler(Protocol):
    """Draws ancestor indices from normalised weights."""

    def __call__(self, weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``(N,)`` weights summing to 1 (within float error) -> ``(N,)`` int64 ancestors."""
        ...


@runtime_checkable
class Recentred(Protocol):
    """Optional: a prior, proposal or likelihood that follows the filter's estimate.

    A plug-in whose distribution is built around the previous estimate rather than around
    each parent (the random-search baseline: ``q(x') = N(x'; c, Sigma)`` with ``c`` the
    previous weighted mean), or whose potential adapts to what was tracked so far (a prior
    over the object's shape learned online), implements ``recenter``.
    :meth:`smc.ParticleFilter.run` calls it on the prior, the proposal and the likelihood,
    when they have it, before every frame, with the weighted set of the previous frame
    (``None`` before the first frame of a run: start afresh). A caller driving
    :meth:`smc.ParticleFilter.step` itself calls it the same way. A plug-in made of other
    plug-ins (:class:`smc.ProductLikelihood`) passes the call on to them
    (:func:`recenter_parts`).

    A prior or proposal with ``recenter`` has a transition density that is not a function
    of the previous state alone, so smoothers that need ``p(x_t | x_{t-1})`` cannot use it.
    """

    def recenter(self, particles: ParticleSet | None) -> None:
        """Centre the next frame's draws on ``particles`` (``None``: no estimate yet)."""
        ...


def recenter_parts(parts: Any, particles: ParticleSet | None) -> None:
    """Pass :meth:`Recentred.recenter` on to those of ``parts`` that implement it.

    For plug-ins made of others (a product of likelihoods, a sum of potentials), so that a
    part that follows the estimate is not cut off by the container around it.

    Examples
    --------
    >>> class Spy:
    ...     seen = []
    ...     def recenter(self, particles):
    ...         self.seen.append(particles)
    >>> spy = Spy()
    >>> recenter_parts([spy, object()], None)
    >>> spy.seen
    [None]
    """
    for part in parts:
        method = getattr(part, "recenter", None)
        if callable(method):
            method(particles)
