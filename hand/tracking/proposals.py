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
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from scipy.special import logsumexp

from hand.motion.manifolds import nearest_manifold
from hand.tracking.state_space import StateSpace
from smc.gaussian import GaussianKernel, check_covariance, covariance_from_sigmas, sq_dist
from smc.logmath import log_add_exp
from smc.weighting import default_block_size, in_row_blocks

__all__ = ["ManifoldProposal", "RandomSearchProposal"]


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
    ) -> None:
        if not isinstance(state_space, StateSpace):
            raise TypeError(f"state_space must be a StateSpace, got {type(state_space).__name__}")
        self.state_space = state_space
        k, p = state_space.articulation_dim, state_space.pose_dim
        b = np.asarray(bases, dtype=float)
        if b.ndim != 2 or b.shape[1] != k or b.shape[0] < 2 or not np.all(np.isfinite(b)):
            raise ValueError(f"bases must be a finite (M >= 2, {k}) array, got shape {b.shape}")
        self.bases = b
        self.edges = self._check_edges(edges, b)
        if not (np.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be positive, got {sigma}")
        self.sigma = float(sigma)
        self.cov = check_covariance(cov, "cov (Sigma_1)", k)
        self.A = np.eye(k) if A is None else np.asarray(A, dtype=float)
        if self.A.shape != (k, k) or not np.all(np.isfinite(self.A)):
            raise ValueError(f"A must be a finite ({k}, {k}) matrix, got shape {self.A.shape}")
        if p and pose_cov is None:
            raise ValueError(f"pose_cov is required: the state space has a {p}-D pose")
        self.pose_cov = check_covariance(np.zeros((0, 0)) if p == 0 else pose_cov, "pose_cov", p)
        if not 0.0 <= defensive_fraction < 1.0:
            raise ValueError(f"defensive_fraction must be in [0, 1), got {defensive_fraction}")
        self.defensive_fraction = float(defensive_fraction)
        self.defensive_cov = check_covariance(
            self.cov if defensive_cov is None else defensive_cov, "defensive_cov", k
        )
        if not 0.0 <= basis_tolerance < 0.5:
            raise ValueError(f"basis_tolerance must be in [0, 0.5), got {basis_tolerance}")
        self.basis_tolerance = float(basis_tolerance)
        self._locate_memo: tuple | None = None  # see locate()
        self._precompute()

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.state_space.dim

    @staticmethod
    def _check_edges(edges: Iterable[tuple[int, int]], bases: np.ndarray) -> np.ndarray:
        try:
            e = np.asarray([tuple(map(int, ij)) for ij in edges], dtype=np.int64)
        except (TypeError, ValueError):
            raise ValueError("edges must be pairs of basis indices (i, j)") from None
        m = bases.shape[0]
        if e.ndim != 2 or e.shape[0] == 0 or e.shape[1] != 2:
            raise ValueError(f"edges must be a non-empty list of (i, j) pairs, got shape {e.shape}")
        if e.min() < 0 or e.max() >= m:
            raise ValueError(f"edge indices must be in [0, {m}), got {e.min()}..{e.max()}")
        if np.any(e[:, 0] == e[:, 1]):
            raise ValueError("edges must not be self-loops (i == j)")
        key = np.sort(e, axis=1)
        if len(np.unique(key, axis=0)) != len(key):
            raise ValueError("edges must not repeat (the graph is undirected)")
        if np.any(np.all(bases[e[:, 0]] == bases[e[:, 1]], axis=1)):
            raise ValueError("an edge joins two identical bases (zero-length manifold)")
        return e

    def _precompute(self) -> None:
        e, b = self.edges, self.bases
        self._pose = GaussianKernel(self.pose_cov)
        self._defensive = GaussianKernel(self.defensive_cov)
        self._g1 = GaussianKernel(self.cov)
        # Whitened drifted bases and directions: m_b = L^-1 A b, w_e = L^-1 A (b_i - b_j).
        self._wb = self._g1.whiten(b @ self.A.T)  # (M, k)
        self._ww = self._wb[e[:, 0]] - self._wb[e[:, 1]]  # (E, k)
        ww2 = (self._ww * self._ww).sum(1)
        s2 = self.sigma**2
        self._c = s2 / (1.0 + s2 * ww2)  # Sherman-Morrison factor per edge
        # log|Sigma_1 + sigma^2 A d d^T A^T| = log|Sigma_1| + log(1 + sigma^2 |w|^2).
        self._log_norm_e = self._g1.log_norm - 0.5 * np.log1p(s2 * ww2)  # (E,)
        # Incidence table: for each basis, the edges at it (padded with -1).
        m = b.shape[0]
        self._edge_index = np.full((m, m), -1, dtype=np.int64)  # row in edges of (i, j)
        self._edge_index[e[:, 0], e[:, 1]] = np.arange(e.shape[0])
        inc: list[list[int]] = [[] for _ in range(m)]
        for idx, (i, j) in enumerate(e):
            inc[i].append(idx)
            inc[j].append(idx)
        self.degree = np.array([len(x) for x in inc], dtype=np.int64)
        width = int(self.degree.max())
        self._inc = np.full((m, width), -1, dtype=np.int64)
        for i, lst in enumerate(inc):
            self._inc[i, : len(lst)] = lst
        self._parent_memo: tuple | None = None
        self._log_eps = np.log(self.defensive_fraction) if self.defensive_fraction else -np.inf
        self._log_1m_eps = np.log1p(-self.defensive_fraction)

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
        edge, s, at_basis
            ``(N,)`` each: nearest edge and its ``s``; ``at_basis`` is the basis index the
            parent sits at (it then switches among that basis's edges) or -1 (interior).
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
        i, j, s, _ = nearest_manifold(articulation, self.bases, self.edges)
        e = self._edge_index[i, j]
        tol = self.basis_tolerance
        at = np.full(e.shape, -1, dtype=np.int64)
        near_i = s >= 1.0 - tol
        near_j = s <= tol
        at[near_i] = self.edges[e[near_i], 0]
        at[near_j] = self.edges[e[near_j], 1]
        self._locate_memo = (key, (e.copy(), s.copy(), at.copy()))
        return e, s, at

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
        n, p = x.shape[0], self.state_space.pose_dim
        pose, art = x[:, :p], x[:, p:]
        # Fixed consumption of random numbers, whatever branch each particle takes.
        u_def = rng.random(n)
        u_edge = rng.random(n)
        ds = rng.standard_normal(n) * self.sigma
        z_man = rng.standard_normal(art.shape)
        z_def = rng.standard_normal(art.shape)
        z_pose = rng.standard_normal(pose.shape)

        e, s, at = self.locate(art)
        bi = self.bases[self.edges[e, 0]].copy()
        bj = self.bases[self.edges[e, 1]].copy()
        sw = at >= 0
        if np.any(sw):
            deg = self.degree[at[sw]]
            pick = self._inc[at[sw], np.minimum((u_edge[sw] * deg).astype(np.int64), deg - 1)]
            here = self.bases[at[sw]]
            ends = self.edges[pick]
            other = np.where((ends[:, 0] == at[sw])[:, None], self.bases[ends[:, 1]],
                             self.bases[ends[:, 0]])  # fmt: skip
            bi[sw], bj[sw] = here, other
            s = s.copy()
            s[sw] = 1.0
        s_new = s + ds
        x_tilde = bj + s_new[:, None] * (bi - bj)
        art_man = x_tilde @ self.A.T + z_man @ self._g1.chol.T
        art_def = art + z_def @ self._defensive.chol.T
        art_new = np.where((u_def < self.defensive_fraction)[:, None], art_def, art_man)
        pose_new = pose + z_pose @ self._pose.chol.T
        return np.concatenate([pose_new, art_new], axis=1)

    # ------------------------------------------------------------------ densities
    def _edge_terms(self, y: np.ndarray, mw: np.ndarray, edge: np.ndarray) -> np.ndarray:
        """``log N(X'; mu, Sigma_1 + sigma^2 A d d^T A^T)`` given whitened pieces.

        ``y`` (M, k) whitened children, ``mw`` (C, k) whitened candidate means, ``edge`` (C,)
        candidate edges -> (M, C).
        """
        w = self._ww[edge]  # (C, k)
        quad = sq_dist(y, mw)
        proj = y @ w.T - (mw * w).sum(1)  # (y - m).w
        quad -= self._c[edge] * proj * proj
        return self._log_norm_e[edge] - 0.5 * quad

    def _manifold_pairwise(
        self, y: np.ndarray, e: np.ndarray, s: np.ndarray, at: np.ndarray
    ) -> np.ndarray:
        """Pairwise manifold-component log density ``(M, N)``."""
        out = np.empty((y.shape[0], e.shape[0]))
        inner = at < 0
        if np.any(inner):
            ei = e[inner]
            mw = self._wb[self.edges[ei, 1]] + s[inner, None] * self._ww[ei]
            out[:, inner] = self._edge_terms(y, mw, ei)
        if np.any(~inner):
            used, inverse = np.unique(at[~inner], return_inverse=True)
            out[:, ~inner] = self._basis_mixture(y, used)[:, inverse]
        return out

    def _basis_mixture(self, y: np.ndarray, used: np.ndarray) -> np.ndarray:
        """``(M, len(used))``: equal-weight mixture over the edges at each used basis."""
        inc = self._inc[used]  # (B, width)
        valid = inc >= 0
        flat_b = np.repeat(used, inc.shape[1])[valid.ravel()]
        flat_e = inc[valid]
        vals = self._edge_terms(y, self._wb[flat_b], flat_e)  # (M, C)
        full = np.full((y.shape[0],) + inc.shape, -np.inf)
        full[:, valid] = vals
        return logsumexp(full, axis=2) - np.log(self.degree[used])

    def _mix(self, pose_term: np.ndarray, man: np.ndarray, dfn: np.ndarray) -> np.ndarray:
        if self.defensive_fraction == 0.0:
            return pose_term + man
        return pose_term + log_add_exp(self._log_1m_eps + man, self._log_eps + dfn)

    def _parent_side(self, par: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per-parent precomputations (manifold location, whitened pose and articulation).

        A filter evaluates the pairwise density in blocks of children against the same
        parents; the last parents' results are memoised, keyed by a copy of the parents
        (an O(N D) comparison against the O(N E) location it saves).
        """
        cached = self._parent_memo
        if cached is not None and cached[0].shape == par.shape and np.array_equal(cached[0], par):
            return cached[1]
        p = self.state_space.pose_dim
        e, s, at = self.locate(par[:, p:])
        out = (e, s, at, self._pose.whiten(par[:, :p]), self._defensive.whiten(par[:, p:]))
        self._parent_memo = (par.copy(), out)
        return out

    def log_density(
        self, new: np.ndarray, parents: np.ndarray, observation: Any = None, prior: Any = None
    ) -> np.ndarray:
        """Pairwise ``log q(new[m] | parents[n])``: ``(M, D), (N, D) -> (M, N)``."""
        d, p = self.state_space.dim, self.state_space.pose_dim
        new = _check_states(new, d, "new")
        par = _check_states(parents, d, "parents")
        e, s, at, pose_w, def_w = self._parent_side(par)

        def block(nb: np.ndarray) -> np.ndarray:
            pose_term = self._pose.log_norm - 0.5 * sq_dist(self._pose.whiten(nb[:, :p]), pose_w)
            dfn = 0.0
            if self.defensive_fraction:
                dfn = self._defensive.log_norm - 0.5 * sq_dist(
                    self._defensive.whiten(nb[:, p:]), def_w
                )
            man = self._manifold_pairwise(self._g1.whiten(nb[:, p:]), e, s, at)
            return self._mix(pose_term, man, dfn)

        return in_row_blocks(
            lambda rows: block(new[rows]), new.shape[0], default_block_size(par.shape[0])
        )

    def log_density_paired(
        self, new: np.ndarray, parents: np.ndarray, observation: Any = None, prior: Any = None
    ) -> np.ndarray:
        """Paired ``log q(new[i] | parents[i])``: ``-> (N,)``."""
        d, p = self.state_space.dim, self.state_space.pose_dim
        new = _check_states(new, d, "new")
        par = _check_states(parents, d, "parents")
        if new.shape[0] != par.shape[0]:
            raise ValueError(f"new and parents must have the same rows: {new.shape}, {par.shape}")
        pose_term = self._pose.log_density_paired(new[:, :p], par[:, :p])
        dfn = self._defensive.log_density_paired(new[:, p:], par[:, p:])
        e, s, at = self.locate(par[:, p:])
        y = self._g1.whiten(new[:, p:])
        man = np.empty(new.shape[0])
        inner = at < 0
        if np.any(inner):
            ei = e[inner]
            mw = self._wb[self.edges[ei, 1]] + s[inner, None] * self._ww[ei]
            man[inner] = self._edge_terms_paired(y[inner], mw, ei)
        if np.any(~inner):
            b = at[~inner]
            inc = self._inc[b]  # (n, width)
            valid = inc >= 0
            rows = np.repeat(np.arange(b.shape[0]), inc.shape[1])[valid.ravel()]
            vals = self._edge_terms_paired(y[~inner][rows], self._wb[b[rows]], inc[valid])
            full = np.full(inc.shape, -np.inf)
            full[valid] = vals
            man[~inner] = logsumexp(full, axis=1) - np.log(self.degree[b])
        return self._mix(pose_term, man, dfn)

    def _edge_terms_paired(self, y: np.ndarray, mw: np.ndarray, edge: np.ndarray) -> np.ndarray:
        r = y - mw
        proj = (r * self._ww[edge]).sum(1)
        quad = (r * r).sum(1) - self._c[edge] * proj * proj
        return self._log_norm_e[edge] - 0.5 * quad


class RandomSearchProposal:
    """The paper's first baseline: hypotheses from a fixed Gaussian around the last estimate.

    ``q(x') = N(x'; c, Sigma)`` with ``c`` the previous estimate. The centre is the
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
        self._g = GaussianKernel(self.cov)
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
        sp = state_space
        art = sp.joint_covariance_to_articulation(np.eye(sp.n_joints) * float(joint_sigma) ** 2)
        cov = np.zeros((sp.dim, sp.dim))
        cov[sp.pose_dim :, sp.pose_dim :] = art
        if sp.pose_dim:
            if pose_sigma is None:
                raise ValueError(f"pose_sigma is required: the pose has {sp.pose_dim} dims")
            cov[: sp.pose_dim, : sp.pose_dim] = covariance_from_sigmas(
                pose_sigma, "pose_sigma", sp.pose_dim
            )
        return cls(sp, cov)

    def set_center(self, center: np.ndarray | None) -> None:
        """Fix the centre for the next proposals (``None``: use the parents' mean)."""
        if center is None:
            self.center = None
            return
        c = np.asarray(center, dtype=float).reshape(-1)
        if c.shape != (self.state_space.dim,) or not np.all(np.isfinite(c)):
            raise ValueError(f"center must be a finite ({self.state_space.dim},) vector")
        self.center = c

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
        par = _check_states(parents, self.state_space.dim, "parents")
        c = self._centre_for(par)
        self._used_center = c
        return self._g.sample(np.broadcast_to(c, par.shape), rng)

    def _density_centre(self, parents: np.ndarray) -> np.ndarray:
        return self._used_center if self._used_center is not None else self._centre_for(parents)

    def log_density(
        self, new: np.ndarray, parents: np.ndarray, observation: Any = None, prior: Any = None
    ) -> np.ndarray:
        """Pairwise ``(M, N)``; every column is the same (``q`` ignores the parent index)."""
        d = self.state_space.dim
        new = _check_states(new, d, "new")
        par = _check_states(parents, d, "parents")
        col = self._g.log_density_paired(new, np.broadcast_to(self._density_centre(par), new.shape))
        return np.repeat(col[:, None], par.shape[0], axis=1)

    def log_density_paired(
        self, new: np.ndarray, parents: np.ndarray, observation: Any = None, prior: Any = None
    ) -> np.ndarray:
        """Paired ``(N,)`` log density of each hypothesis."""
        d = self.state_space.dim
        new = _check_states(new, d, "new")
        par = _check_states(parents, d, "parents")
        centre = np.broadcast_to(self._density_centre(par), new.shape)
        return self._g.log_density_paired(new, centre)
