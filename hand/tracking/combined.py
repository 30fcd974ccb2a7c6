"""Weighted sums of likelihood terms, projected once (:class:`CombinedLikelihood`).

The terms (:class:`~hand.tracking.edge.EdgeLikelihood`,
:class:`~hand.tracking.silhouette.SilhouetteLikelihood`) share one projection and one
occlusion pass per batch; the sum can be tempered, split into per-link and per-part shares
(for partitioned updates) and extended by a state prior.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

from hand.tracking.occlusion import ProjectedStates, _ProjectedLikelihood
from hand.tracking.state_space import StateSpace
from smc.interfaces import recenter_parts
from smc.updates.base import check_partitions_in_range, validate_partitions

__all__ = ["CombinedLikelihood"]


class CombinedLikelihood:
    """Weighted sum of likelihood terms in log space, ``sum_i w_i log p_i``; one projection.

    Implements :class:`smc.Likelihood`. All terms must share one model and state space.

    Parameters
    ----------
    terms
        ``(likelihood, weight)`` pairs (e.g. an :class:`EdgeLikelihood` and a
        :class:`SilhouetteLikelihood`).
    temperature
        ``T > 0``: the result is ``sum_i w_i log p_i / T``. Neighbouring edge points and
        silhouette pixels are strongly correlated, so the product of their terms is
        over-confident (one particle set's log likelihoods span hundreds of nats); ``T``
        divides the number of effectively independent measurements. Chosen by the measured
        coverage of the truth (``benchmarks/likelihood_temperature.py``).
    parts
        Groups of link indices for :meth:`log_likelihood_parts` (one column per group);
        default: the model's branches (:func:`hand.tracking.partitions.branch_partitions`: palm,
        thumb, index, middle, ring, little for the hand).
    prior
        Optional state potential added after tempering, e.g. a
        :class:`hand.tracking.natural_prior.NaturalPosePrior` (the natural-motion model as a soft
        prior); anything with ``log_density(states) -> (N,)`` and, for
        :meth:`log_likelihood_parts`, ``log_density_parts(states) -> (N, K)`` over the same
        parts.
    """

    def __init__(
        self,
        terms: Sequence[tuple[_ProjectedLikelihood, float]],
        temperature: float = 1.0,
        parts: Sequence[Sequence[int]] | None = None,
        prior: Any = None,
    ) -> None:
        if prior is not None and not callable(getattr(prior, "log_density", None)):
            raise TypeError(f"prior must have a log_density method, got {type(prior).__name__}")
        self.prior = prior
        if isinstance(temperature, bool) or not (
            isinstance(temperature, numbers.Real) and math.isfinite(temperature)
        ):
            raise TypeError(f"temperature must be a positive number, got {temperature!r}")
        if not temperature > 0:
            raise ValueError(f"temperature must be positive, got {temperature}")
        self.temperature = float(temperature)
        terms = list(terms)
        if not terms:
            raise ValueError("terms must hold at least one (likelihood, weight) pair")
        for i, item in enumerate(terms):
            if not (isinstance(item, tuple) and len(item) == 2):
                raise TypeError(f"terms[{i}] must be a (likelihood, weight) pair")
            lik, wgt = item
            if not isinstance(lik, _ProjectedLikelihood):
                raise TypeError(f"terms[{i}] must be an EdgeLikelihood or SilhouetteLikelihood")
            if not math.isfinite(wgt):
                raise ValueError(f"terms[{i}] weight must be finite, got {wgt}")
        first = terms[0][0]
        for i, (lik, _) in enumerate(terms[1:], start=1):
            if lik.model is not first.model or lik.state_space is not first.state_space:
                raise ValueError(f"terms[{i}] uses another model or state space than terms[0]")
            if lik.clip_joints != first.clip_joints:
                raise ValueError(f"terms[{i}] clip_joints differs from terms[0]")
        self.terms = [(lik, float(w)) for lik, w in terms]
        n_links = len(first.model.link_names)
        if parts is None:
            self.parts = None
        else:
            groups = validate_partitions(parts, "parts")
            check_partitions_in_range(groups, n_links, "parts")
            self.parts = [np.asarray(g, dtype=np.int64) for g in groups]

    @property
    def state_space(self) -> StateSpace:
        """The shared state space."""
        return self.terms[0][0].state_space

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.state_space.dim

    def recenter(self, particles: Any) -> None:
        """Pass the filter's weighted set on to a state prior that adapts to the track
        (:class:`smc.interfaces.Recentred`, e.g.
        :class:`hand.tracking.adaptive_prior.SubjectAdaptivePrior`)."""
        recenter_parts([self.prior], particles)  # skips None: it has no recenter

    def log_likelihood(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """``sum_i w_i log p_i(z | states[n])``: ``(N, D) -> (N,)``."""
        return self.log_likelihood_projected(self.project(states), observation)

    def log_likelihood_projected(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """The same from already projected states."""
        total = np.zeros(batch.n)
        for lik, w in self.terms:
            if w:
                lik.register_points(batch)  # one occlusion pass for every term's points
        for lik, w in self.terms:
            if w:
                total += w * lik.log_likelihood_projected(batch, observation)
        if self.temperature != 1.0:
            total /= self.temperature
        if self.prior is not None:
            total += self._prior_values(batch, False)
        return total

    def _prior_values(self, batch: ProjectedStates, parts: bool) -> np.ndarray:
        states = batch.cache.get("states")
        if states is None:
            raise ValueError("the state prior needs the states: project them with project()")
        if parts:
            return self.prior.log_density_parts(states)
        return self.prior.log_density(states)

    def project(self, states: np.ndarray) -> ProjectedStates:
        """Project ``(N, D)`` states once (the states are kept for the state prior)."""
        batch = self.terms[0][0].project(states)
        batch.cache["states"] = np.asarray(states, dtype=float)
        return batch

    def link_groups(self) -> list[np.ndarray]:
        """The link-index groups of :meth:`log_likelihood_parts`."""
        if self.parts is None:
            from hand.tracking.partitions import branch_partitions

            space = self.state_space
            if space.kind != "joint":  # the links' branches do not depend on the space
                space = StateSpace.joint_space(space.joint_names, pose=space.pose)
            self.parts = [
                np.asarray(g, dtype=np.int64)
                for g in branch_partitions(self.terms[0][0].model, space).links
            ]
        return self.parts

    def log_likelihood_links(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """Per-link log likelihood ``(N, L)`` (tempered); occlusion from the full hypothesis."""
        batch = self.terms[0][0].project(states)
        per = np.zeros((batch.n, batch.projection.quads.shape[1]))
        for lik, w in self.terms:
            if w:
                lik.register_points(batch)
        for lik, w in self.terms:
            if w:
                per += w * lik.log_likelihood_links(batch, observation)
        if self.temperature != 1.0:
            per /= self.temperature
        return per

    def log_likelihood_parts(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """``(N, K)``: the log likelihood's share of each part (:meth:`link_groups`).

        Column ``j`` sums the terms of part ``j``'s links, each hypothesis projected and its
        occlusion resolved in full; links in no part are left out, so the columns sum to
        :meth:`log_likelihood` (up to float rounding) when the parts cover every link. The
        partitioned update uses the columns as importance functions and corrects by the full
        likelihood at the end, so they need not sum to it exactly.
        """
        per = self.log_likelihood_links(states, observation)
        out = np.stack([per[:, g].sum(axis=1) for g in self.link_groups()], axis=1)
        if self.prior is not None:
            extra = self.prior.log_density_parts(np.asarray(states, dtype=float))
            if extra.shape != out.shape:
                raise ValueError(
                    f"prior.log_density_parts gives {extra.shape[1]} parts, the likelihood "
                    f"{out.shape[1]}: build the prior with the same groups"
                )
            out += extra
        return out
