"""Hypothesis generators: the paper's manifold proposal and its random-search baseline.

Manifold proposal, the exact sampling procedure (one child per parent ``x = [pose | X]``)
-----------------------------------------------------------------------------------------
1. Pose: ``pose' ~ N(pose, Sigma_pose)``, always.
2. With probability ``eps`` (``defensive_fraction``) the articulation is a plain random walk,
   ``X' ~ N(X, Sigma_d)``.
3. Otherwise the parent's articulation is projected onto its nearest manifold (segment
   ``L_ij = {s b_i + (1 - s) b_j}``; ``t = (X - b_i).(b_j - b_i) / |b_j - b_i|^2`` clipped to
   [0, 1], ``s = 1 - t``; smallest distance over all graph edges, ties to the first edge).

   - If the projection lies within ``basis_tolerance`` (in units of ``s``) of an end,
     the parent is *at that basis* ``b``: one of the ``deg(b)`` graph edges ``(b, m)`` at
     ``b`` is drawn with equal probability and the walk starts at ``b`` on it (``s = 1``).
     A parent whose point left the segment at the previous step (``s'`` outside [0, 1])
     projects, clipped, onto an end and so switches here: this is how "``s'`` leaves [0, 1]"
     triggers a switch.
   - Otherwise the walk stays on the nearest edge with the projected ``s``.

   Then ``s' ~ N(s, sigma^2)`` (never clipped: the point may run on along the line beyond
   the segment), ``X~ = s' b_i + (1 - s') b_j``, ``X' ~ N(A X~, Sigma_1)``.

Because the manifold choice depends on the parent alone, the density of ``X'`` is an explicit
mixture. Marginalising ``s'`` (a linear-Gaussian integral) gives, per candidate edge,
``N(A (s b_i + (1 - s) b_j), Sigma_1 + sigma^2 A d d^T A^T)``, ``d = b_i - b_j``; at a basis
this is the equal-weight mixture over its edges (all with mean ``A b``). Hence

``q(x' | x) = N(pose'; pose, Sigma_pose) * [(1 - eps) q_manifold(X' | X) + eps N(X'; X, Sigma_d)]``.

It is *not* the paper's joint density of ``(s', X')``, which is not a density over ``X'``.
The rank-one covariances are handled by Sherman-Morrison in whitened coordinates, so the
pairwise ``(M, N)`` density costs a few matrix products.

Steps along the manifold from the parent (``anchor="parent"``)
---------------------------------------------------------------
The paper's walk snaps every child onto its manifold: for a hand that lies off the learned
manifolds (the test subjects' median frame is 9.5 degrees RMS from the nearest) the children
land where the dynamics ``p(x' | x)`` find them improbable, and the importance weights
discard them. With ``anchor="parent"`` the child keeps the parent's
offset from the manifold and moves *parallel* to it:
``X~ = X + (s' - s) (b_i - b_j)``, ``X' ~ N(A X~, Sigma_1)``, so the manifold (its
direction of natural motion between two basis configurations) shapes the step but does not
confine the state. Marginalising ``s'`` as above, each candidate edge gives
``N(A X, Sigma_1 + sigma^2 A d d^T A^T)``; at a basis, the equal-weight mixture over its
edges. The edge choice and the defensive mixture are as above.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from scipy.special import logsumexp

from hand.motion.manifolds import nearest_manifold
from hand.tracking.priors import checked_drift_and_pose_cov
from hand.tracking.state_space import StateSpace
from smc.gaussian import GaussianKernel, check_covariance, covariance_from_sigmas, sq_dist
from smc.logmath import log_add_exp
from smc.weighting import default_block_size, in_row_blocks

__all__ = ["ANCHORS", "ManifoldProposal", "RandomSearchProposal"]

#: Where the manifold walk starts: on the manifold (the paper's) or at the parent.
ANCHORS = ("manifold", "parent")


def _check_states(x: np.ndarray, dim: int, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != dim:
        raise ValueError(f"{name} must be (N, {dim}), got shape {x.shape}")
    return x


class ManifoldProposal:
    """The paper's manifold hypothesis generator with its exact marginal density.

    Implements :class:`smc.Proposal` on states of ``state_space``; the articulation lives in
    the same coordinates as ``bases`` (configuration space, or joint space with bases mapped
    to joint angles). See the module docstring for the sampling procedure and its density.

    Parameters
    ----------
    state_space
        Tracker state layout.
    bases
        ``(M, k)`` basis configurations, ``k = state_space.articulation_dim``.
    edges
        Manifold graph edges ``(i, j)`` (undirected, no self-loops, no duplicates).
    sigma
        Standard deviation of ``s' ~ N(s, sigma^2)`` (units of segment length).
    cov
        ``Sigma_1``: ``(k, k)`` articulation diffusion after the drift ``A``.
    A
        ``(k, k)`` drift (default identity).
    pose_cov
        ``(p, p)`` pose diffusion; required when the state space has a pose.
    defensive_fraction
        Probability ``eps`` in [0, 1) of a plain random-walk child.
    defensive_cov
        ``Sigma_d`` of the random walk (default ``cov``).
    basis_tolerance
        A parent whose projection is within this ``s``-distance of a segment end is at that
        basis and switches manifold (default 0.05).
    anchor
        ``"manifold"`` (the paper's walk, on the manifold) or ``"parent"`` (steps parallel to
        the nearest manifold from the parent itself; see the module docstring).

    Examples
    --------
    >>> space = StateSpace.joint_space(("x", "y"), pose="none")
    >>> bases = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> q = ManifoldProposal(space, bases, [(0, 1), (1, 2)], sigma=0.1, cov=0.01 * np.eye(2))
    >>> kids = q.propose(np.array([[0.5, 0.1]]), None, np.random.default_rng(0), None)
    >>> q.log_density(kids, np.array([[0.5, 0.1], [0.0, 1.0]]), None, None).shape
    (1, 2)
    """

    def __init__(
        self,
        state_space: StateSpace,
        bases: np.ndarray,
        edges: Iterable[tuple[int, int]],
        sigma: float,
        cov: np.ndarray,
        A: np.ndarray | None = None,
        pose_cov: np.ndarray | None = None,
        defensive_fraction: float = 0.05,
        defensive_cov: np.ndarray | None = None,
        basis_tolerance: float = 0.05,
        anchor: str = "manifold",
    ) -> None:
        if not isinstance(state_space, StateSpace):
            raise TypeError(f"state_space must be a StateSpace, got {type(state_space).__name__}")
        self.state_space = state_space
        art_dim = state_space.articulation_dim
        bases = np.asarray(bases, dtype=float)
        if (bases.ndim != 2 or bases.shape[1] != art_dim or bases.shape[0] < 2
                or not np.all(np.isfinite(bases))):  # fmt: skip
            raise ValueError(
                f"bases must be a finite (M >= 2, {art_dim}) array, got shape {bases.shape}"
            )
        self.bases = bases
        self.edges = self._check_edges(edges, bases)
        if not (np.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be positive, got {sigma}")
        self.sigma = float(sigma)
        self.cov = check_covariance(cov, "cov (Sigma_1)", art_dim)
        #: ``(k, k)`` drift of the articulation (the paper's ``A``; keyword ``A``).
        self.drift, self.pose_cov = checked_drift_and_pose_cov(state_space, A, pose_cov)
        if not 0.0 <= defensive_fraction < 1.0:
            raise ValueError(f"defensive_fraction must be in [0, 1), got {defensive_fraction}")
        self.defensive_fraction = float(defensive_fraction)
        self.defensive_cov = check_covariance(
            self.cov if defensive_cov is None else defensive_cov, "defensive_cov", art_dim
        )
        if not 0.0 <= basis_tolerance < 0.5:
            raise ValueError(f"basis_tolerance must be in [0, 0.5), got {basis_tolerance}")
        self.basis_tolerance = float(basis_tolerance)
        if anchor not in ANCHORS:
            raise ValueError(f"anchor must be one of {ANCHORS}, got {anchor!r}")
        self.anchor = anchor
        self._locate_memo: tuple | None = None  # see locate()
        self._precompute()

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.state_space.dim

    @staticmethod
    def _check_edges(edges: Iterable[tuple[int, int]], bases: np.ndarray) -> np.ndarray:
        try:
            pairs = np.asarray([tuple(map(int, ij)) for ij in edges], dtype=np.int64)
        except (TypeError, ValueError):
            raise ValueError("edges must be pairs of basis indices (i, j)") from None
        n_bases = bases.shape[0]
        if pairs.ndim != 2 or pairs.shape[0] == 0 or pairs.shape[1] != 2:
            raise ValueError(
                f"edges must be a non-empty list of (i, j) pairs, got shape {pairs.shape}"
            )
        if pairs.min() < 0 or pairs.max() >= n_bases:
            raise ValueError(
                f"edge indices must be in [0, {n_bases}), got {pairs.min()}..{pairs.max()}"
            )
        if np.any(pairs[:, 0] == pairs[:, 1]):
            raise ValueError("edges must not be self-loops (i == j)")
        key = np.sort(pairs, axis=1)
        if len(np.unique(key, axis=0)) != len(key):
            raise ValueError("edges must not repeat (the graph is undirected)")
        if np.any(np.all(bases[pairs[:, 0]] == bases[pairs[:, 1]], axis=1)):
            raise ValueError("an edge joins two identical bases (zero-length manifold)")
        return pairs

    def _precompute(self) -> None:
        edges, bases = self.edges, self.bases
        self._pose = GaussianKernel(self.pose_cov)
        self._defensive = GaussianKernel(self.defensive_cov)
        self._manifold_noise = GaussianKernel(self.cov)  # Sigma_1
        # Whitened drifted bases and edge directions: L^-1 A b and L^-1 A (b_i - b_j).
        self._white_bases = self._manifold_noise.whiten(bases @ self.drift.T)  # (M, k)
        self._white_dirs = self._white_bases[edges[:, 0]] - self._white_bases[edges[:, 1]]
        dir_sq_norms = (self._white_dirs * self._white_dirs).sum(1)  # (E,)
        sigma_sq = self.sigma**2
        # Sherman-Morrison factor per edge, for the rank-one covariance term
        self._rank_one_factor = sigma_sq / (1.0 + sigma_sq * dir_sq_norms)
        # log|Sigma_1 + sigma^2 A d d^T A^T| = log|Sigma_1| + log(1 + sigma^2 |w|^2), per edge
        log_norm = self._manifold_noise.log_norm
        self._edge_log_norm = log_norm - 0.5 * np.log1p(sigma_sq * dir_sq_norms)
        # Incidence table: for each basis, the edges at it (padded with -1).
        n_bases = bases.shape[0]
        self._edge_index = np.full((n_bases, n_bases), -1, dtype=np.int64)  # row of (i, j)
        self._edge_index[edges[:, 0], edges[:, 1]] = np.arange(edges.shape[0])
        incident: list[list[int]] = [[] for _ in range(n_bases)]
        for edge, (i, j) in enumerate(edges):
            incident[i].append(edge)
            incident[j].append(edge)
        self.degree = np.array([len(at) for at in incident], dtype=np.int64)
        width = int(self.degree.max())
        self._edges_at = np.full((n_bases, width), -1, dtype=np.int64)
        for i, at in enumerate(incident):
            self._edges_at[i, : len(at)] = at
        self._parent_memo: tuple | None = None
        fraction = self.defensive_fraction
        self._log_defensive = np.log(fraction) if fraction else -np.inf
        self._log_manifold = np.log1p(-fraction)

    @classmethod
    def from_model(
        cls,
        model: Any,
        state_space: StateSpace,
        sigma: float,
        cov: np.ndarray,
        **kwargs: Any,
    ) -> ManifoldProposal:
        """Build from a :class:`hand.NaturalMotionModel` (its ``bases`` and ``graph`` edges).

        In a configuration state space the bases are used as they are (the state space must
        have the model's dimension); in a joint-angle state space they are mapped to joint
        angles with ``model.to_joint_angles`` and the manifolds live in joint space.
        Other keyword arguments go to the constructor.
        """
        for attr in ("bases", "graph", "to_joint_angles"):
            if not hasattr(model, attr):
                raise TypeError(f"model must have a {attr!r} attribute (a NaturalMotionModel)")
        bases = np.asarray(model.bases, dtype=float)
        if state_space.kind == "joint":
            bases = np.asarray(model.to_joint_angles(bases), dtype=float)
        return cls(state_space, bases, list(model.graph.edges()), sigma, cov, **kwargs)

    # ------------------------------------------------------------------ candidates
    def locate(self, articulation: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where each parent's manifold walk starts.

        Returns
        -------
        edge, position, at_basis
            ``(N,)`` each: nearest edge and the position ``s`` on it; ``at_basis`` is the
            basis index the parent sits at (it then switches among that basis's edges) or -1
            (interior).
        """
        # one-entry memo: a filter step locates the same parents in propose and again in
        # log_density_paired; keyed by the exact bytes (signed zeros, NaNs), shape and dtype
        key = (
            articulation.shape,
            articulation.dtype.str,
            np.ascontiguousarray(articulation).tobytes(),
        )
        memo = self._locate_memo
        if memo is not None and memo[0] == key:
            return tuple(v.copy() for v in memo[1])
        first, second, position, _ = nearest_manifold(articulation, self.bases, self.edges)
        edge = self._edge_index[first, second]
        tol = self.basis_tolerance
        at_basis = np.full(edge.shape, -1, dtype=np.int64)
        near_first = position >= 1.0 - tol
        near_second = position <= tol
        at_basis[near_first] = self.edges[edge[near_first], 0]
        at_basis[near_second] = self.edges[edge[near_second], 1]
        self._locate_memo = (key, (edge.copy(), position.copy(), at_basis.copy()))
        return edge, position, at_basis

    # ------------------------------------------------------------------ sampling
    def propose(
        self,
        parents: np.ndarray,
        observation: Any,
        rng: np.random.Generator,
        prior: Any = None,
    ) -> np.ndarray:
        """Draw one child per parent: ``(N, D) -> (N, D)`` (``observation``/``prior`` unused)."""
        x = _check_states(parents, self.state_space.dim, "parents")
        n, pose_dim = x.shape[0], self.state_space.pose_dim
        pose, art = x[:, :pose_dim], x[:, pose_dim:]
        # Fixed consumption of random numbers, whatever branch each particle takes.
        defensive_draw = rng.random(n)
        edge_draw = rng.random(n)
        position_steps = rng.standard_normal(n) * self.sigma
        manifold_noise = rng.standard_normal(art.shape)
        defensive_noise = rng.standard_normal(art.shape)
        pose_noise = rng.standard_normal(pose.shape)

        edge, position, at_basis = self.locate(art)
        first = self.bases[self.edges[edge, 0]].copy()  # the end at position 1
        second = self.bases[self.edges[edge, 1]].copy()  # the end at position 0
        switching = at_basis >= 0
        if np.any(switching):
            here_index = at_basis[switching]
            degree = self.degree[here_index]
            choice = np.minimum((edge_draw[switching] * degree).astype(np.int64), degree - 1)
            picked = self._edges_at[here_index, choice]
            here = self.bases[here_index]
            ends = self.edges[picked]
            other = np.where((ends[:, 0] == here_index)[:, None], self.bases[ends[:, 1]],
                             self.bases[ends[:, 0]])  # fmt: skip
            first[switching], second[switching] = here, other
            position = position.copy()
            position[switching] = 1.0
        if self.anchor == "parent":
            on_line = art + position_steps[:, None] * (first - second)
        else:
            on_line = second + (position + position_steps)[:, None] * (first - second)
        art_manifold = on_line @ self.drift.T + manifold_noise @ self._manifold_noise.chol.T
        art_defensive = art + defensive_noise @ self._defensive.chol.T
        defensive = (defensive_draw < self.defensive_fraction)[:, None]
        art_new = np.where(defensive, art_defensive, art_manifold)
        pose_new = pose + pose_noise @ self._pose.chol.T
        return np.concatenate([pose_new, art_new], axis=1)

    # ------------------------------------------------------------------ densities
    def _edge_terms(
        self, white_new: np.ndarray, white_means: np.ndarray, edge: np.ndarray
    ) -> np.ndarray:
        """``log N(X'; mu, Sigma_1 + sigma^2 A d d^T A^T)`` given whitened pieces.

        ``white_new`` (M, k) whitened children, ``white_means`` (C, k) whitened candidate
        means, ``edge`` (C,) candidate edges -> (M, C).
        """
        directions = self._white_dirs[edge]  # (C, k)
        quad = sq_dist(white_new, white_means)
        along = white_new @ directions.T - (white_means * directions).sum(1)  # (y - m).w
        quad -= self._rank_one_factor[edge] * along * along
        return self._edge_log_norm[edge] - 0.5 * quad

    def _centres(
        self, articulation: np.ndarray, edge: np.ndarray, position: np.ndarray,
        at_basis: np.ndarray,
    ) -> np.ndarray:  # fmt: skip
        """Whitened centre ``L^-1 A (.)`` of each parent's manifold component, ``(N, k)``.

        On the manifold: ``s b_i + (1 - s) b_j`` inside an edge, the basis at one; with
        ``anchor="parent"``, the parent's own articulation ``X``.
        """
        if self.anchor == "parent":
            return self._manifold_noise.whiten(articulation @ self.drift.T)
        out = self._white_bases[self.edges[edge, 1]] + position[:, None] * self._white_dirs[edge]
        at = at_basis >= 0
        out[at] = self._white_bases[at_basis[at]]
        return out

    def _manifold_pairwise(
        self, white_new: np.ndarray, edge: np.ndarray, at_basis: np.ndarray, centres: np.ndarray
    ) -> np.ndarray:
        """Pairwise manifold-component log density ``(M, N)``."""
        out = np.empty((white_new.shape[0], edge.shape[0]))
        inner = at_basis < 0
        if np.any(inner):
            out[:, inner] = self._edge_terms(white_new, centres[inner], edge[inner])
        if np.any(~inner):
            if self.anchor == "manifold":  # parents at one basis share it: a column per basis
                used, first, inverse = np.unique(
                    at_basis[~inner], return_index=True, return_inverse=True
                )
                mix = self._basis_mixture(white_new, centres[~inner][first], used)
                out[:, ~inner] = mix[:, inverse]
            else:
                out[:, ~inner] = self._basis_mixture(white_new, centres[~inner], at_basis[~inner])
        return out

    def _basis_mixture(
        self, white_new: np.ndarray, white_means: np.ndarray, basis: np.ndarray
    ) -> np.ndarray:
        """``(M, B)``: equal-weight mixture over the edges at each ``basis``, all centred on
        its row of ``white_means`` (the basis itself, or the parent with ``anchor="parent"``)."""
        edges_at = self._edges_at[basis]  # (B, width)
        valid = edges_at >= 0
        flat_row = np.repeat(np.arange(basis.shape[0]), edges_at.shape[1])[valid.ravel()]
        flat_edge = edges_at[valid]
        vals = self._edge_terms(white_new, white_means[flat_row], flat_edge)  # (M, C)
        full = np.full((white_new.shape[0],) + edges_at.shape, -np.inf)
        full[:, valid] = vals
        return logsumexp(full, axis=2) - np.log(self.degree[basis])

    def _mix(
        self, pose_term: np.ndarray, manifold_term: np.ndarray, defensive_term: np.ndarray
    ) -> np.ndarray:
        if self.defensive_fraction == 0.0:
            return pose_term + manifold_term
        return pose_term + log_add_exp(
            self._log_manifold + manifold_term, self._log_defensive + defensive_term
        )

    def _parent_side(self, parents: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per-parent precomputations (manifold location, whitened pose and articulation).

        A filter evaluates the pairwise density in blocks of children against the same
        parents; the last parents' results are memoised, keyed by a copy of the parents
        (an O(N D) comparison against the O(N E) location it saves).
        """
        cached = self._parent_memo
        if (cached is not None and cached[0].shape == parents.shape
                and np.array_equal(cached[0], parents)):  # fmt: skip
            return cached[1]
        pose_dim = self.state_space.pose_dim
        art = parents[:, pose_dim:]
        edge, position, at_basis = self.locate(art)
        out = (
            edge,
            at_basis,
            self._centres(art, edge, position, at_basis),
            self._pose.whiten(parents[:, :pose_dim]),
            self._defensive.whiten(art),
        )
        self._parent_memo = (parents.copy(), out)
        return out

    def log_density(
        self, new: np.ndarray, parents: np.ndarray, observation: Any = None, prior: Any = None
    ) -> np.ndarray:
        """Pairwise ``log q(new[m] | parents[n])``: ``(M, D), (N, D) -> (M, N)``."""
        dim, pose_dim = self.state_space.dim, self.state_space.pose_dim
        new = _check_states(new, dim, "new")
        parents = _check_states(parents, dim, "parents")
        edge, at_basis, centres, white_pose, white_walk = self._parent_side(parents)

        def block(new_rows: np.ndarray) -> np.ndarray:
            pose_term = self._pose.log_norm - 0.5 * sq_dist(
                self._pose.whiten(new_rows[:, :pose_dim]), white_pose
            )
            defensive_term = 0.0
            if self.defensive_fraction:
                defensive_term = self._defensive.log_norm - 0.5 * sq_dist(
                    self._defensive.whiten(new_rows[:, pose_dim:]), white_walk
                )
            white_new = self._manifold_noise.whiten(new_rows[:, pose_dim:])
            manifold_term = self._manifold_pairwise(white_new, edge, at_basis, centres)
            return self._mix(pose_term, manifold_term, defensive_term)

        return in_row_blocks(
            lambda rows: block(new[rows]), new.shape[0], default_block_size(parents.shape[0])
        )

    def log_density_paired(
        self, new: np.ndarray, parents: np.ndarray, observation: Any = None, prior: Any = None
    ) -> np.ndarray:
        """Paired ``log q(new[i] | parents[i])``: ``-> (N,)``."""
        dim, pose_dim = self.state_space.dim, self.state_space.pose_dim
        new = _check_states(new, dim, "new")
        parents = _check_states(parents, dim, "parents")
        if new.shape[0] != parents.shape[0]:
            raise ValueError(
                f"new and parents must have the same rows: {new.shape}, {parents.shape}"
            )
        pose_term = self._pose.log_density_paired(new[:, :pose_dim], parents[:, :pose_dim])
        defensive_term = self._defensive.log_density_paired(
            new[:, pose_dim:], parents[:, pose_dim:]
        )
        art = parents[:, pose_dim:]
        edge, position, at_basis = self.locate(art)
        centres = self._centres(art, edge, position, at_basis)
        white_new = self._manifold_noise.whiten(new[:, pose_dim:])
        manifold_term = np.empty(new.shape[0])
        inner = at_basis < 0
        if np.any(inner):
            manifold_term[inner] = self._edge_terms_paired(
                white_new[inner], centres[inner], edge[inner]
            )
        if np.any(~inner):
            basis = at_basis[~inner]
            edges_at = self._edges_at[basis]  # (n, width)
            valid = edges_at >= 0
            rows = np.repeat(np.arange(basis.shape[0]), edges_at.shape[1])[valid.ravel()]
            vals = self._edge_terms_paired(
                white_new[~inner][rows], centres[~inner][rows], edges_at[valid]
            )
            full = np.full(edges_at.shape, -np.inf)
            full[valid] = vals
            manifold_term[~inner] = logsumexp(full, axis=1) - np.log(self.degree[basis])
        return self._mix(pose_term, manifold_term, defensive_term)

    def _edge_terms_paired(
        self, white_new: np.ndarray, white_means: np.ndarray, edge: np.ndarray
    ) -> np.ndarray:
        residual = white_new - white_means
        along = (residual * self._white_dirs[edge]).sum(1)
        quad = (residual * residual).sum(1) - self._rank_one_factor[edge] * along * along
        return self._edge_log_norm[edge] - 0.5 * quad


class RandomSearchProposal:
    """The paper's first baseline: hypotheses from a fixed Gaussian around the last estimate.

    ``q(x') = N(x'; c, Sigma)`` with the centre ``c`` the previous estimate. The centre is the
    explicitly set :attr:`center` when there is one (:meth:`recenter`, which
    :meth:`smc.ParticleFilter.run` calls before every frame with the previous weighted set:
    :class:`smc.interfaces.Recentred`; or :meth:`set_center`); otherwise it is the mean of the
    ``parents`` handed to :meth:`propose` (with resampling at every step those are drawn by
    weight, so their mean estimates the weighted mean). The centre used by the last
    :meth:`propose` is kept, and the densities refer to it, so ``q`` is the same for every
    parent: a population-level proposal, for which both weighting schemes are exact.

    Parameters
    ----------
    state_space
        Tracker state layout.
    cov
        ``(D, D)`` covariance of the whole state (pose and articulation).

    Examples
    --------
    >>> space = StateSpace.joint_space(("a",), pose="none")
    >>> q = RandomSearchProposal(space, np.eye(1))
    >>> q.propose(np.zeros((4, 1)), None, np.random.default_rng(1), None).shape
    (4, 1)
    """

    def __init__(self, state_space: StateSpace, cov: np.ndarray) -> None:
        if not isinstance(state_space, StateSpace):
            raise TypeError(f"state_space must be a StateSpace, got {type(state_space).__name__}")
        self.state_space = state_space
        self.cov = check_covariance(cov, "cov", state_space.dim)
        self._kernel = GaussianKernel(self.cov)
        self.center: np.ndarray | None = None
        self._used_center: np.ndarray | None = None

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.state_space.dim

    @classmethod
    def from_joint_sigma(
        cls,
        state_space: StateSpace,
        joint_sigma: float = 5.0,
        pose_sigma: float | np.ndarray | None = None,
    ) -> RandomSearchProposal:
        """The paper's setting: ``joint_sigma`` degrees per joint (5 by default).

        In a configuration space the isotropic joint covariance is pushed into it,
        ``P^T (joint_sigma^2 I) P`` (see :meth:`StateSpace.joint_covariance_to_articulation`).
        """
        space = state_space
        joint_cov = np.eye(space.n_joints) * float(joint_sigma) ** 2
        art = space.joint_covariance_to_articulation(joint_cov)
        cov = np.zeros((space.dim, space.dim))
        cov[space.pose_dim :, space.pose_dim :] = art
        if space.pose_dim:
            if pose_sigma is None:
                raise ValueError(f"pose_sigma is required: the pose has {space.pose_dim} dims")
            cov[: space.pose_dim, : space.pose_dim] = covariance_from_sigmas(
                pose_sigma, "pose_sigma", space.pose_dim
            )
        return cls(space, cov)

    def set_center(self, center: np.ndarray | None) -> None:
        """Fix the centre for the next proposals (``None``: use the parents' mean)."""
        if center is None:
            self.center = None
            return
        centre = np.asarray(center, dtype=float).reshape(-1)
        if centre.shape != (self.state_space.dim,) or not np.all(np.isfinite(centre)):
            raise ValueError(f"center must be a finite ({self.state_space.dim},) vector")
        self.center = centre

    def recenter(self, particles: Any) -> None:
        """Centre the next proposals on the weighted mean of ``particles`` (a ParticleSet).

        ``None`` (before the first frame) clears the centre. The optional
        :class:`smc.interfaces.Recentred` interface: :meth:`smc.ParticleFilter.run` calls it.
        """
        self.set_center(None if particles is None else particles.mean)

    def _centre_for(self, parents: np.ndarray) -> np.ndarray:
        return self.center if self.center is not None else parents.mean(axis=0)

    def propose(
        self,
        parents: np.ndarray,
        observation: Any,
        rng: np.random.Generator,
        prior: Any = None,
    ) -> np.ndarray:
        """Draw ``N`` hypotheses around the centre: ``(N, D) -> (N, D)``."""
        parents = _check_states(parents, self.state_space.dim, "parents")
        centre = self._centre_for(parents)
        self._used_center = centre
        return self._kernel.sample(np.broadcast_to(centre, parents.shape), rng)

    def _density_centre(self, parents: np.ndarray) -> np.ndarray:
        return self._used_center if self._used_center is not None else self._centre_for(parents)

    def log_density(
        self, new: np.ndarray, parents: np.ndarray, observation: Any = None, prior: Any = None
    ) -> np.ndarray:
        """Pairwise ``(M, N)``; every column is the same (``q`` ignores the parent index)."""
        dim = self.state_space.dim
        new = _check_states(new, dim, "new")
        parents = _check_states(parents, dim, "parents")
        centre = np.broadcast_to(self._density_centre(parents), new.shape)
        column = self._kernel.log_density_paired(new, centre)
        return np.repeat(column[:, None], parents.shape[0], axis=1)

    def log_density_paired(
        self, new: np.ndarray, parents: np.ndarray, observation: Any = None, prior: Any = None
    ) -> np.ndarray:
        """Paired ``(N,)`` log density of each hypothesis."""
        dim = self.state_space.dim
        new = _check_states(new, dim, "new")
        parents = _check_states(parents, dim, "parents")
        centre = np.broadcast_to(self._density_centre(parents), new.shape)
        return self._kernel.log_density_paired(new, centre)
