"""A mixture of proposals with its exact density (defensive importance sampling).

Hesterberg, "Weighted average importance sampling and defensive mixture distributions"
(Technometrics 1995): a proposal that is good where the target is but too light elsewhere
gives importance weights of unbounded variance; mixed with a proposal that covers the
target, the weights stay bounded. Each child is drawn from component ``k`` with
probability ``w_k`` (independently per particle), and it is weighted with the density of
the whole mixture,

    q(x' | x) = sum_k w_k q_k(x' | x),

not with the density of the component it came from: the mixture's density is what the
child was drawn from. ICONDENSATION (:class:`smc.ObservationDrivenProposal`) is the case
of the dynamics and an importance function of the observation; here the components are
any :class:`smc.Proposal`, the bootstrap (:class:`smc.BootstrapProposal`, the dynamics)
among them.

Examples
--------
>>> import numpy as np, smc
>>> prior = smc.LinearGaussianPrior(np.eye(1), np.eye(1))
>>> q = MixtureProposal([smc.BootstrapProposal(), smc.GaussianRandomWalkProposal(0.1)],
...                     [0.5, 0.5])
>>> x = q.propose(np.zeros((4, 1)), None, np.random.default_rng(0), prior)
>>> q.log_density(x, np.zeros((2, 1)), None, prior).shape
(4, 2)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.special import logsumexp

from smc.interfaces import TransitionPrior, recenter_parts

__all__ = ["MixtureProposal"]

_METHODS = ("propose", "log_density", "log_density_paired")


class MixtureProposal:
    """Draw each child from one of several proposals; weight it by the mixture's density.

    Implements :class:`smc.Proposal` (module notes). The component of each child is drawn
    first (one uniform per particle), then each component proposes for its own parents, so
    the random numbers consumed depend on the seed alone.

    Parameters
    ----------
    components : sequence of Proposal
        The proposals mixed.
    weights : sequence of float
        Their probabilities: positive, one per component, summing to 1 (within 1e-9).
    """

    def __init__(self, components: Sequence[Any], weights: Sequence[float]) -> None:
        components = list(components)
        if not components:
            raise ValueError("components must name at least one proposal")
        for k, comp in enumerate(components):
            missing = [m for m in _METHODS if not callable(getattr(comp, m, None))]
            if missing:
                raise TypeError(
                    f"components[{k}] ({type(comp).__name__}) is not a proposal: it has no "
                    + ", ".join(missing)
                )
        try:
            w = np.asarray(weights, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"weights must be numbers, got {weights!r}") from None
        if w.shape != (len(components),):
            raise ValueError(
                f"weights must have one entry per component ({len(components)}), got {w.shape}"
            )
        if not (np.all(np.isfinite(w)) and np.all(w > 0)):
            raise ValueError(f"weights must be positive, got {w.tolist()}")
        if abs(w.sum() - 1.0) > 1e-9:
            raise ValueError(f"weights must sum to 1, got {w.sum()!r}")
        self.components = components
        self.weights = w
        self._log_weights = np.log(w)

    def propose(
        self,
        parents: np.ndarray,
        observation: Any,
        rng: np.random.Generator,
        prior: TransitionPrior,
    ) -> np.ndarray:
        """One child per parent, each from a component drawn with probability ``weights``."""
        parents = np.asarray(parents, dtype=float)
        if parents.ndim != 2:
            raise ValueError(f"parents must be (N, D), got shape {parents.shape}")
        which = np.searchsorted(np.cumsum(self.weights)[:-1], rng.random(len(parents)),
                                side="right")  # fmt: skip
        children = np.empty_like(parents)
        for k, comp in enumerate(self.components):
            mine = which == k
            if not mine.any():
                continue
            drawn = np.asarray(comp.propose(parents[mine], observation, rng, prior), dtype=float)
            if drawn.shape != (int(mine.sum()), parents.shape[1]):
                raise ValueError(
                    f"components[{k}].propose returned shape {drawn.shape} for "
                    f"{int(mine.sum())} parents of dimension {parents.shape[1]}"
                )
            children[mine] = drawn
        return children

    def _mixed(self, method: str, *args: Any) -> np.ndarray:
        """``log sum_k w_k q_k`` from each component's ``method`` (a log density)."""
        terms = [lw + np.asarray(getattr(c, method)(*args), dtype=float)
                 for lw, c in zip(self._log_weights, self.components, strict=True)]  # fmt: skip
        return logsumexp(np.stack(terms), axis=0)

    def log_density(
        self, new: np.ndarray, parents: np.ndarray, observation: Any, prior: TransitionPrior
    ) -> np.ndarray:
        """Pairwise ``log q(new[m] | parents[n])``: ``(M, D), (N, D) -> (M, N)``."""
        return self._mixed("log_density", new, parents, observation, prior)

    def log_density_paired(
        self, new: np.ndarray, parents: np.ndarray, observation: Any, prior: TransitionPrior
    ) -> np.ndarray:
        """Paired ``log q(new[i] | parents[i])``: ``-> (N,)``."""
        return self._mixed("log_density_paired", new, parents, observation, prior)

    def recenter(self, particles: Any) -> None:
        """Pass the filter's weighted set before the frame on to the components that take it
        (:class:`smc.interfaces.Recentred`)."""
        recenter_parts(self.components, particles)

    def __repr__(self) -> str:
        parts = ", ".join(
            f"{w:g} {type(c).__name__}" for w, c in zip(self.weights, self.components, strict=True)
        )
        return f"MixtureProposal({parts})"
