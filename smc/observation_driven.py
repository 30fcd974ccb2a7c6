"""An observation-driven proposal mixed with the dynamics (ICONDENSATION).

Isard & Blake, "ICONDENSATION: Unifying low-level and high-level tracking in a stochastic
framework" (ECCV 1998): a fraction of the particles is drawn from an *importance function*
``g(x | z_t)`` built from the current image (a detector, colour blobs) and the rest from the
dynamics. So that the filter still targets the posterior, every particle is weighted by
``p(x | x_{t-1}) / q(x | x_{t-1}, z_t)`` with the exact mixture density

    q(x | x_{t-1}, z_t) = (1 - lambda) p(x | x_{t-1}) + lambda g(x | z_t).

A particle thrown far from every parent by ``g`` keeps a small weight unless the dynamics
allow it (``p`` small), which is what makes recovery after a loss a matter of the dynamics'
tails: heavy-tailed dynamics let a good detection take over; Gaussian dynamics barely do.

Examples
--------
>>> import numpy as np, smc
>>> class AtZero:  # an importance function: N(0, 1) in 1-D, whatever the observation
...     def sample(self, n, observation, rng): return rng.standard_normal((n, 1))
...     def log_density(self, states, observation):
...         return -0.5 * states[:, 0] ** 2 - 0.5 * np.log(2 * np.pi)
>>> q = ObservationDrivenProposal(AtZero(), fraction=0.5)
>>> prior = smc.LinearGaussianPrior(np.eye(1), np.eye(1))
>>> x = q.propose(np.full((4, 1), 3.0), None, np.random.default_rng(0), prior)
>>> q.log_density_paired(x, np.full((4, 1), 3.0), None, prior).shape
(4,)
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from smc.interfaces import TransitionPrior

__all__ = ["ImportanceFunction", "ObservationDrivenProposal"]


@runtime_checkable
class ImportanceFunction(Protocol):
    """``g(x | z)``: a distribution over states built from the current observation alone."""

    def sample(self, n: int, observation: Any, rng: np.random.Generator) -> np.ndarray | None:
        """Draw ``n`` states ``(n, D)``, or ``None`` when the observation offers nothing
        (no detection): then every particle comes from the dynamics."""
        ...

    def log_density(self, states: np.ndarray, observation: Any) -> np.ndarray | None:
        """``log g(states[i] | z)``, ``(N, D) -> (N,)``; ``None`` exactly when
        :meth:`sample` returns ``None`` for this observation."""
        ...


class ObservationDrivenProposal:
    """Mix the dynamics with an importance function of the observation (ICONDENSATION).

    Implements :class:`smc.Proposal`. Each child comes from the importance function with
    probability ``fraction`` (independently per particle) and from the dynamics otherwise;
    the densities are the exact mixture (module notes), so any update (importance, tempered,
    partitioned) stays consistent.

    Parameters
    ----------
    importance : ImportanceFunction
        ``g(x | z)``; it may decline a frame (``None``), which makes the proposal the
        bootstrap for that frame.
    fraction : float
        ``lambda`` in ``[0, 1)``.
    """

    def __init__(self, importance: ImportanceFunction, fraction: float = 0.2) -> None:
        if not isinstance(importance, ImportanceFunction):
            raise TypeError(
                "importance must have sample(n, observation, rng) and "
                f"log_density(states, observation); got {type(importance).__name__}"
            )
        try:
            fraction = float(fraction)
        except (TypeError, ValueError):
            raise ValueError(f"fraction must be a number in [0, 1), got {fraction!r}") from None
        if not (0.0 <= fraction < 1.0):
            raise ValueError(f"fraction must be in [0, 1), got {fraction}")
        self.importance = importance
        self.fraction = float(fraction)

    def propose(
        self,
        parents: np.ndarray,
        observation: Any,
        rng: np.random.Generator,
        prior: TransitionPrior,
    ) -> np.ndarray:
        """One child per parent: from ``g`` with probability ``fraction``, else the dynamics."""
        parents = np.asarray(parents, dtype=float)
        children = prior.sample(parents, rng)
        if self.fraction == 0.0:
            return children
        from_image = rng.random(len(parents)) < self.fraction
        n = int(from_image.sum())
        if n:
            drawn = self.importance.sample(n, observation, rng)
            if drawn is not None:
                drawn = np.asarray(drawn, dtype=float)
                if drawn.shape != (n, parents.shape[1]):
                    raise ValueError(
                        f"importance.sample({n}, ...) returned shape {drawn.shape}, expected "
                        f"{(n, parents.shape[1])}"
                    )
                children[from_image] = drawn
        return children

    def recenter(self, particles: Any) -> None:
        """Pass the filter's weighted set before the frame on to the importance function,
        when it takes one (:class:`smc.interfaces.Recentred`; otherwise nothing)."""
        follow = getattr(self.importance, "recenter", None)
        if callable(follow):
            follow(particles)

    def _mix(self, log_p: np.ndarray, log_g: np.ndarray | None) -> np.ndarray:
        if log_g is None or self.fraction == 0.0:
            return log_p
        return np.logaddexp(np.log1p(-self.fraction) + log_p, np.log(self.fraction) + log_g)

    def log_density(
        self, new: np.ndarray, parents: np.ndarray, observation: Any, prior: TransitionPrior
    ) -> np.ndarray:
        """Pairwise ``log q(new[m] | parents[n], z)``, ``(M, N)``."""
        if self.fraction == 0.0:
            return prior.log_density(new, parents)
        log_g = self.importance.log_density(np.asarray(new, dtype=float), observation)
        log_p = prior.log_density(new, parents)
        return self._mix(log_p, None if log_g is None else np.asarray(log_g)[:, None])

    def log_density_paired(
        self, new: np.ndarray, parents: np.ndarray, observation: Any, prior: TransitionPrior
    ) -> np.ndarray:
        """Paired ``log q(new[i] | parents[i], z)``, ``(N,)``."""
        if self.fraction == 0.0:
            return prior.log_density_paired(new, parents)
        log_g = self.importance.log_density(np.asarray(new, dtype=float), observation)
        return self._mix(prior.log_density_paired(new, parents), log_g)
