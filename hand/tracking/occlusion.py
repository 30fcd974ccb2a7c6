"""Occlusion geometry shared by the likelihood terms, for N projected hypotheses at once.

Every likelihood maps states through its :class:`~hand.tracking.state_space.StateSpace` to
joint angles and a global pose, projects them with the
:class:`~hand.model.kinematics.ArticulatedModel` and reasons about patches (convex quads).
Link ``l'`` *occludes* link ``l`` of the same hypothesis by the renderer's rule: ``l'`` is
nearer (larger depth), or as near and later in ``link_names``. Sample points lie on *lines*
of their link (the two laterals; the rows of a quadrature grid), point ``k`` of a line at
fraction ``(k + 0.5) / n`` of it; a point is *occluded* when that fraction lies strictly
inside the stretch of its line that falls inside an occluding patch (the line clipped to the
convex quad, Cyrus-Beck), and *visible* otherwise. Candidate pairs are pre-filtered by
bounding boxes and a separating-edge test, so the cost grows with the number of overlapping
patch pairs, and only occluded points are ever enumerated (compiled loops in
:mod:`hand.tracking._kernels`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hand.tracking import _kernels
from hand.tracking.state_space import StateSpace

__all__ = ["ProjectedStates", "occludes"]


def occludes(depth: np.ndarray, link: int, other: int) -> bool:
    """Whether link ``other`` occludes ``link`` of one hypothesis (the renderer's rule).

    Parameters
    ----------
    depth
        ``(L,)`` depths of the hypothesis' links (larger: nearer).
    link, other
        Link indices.

    Returns
    -------
    bool
        ``other`` is nearer, or as near and later in ``link_names``.

    Examples
    --------
    >>> occludes(np.array([0.0, 1.0]), 0, 1), occludes(np.array([1.0, 1.0]), 1, 0)
    (True, False)
    """
    return bool(depth[other] > depth[link] or (depth[other] == depth[link] and other > link))


@dataclass
class ProjectedStates:
    """Projected hypotheses plus lazily computed shared geometry.

    Point sets are organised in *lines*: each link carries ``n_lines`` segments ``a -> b``
    with ``n_per`` points at fractions ``(k + 0.5) / n_per`` along each (the laterals' sample
    points; the rows of a patch's quadrature grid). That structure lets the occlusion test
    clip, per occluding pair, each segment to the occluding patch once and mark the run of
    points inside, instead of testing every point.

    Attributes
    ----------
    projection
        The :class:`hand.model.kinematics.Projection` of the N states.
    cache
        Per-batch memo (contiguous geometry, occluding pairs), shared by terms.
    """

    projection: Any
    cache: dict = field(default_factory=dict)
    _point_sets: dict = field(default_factory=dict, repr=False)
    _occluded: dict = field(default_factory=dict, repr=False)

    def add_points(
        self, key: Any, x: np.ndarray, y: np.ndarray, a_weights: np.ndarray, b_weights: np.ndarray
    ) -> None:
        """Register a line-organised point set for :meth:`occluded`.

        Parameters
        ----------
        key
            Any hashable name.
        x, y
            ``(N, L, n_lines, n_per)`` point coordinates: point ``k`` of line ``j`` of a link
            lies at fraction ``(k + 0.5) / n_per`` of the segment ``a_j -> b_j``. Only their
            shape is used: occlusion follows from the corner weights and the fractions.
        a_weights, b_weights
            ``(n_lines, 4)``: the segment ends as weights of the link's quad corners,
            ``a_j = sum_c a_weights[j, c] corner_c`` (the same for every link).
        """
        self._add_lines(key, np.shape(x), a_weights, b_weights)

    def _add_lines(self, key: Any, shape: tuple, a_weights: np.ndarray, b_weights: np.ndarray):
        if key not in self._point_sets:
            self._point_sets[key] = (tuple(shape), _weights(a_weights), _weights(b_weights))

    def occluded(self, key: Any) -> np.ndarray:
        """Occlusion ``(N, L, n_lines, n_per)`` of the point set registered under ``key``.

        The first call handles every registered set not handled yet in one pass.
        """
        if key not in self._occluded:
            if key not in self._point_sets:
                raise KeyError(f"no point set registered under {key!r}")
            todo = [k for k in self._point_sets if k not in self._occluded]
            sets = [self._point_sets[k] for k in todo]
            for k, out in zip(todo, self._occlusion(sets), strict=True):
                self._occluded[k] = out
        return self._occluded[key]

    @property
    def n(self) -> int:
        """Number of hypotheses N."""
        return int(self.projection.quads.shape[0])

    def geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """``quads (N, L, 4, 2)`` and ``depth (N, L)`` as contiguous float64 (memoised)."""
        if "geometry" not in self.cache:
            self.cache["geometry"] = (
                np.ascontiguousarray(self.projection.quads, dtype=np.float64),
                np.ascontiguousarray(self.projection.depth, dtype=np.float64),
            )
        return self.cache["geometry"]

    def occluding_pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(n, l, l2)`` index arrays: link ``l2`` occludes ``l`` and their boxes meet.

        Occlusion follows the renderer (:func:`occludes`). Ordered by ``l``, then ``l2``,
        then ``n``.
        """
        if "pairs" not in self.cache:
            l, l2, n = np.nonzero(_kernels.occluding_pairs_kernel(*self.geometry()))
            self.cache["pairs"] = (n, l, l2)
        return self.cache["pairs"]

    def occluded_points(self, sets: Sequence[tuple[np.ndarray, ...]]) -> list[np.ndarray]:
        """Occlusion of line-organised point sets ``(x, y, a_weights, b_weights)``.

        Point ``k`` of line ``j`` is occluded when its fraction ``(k + 0.5) / n_per`` lies
        strictly inside the interval where the segment crosses an occluding patch (the
        segment clipped to the convex quad, Cyrus-Beck). The clipping works on the edge
        functions of the occluding quad evaluated at the 4 corners of the occluded one (the
        segment ends are corner combinations, and the edge functions are affine); a pair
        whose corners all lie outside one edge is rejected at once, and only pairs whose
        bounding boxes meet are clipped (one compiled loop over hypotheses and link pairs,
        :func:`hand.tracking._kernels.occlusion_kernel`).

        Returns
        -------
        list of ndarray
            One ``(N, L, n_lines, n_per)`` bool array per set (only ``x``'s shape is used).
        """
        return self._occlusion([(np.shape(x), _weights(a), _weights(b)) for x, _, a, b in sets])

    def _occlusion(self, sets: list[tuple[tuple, np.ndarray, np.ndarray]]) -> list[np.ndarray]:
        if not sets:
            return []
        quads, depth = self.geometry()
        n, n_links = quads.shape[:2]
        for shape, a_weights, _ in sets:
            if len(shape) != 4 or shape[:2] != (n, n_links) or shape[2] != a_weights.shape[0]:
                raise ValueError(
                    f"a point set of shape {shape} does not fit {n} hypotheses of {n_links} "
                    f"links with {a_weights.shape[0]} lines"
                )
        sizes = [int(np.prod(shape)) for shape, _, _ in sets]
        offset = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        line_set = np.concatenate([np.full(s[1].shape[0], i) for i, s in enumerate(sets)])
        line_row = np.concatenate([np.arange(s[1].shape[0]) for s in sets])
        a_weights = np.concatenate([s[1] for s in sets])
        b_weights = np.concatenate([s[2] for s in sets])
        flat = _kernels.occlusion_kernel(
            quads, depth, a_weights, b_weights, line_set.astype(np.int64),
            line_row.astype(np.int64), offset, np.array([s[0][2] for s in sets], dtype=np.int64),
            np.array([s[0][3] for s in sets], dtype=np.int64), *_line_form(a_weights, b_weights),
        )  # fmt: skip
        ends = zip(offset[:-1], offset[1:], sets, strict=True)
        return [flat[start:stop].reshape(s[0]) for start, stop, s in ends]


_LINE_FORMS: dict[bytes, tuple] = {}


def _line_form(a_weights: np.ndarray, b_weights: np.ndarray) -> tuple:
    """``(convex, sparse, corners, weights)`` of the occlusion kernel for line-end weights
    (memoised: the terms' lines are fixed)."""
    key = a_weights.tobytes() + b"|" + b_weights.tobytes()
    if key not in _LINE_FORMS:
        convex = bool(
            np.all(a_weights >= 0)
            and np.all(b_weights >= 0)
            and np.all(a_weights.sum(1) > 0)
            and np.all(b_weights.sum(1) > 0)
        )
        if len(_LINE_FORMS) > 256:
            _LINE_FORMS.clear()
        _LINE_FORMS[key] = (convex, *_sparse_ends(a_weights, b_weights))
    return _LINE_FORMS[key]


def _sparse_ends(
    a_weights: np.ndarray, b_weights: np.ndarray
) -> tuple[bool, np.ndarray, np.ndarray]:
    """Line ends as at most two (corner, weight) terms each, for the occlusion kernel."""
    corners = np.zeros((a_weights.shape[0], 4), dtype=np.int64)
    weights = np.zeros((a_weights.shape[0], 4))
    for j in range(a_weights.shape[0]):
        for side, w in enumerate((a_weights[j], b_weights[j])):
            nonzero = np.flatnonzero(w)
            if nonzero.size > 2:
                return False, corners, weights
            for t, c in enumerate(nonzero):
                corners[j, 2 * side + t], weights[j, 2 * side + t] = c, w[c]
            if nonzero.size == 1:
                corners[j, 2 * side + 1] = nonzero[0]  # weight 0: adds nothing
    return True, corners, weights


def _weights(w: np.ndarray) -> np.ndarray:
    w = np.ascontiguousarray(w, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 4:
        raise ValueError(f"line end weights must have shape (n_lines, 4), got {w.shape}")
    return w


class _ProjectedLikelihood(ABC):
    """Common plumbing of the likelihood terms: states -> joint angles and pose -> projection."""

    def __init__(self, model: Any, state_space: StateSpace, clip_joints: bool) -> None:
        if not isinstance(state_space, StateSpace):
            raise TypeError(f"state_space must be a StateSpace, got {type(state_space).__name__}")
        if not hasattr(model, "project") or not hasattr(model, "joint_names"):
            raise TypeError("model must be an ArticulatedModel (with project and joint_names)")
        if tuple(model.joint_names) != state_space.joint_names:
            raise ValueError(
                "state_space.joint_names must equal model.joint_names "
                f"({state_space.joint_names} vs {tuple(model.joint_names)})"
            )
        if state_space.pose == "none":
            raise ValueError("a likelihood needs a state space with a global pose")
        self.model = model
        self.state_space = state_space
        self.clip_joints = bool(clip_joints)

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.state_space.dim

    def project(self, states: np.ndarray) -> ProjectedStates:
        """Project ``(N, D)`` states once, for one or several likelihood terms."""
        theta, pose = self.state_space.to_render(states)
        return ProjectedStates(self.model.project(theta, pose, clip=self.clip_joints))

    def log_likelihood(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """``log p(z | states[n])`` for every hypothesis: ``(N, D) -> (N,)``."""
        return self.log_likelihood_projected(self.project(states), observation)

    @abstractmethod
    def log_likelihood_projected(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """The same from already projected states."""

    @abstractmethod
    def register_points(self, batch: ProjectedStates) -> None:
        """Register this term's point sets with ``batch`` (see ``ProjectedStates.occluded``)."""


def _image_field(observation: Any, name: str) -> np.ndarray:
    """The 2-D image ``observation.<name>`` (edges, silhouette), checked."""
    a = getattr(observation, name, None)
    if a is None:
        raise TypeError(f"observation must have a {name!r} field (an hand Observation)")
    a = np.asarray(a)
    if a.ndim != 2:
        raise ValueError(f"observation.{name} must be a 2-D (H, W) image, got shape {a.shape}")
    return a


def _observation_cache(observation: Any) -> dict:
    """``observation.cache`` where it is a dict (the per-frame memo), else a throw-away one."""
    cache = getattr(observation, "cache", None)
    return cache if isinstance(cache, dict) else {}
