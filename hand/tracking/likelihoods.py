"""Edge and silhouette likelihoods of projected cardboard models, for N hypotheses at once.

Shared geometry
---------------
Every likelihood maps states through its :class:`~hand.tracking.state_space.StateSpace` to
joint angles and a global pose, projects them with the
:class:`~hand.model.kinematics.ArticulatedModel`, and
reasons about patches (convex quads). Link ``l'`` *owns* pixels over link ``l`` of the same
hypothesis by the renderer's rule: ``l'`` is nearer (larger depth), or as near and later in
``link_names``. Sample points lie on *lines* of their link (the two laterals; the rows of a
quadrature grid), point ``k`` of a line at fraction ``(k + 0.5) / n`` of it; a point is
*covered* when that fraction lies strictly inside the stretch of its line that falls inside
an owning patch (the line clipped to the convex quad, Cyrus-Beck). Candidate pairs are
pre-filtered by bounding boxes and a separating-edge test, so the cost grows with the
number of overlapping patch pairs, and only covered points are ever enumerated.

Edge term (:class:`EdgeLikelihood`)
-----------------------------------
``K`` sample points on each lateral (quad edges 0-3 and 1-2) at fractions ``(k + 0.5) / K``;
a point falls in pixel ``(floor(x + 0.5), floor(y + 0.5))``. The lateral's normal direction
is quantised to ``n_orient`` orientations (mod 180 degrees; the window is symmetric). Along
orientation ``theta_o`` the search line is the digital line through the pixel, one pixel per
step along the dominant axis (:func:`line_taps`); a pixel at offset ``(dx, dy)`` lies at
``z = dx cos(theta_o) + dy sin(theta_o)`` along the normal and is searched when ``|z| <=
window``.

With clutter a Poisson process of ``lambda`` edge pixels per step along the normal and the
boundary's own edge detected with probability ``P_d`` at ``z ~ N(0, sigma_e^2)``, the
likelihood *ratio* of the edges on the line against clutter alone is ``(1 - P_d) + (P_d /
lambda) sum_m N(z_m; 0, sigma_e^2)``. With ``C = P_d / ((1 - P_d) sqrt(2 pi) sigma_e
lambda)`` (``form="ratio"``, the default)::

    log p_k = log(1 - P_d) + log(1 + C * sum_m exp(-z_m^2 / (2 sigma_e^2)))

the sum running over the edge pixels ``m`` on the point's search line.

The paper (after Isard & Blake, whose ``q = 1 - P_d`` is the probability of *not*
detecting the edge) writes ``p_k = 1 + sum_m exp(.) / (sqrt(2 pi) sigma_e q lambda)``:
the same ratio divided by the per-point constant ``q`` (and ``1 - q ~ 1``). Dropping that
constant is harmless only when every hypothesis counts the same number of points; with
occlusion the count varies, and the paper's form then adds ``-log q > 0`` for every
visible point, so in clutter a hypothesis that shows more lateral length wins whether or
not its edges are there. The ratio form gives a visible point without an edge
``log(1 - P_d) < 0`` and its expectation under clutter alone is ``<= 0`` (Jensen), so
hypotheses with different numbers of visible points are compared fairly. ``form="paper"``
keeps ``log p_k = log(1 + sum_m exp(.) / (sqrt(2 pi) sigma_e (1 - P_d) lambda))``.

``clutter="auto"`` estimates ``lambda`` from each observation as its fraction of edge
pixels (the expected number of edge pixels per tap of a search line), floored at
``1e-4``; a number fixes it. Covered points, points outside the image and points of
laterals shorter than ``min_length`` pixels contribute ``log 1 = 0`` (no information).

A point's ``log p_k`` depends only on its pixel and orientation, and the hypotheses of one
frame share most of them (3000 hypotheses around a hand: ~670,000 counted points, ~25,000
distinct pixel-orientations), so it is computed once per frame and pixel-orientation, on
first use, by summing along the search line, and memoised in per-thread scratch space that
the next frame re-uses (``observation.cache`` keeps only a token naming the frame).
:meth:`EdgeLikelihood.response` still builds the full ``(n_orient, H, W)`` array on request.

Implementation
--------------
The geometry (projection, coverage) and both terms run in compiled loops over hypotheses
(:mod:`hand.tracking._kernels`, numba), one implementation each; every ``*_reference`` method
here is a plain per-hypothesis Python loop sharing only the definitions with them, and the two
agree to 1e-9 (tested; in practice to ~1e-12).

Silhouette term (:class:`SilhouetteLikelihood`)
-----------------------------------------------
The model's area ``A_M`` is the area of the union of its patches inside the image, by
quadrature: a ``grid = (n_u, n_v)`` midpoint grid in each patch's bilinear parameters,
each point weighted by its area element, counted only where no other patch covers it (every
point of the union is counted once, by the patch that owns it) and it lies in the image.
A patch's own area is exact (its area element is bilinear); overlaps are resolved at the
grid's resolution, a few per cent of ``A_M`` with the default grid.
``mode="area"`` is the paper's ``log p_a = -(A_I - A_M)^2 / (2 sigma_a^2)`` with ``A_I`` the
observed silhouette's pixel count; ``mode="overlap"`` uses the symmetric difference
``D = A_M + A_I - 2 A_{M and I}`` (the silhouette at each counted point read from the
silhouette smoothed by ``blur`` pixels): ``log p = -D^2 / (2 sigma_a^2)``.
``mode="pixels"`` (the default) scores the same ``D`` linearly, ``log p = -c D`` with ``c =
pixel_cost``: the model of every pixel's foreground label being wrong independently with
probability ``eps`` gives ``log p = const - D log((1 - eps) / eps)``; neighbouring labels are
strongly correlated, so ``c = log((1 - eps) / eps) / A_c`` counts blocks of ``A_c`` pixels
as independent (the default ``c = 0.05``: e.g. ``eps = 0.1`` and ``A_c = 44`` px, a block
about a finger wide). Unlike the area terms it says *where* the model should be: a finger
moved off the silhouette costs ``2 c`` per pixel it uncovers, whatever the total area.

:class:`CombinedLikelihood` sums weighted terms in log space and projects only once.
"""

from __future__ import annotations

import math
import numbers
import threading
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter

from hand.tracking import _kernels
from hand.tracking.state_space import StateSpace
from smc.updates.base import check_partitions_in_range, validate_partitions

__all__ = [
    "ProjectedStates",
    "EdgeLikelihood",
    "SilhouetteLikelihood",
    "CombinedLikelihood",
    "line_taps",
]

_LATERALS = ((0, 3), (1, 2))  # quad corner pairs (start, end) of the two laterals
_NO_IMAGE = np.zeros((0, 0))  # "no silhouette to read" for hand.tracking._kernels.silhouette_kernel


# ---------------------------------------------------------------------------------- geometry
def line_taps(angle: float, window: float, sigma: float) -> tuple[np.ndarray, ...]:
    """Pixel offsets of the digital search line along ``angle`` and their Gaussian weights.

    One pixel per step along the dominant axis: for ``|cos| >= |sin|`` the offsets are
    ``(i, floor(i tan + 0.5))``, else ``(floor(i cot + 0.5), i)``; kept where the signed
    distance along the normal ``z = dx cos + dy sin`` satisfies ``|z| <= window``.

    Returns
    -------
    dx, dy, weight
        ``(T,)`` int offsets and ``exp(-z^2 / (2 sigma^2))``.
    """
    c, s = math.cos(angle), math.sin(angle)
    reach = int(math.ceil(window * math.sqrt(2.0))) + 1
    dx, dy, w = [], [], []
    for i in range(-reach, reach + 1):
        if abs(c) >= abs(s):
            ox, oy = i, math.floor(i * s / c + 0.5)
        else:
            ox, oy = math.floor(i * c / s + 0.5), i
        z = ox * c + oy * s
        if abs(z) <= window:
            dx.append(ox)
            dy.append(oy)
            w.append(math.exp(-(z * z) / (2.0 * sigma * sigma)))
    return np.array(dx, dtype=np.int64), np.array(dy, dtype=np.int64), np.array(w)


def _clip_interval_scalar(
    quad: np.ndarray, cover: np.ndarray, a_w: np.ndarray, b_w: np.ndarray
) -> tuple[float, float, bool]:
    """Per-line version of the clipping in :meth:`ProjectedStates.covered` (same arithmetic).

    ``quad`` (4, 2) is the covered patch, ``cover`` (4, 2) the covering one, ``a_w, b_w``
    (4,) the segment ends as corner weights. Returns ``(lo, hi, empty)``: the fractions of
    the segment strictly inside ``cover`` form the open interval ``(lo, hi)``.
    """
    xs = [float(v) for v in cover[:, 0]]
    ys = [float(v) for v in cover[:, 1]]
    area2 = 0.0
    for c in range(4):
        area2 += xs[c] * ys[(c + 1) % 4] - xs[(c + 1) % 4] * ys[c]
    sign = float(np.sign(area2))
    lo, hi, empty = 0.0, 1.0, False
    for e in range(4):
        ex, ey = xs[(e + 1) % 4] - xs[e], ys[(e + 1) % 4] - ys[e]
        la, lb, lc = -ey * sign, ex * sign, (ey * xs[e] - ex * ys[e]) * sign
        k = [la * float(quad[c, 0]) + lb * float(quad[c, 1]) + lc for c in range(4)]
        ca = cb = None
        for c in range(4):
            if a_w[c] != 0:
                t = k[c] if a_w[c] == 1 else float(a_w[c]) * k[c]
                ca = t if ca is None else ca + t
            if b_w[c] != 0:
                t = k[c] if b_w[c] == 1 else float(b_w[c]) * k[c]
                cb = t if cb is None else cb + t
        slope = cb - ca
        if slope > 0:
            lo = max(lo, -ca / slope)
        elif slope < 0:
            hi = min(hi, -ca / slope)
        elif ca <= 0:
            empty = True
    return lo, hi, empty


def _owns(depth: np.ndarray, l: int, l2: int) -> bool:
    return bool(depth[l2] > depth[l] or (depth[l2] == depth[l] and l2 > l))


def _covering_intervals(
    a_w: np.ndarray, b_w: np.ndarray, quads: np.ndarray, depth: np.ndarray, l: int
) -> list[tuple[float, float]]:
    """Reference helper: clipped intervals of one line of link ``l`` in every patch that
    owns pixels over ``l`` (one hypothesis, plain loops)."""
    out = []
    for l2 in range(quads.shape[0]):
        if l2 != l and _owns(depth, l, l2):
            lo, hi, empty = _clip_interval_scalar(quads[l], quads[l2], a_w, b_w)
            if not empty:
                out.append((lo, hi))
    return out


def _ranges(intervals: list[tuple[float, float]], n: int) -> list[tuple[int, int]]:
    """Reference helper: point index ranges ``k_lo..k_hi`` inside each open interval."""
    out = []
    for lo, hi in intervals:
        k_lo = max(math.floor(lo * n - 0.5) + 1.0, 0.0)
        k_hi = min(math.ceil(hi * n - 0.5) - 1.0, n - 1.0)
        out.append((int(k_lo), int(k_hi)))
    return out


@dataclass
class ProjectedStates:
    """Projected hypotheses plus lazily computed shared geometry.

    Point sets are organised in *lines*: each link carries ``n_lines`` segments ``a -> b``
    with ``n_per`` points at fractions ``(k + 0.5) / n_per`` along each (the laterals' sample
    points; the rows of a patch's quadrature grid). That structure lets the coverage test
    clip, per covering pair, each segment to the covering patch once and mark the run of
    points inside, instead of testing every point.

    Attributes
    ----------
    projection
        The :class:`hand.model.kinematics.Projection` of the N states.
    cache
        Per-batch memo (contiguous geometry, covering pairs), shared by terms.
    """

    projection: Any
    cache: dict = field(default_factory=dict)
    _points: dict = field(default_factory=dict, repr=False)
    _hidden: dict = field(default_factory=dict, repr=False)

    def add_points(
        self, key: Any, x: np.ndarray, y: np.ndarray, a_weights: np.ndarray, b_weights: np.ndarray
    ) -> None:
        """Register a line-organised point set for :meth:`hidden`.

        Parameters
        ----------
        key
            Any hashable name.
        x, y
            ``(N, L, n_lines, n_per)`` point coordinates: point ``k`` of line ``j`` of a link
            lies at fraction ``(k + 0.5) / n_per`` of the segment ``a_j -> b_j``. Only their
            shape is used: coverage follows from the corner weights and the fractions.
        a_weights, b_weights
            ``(n_lines, 4)``: the segment ends as weights of the link's quad corners,
            ``a_j = sum_c a_weights[j, c] corner_c`` (the same for every link).
        """
        self._add_lines(key, np.shape(x), a_weights, b_weights)

    def _add_lines(self, key: Any, shape: tuple, a_weights: np.ndarray, b_weights: np.ndarray):
        if key not in self._points:
            self._points[key] = (tuple(shape), _weights(a_weights), _weights(b_weights))

    def hidden(self, key: Any) -> np.ndarray:
        """Coverage ``(N, L, n_lines, n_per)`` of the point set registered under ``key``.

        The first call handles every registered set not handled yet in one pass.
        """
        if key not in self._hidden:
            if key not in self._points:
                raise KeyError(f"no point set registered under {key!r}")
            todo = [k for k in self._points if k not in self._hidden]
            for k, out in zip(todo, self._covered([self._points[k] for k in todo]), strict=True):
                self._hidden[k] = out
        return self._hidden[key]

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

    def covering_pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(n, l, l2)`` index arrays: link ``l2`` owns pixels over ``l`` and their boxes meet.

        Ownership follows the renderer: nearer (larger depth), or as near and later. Ordered
        by ``l``, then ``l2``, then ``n``.
        """
        if "pairs" not in self.cache:
            l, l2, n = np.nonzero(_kernels.covering_pairs_kernel(*self.geometry()))
            self.cache["pairs"] = (n, l, l2)
        return self.cache["pairs"]

    def covered(self, sets: Sequence[tuple[np.ndarray, ...]]) -> list[np.ndarray]:
        """Coverage of line-organised point sets ``(x, y, a_weights, b_weights)``.

        Point ``k`` of line ``j`` is covered when its fraction ``(k + 0.5) / n_per`` lies
        strictly inside the interval where the segment crosses a covering patch (the segment
        clipped to the convex quad, Cyrus-Beck). The clipping works on the edge functions of
        the covering quad evaluated at the 4 corners of the covered one (the segment ends are
        corner combinations, and the edge functions are affine); a pair whose corners all lie
        outside one edge is rejected at once, and only pairs whose bounding boxes meet are
        clipped (one compiled loop over hypotheses and link pairs, ``hand.tracking._kernels``).

        Returns
        -------
        list of ndarray
            One ``(N, L, n_lines, n_per)`` bool array per set (only ``x``'s shape is used).
        """
        return self._covered([(np.shape(x), _weights(a), _weights(b)) for x, _, a, b in sets])

    def _covered(self, sets: list[tuple[tuple, np.ndarray, np.ndarray]]) -> list[np.ndarray]:
        if not sets:
            return []
        quads, depth = self.geometry()
        n, n_links = quads.shape[:2]
        for shape, aw, _ in sets:
            if len(shape) != 4 or shape[:2] != (n, n_links) or shape[2] != aw.shape[0]:
                raise ValueError(
                    f"a point set of shape {shape} does not fit {n} hypotheses of {n_links} "
                    f"links with {aw.shape[0]} lines"
                )
        sizes = [int(np.prod(shape)) for shape, _, _ in sets]
        offset = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        line_set = np.concatenate([np.full(s[1].shape[0], i) for i, s in enumerate(sets)])
        line_row = np.concatenate([np.arange(s[1].shape[0]) for s in sets])
        aw = np.concatenate([s[1] for s in sets])
        bw = np.concatenate([s[2] for s in sets])
        flat = _kernels.covered_kernel(
            quads, depth, aw, bw, line_set.astype(np.int64), line_row.astype(np.int64), offset,
            np.array([s[0][2] for s in sets], dtype=np.int64),
            np.array([s[0][3] for s in sets], dtype=np.int64), *_line_form(aw, bw),
        )  # fmt: skip
        ends = zip(offset[:-1], offset[1:], sets, strict=True)
        return [flat[a:b].reshape(s[0]) for a, b, s in ends]


_LINE_FORMS: dict[bytes, tuple] = {}


def _line_form(aw: np.ndarray, bw: np.ndarray) -> tuple:
    """``(convex, sparse, corners, weights)`` of the coverage kernel for line-end weights
    (memoised: the terms' lines are fixed)."""
    key = aw.tobytes() + b"|" + bw.tobytes()
    if key not in _LINE_FORMS:
        convex = bool(
            np.all(aw >= 0) and np.all(bw >= 0) and np.all(aw.sum(1) > 0) and np.all(bw.sum(1) > 0)
        )
        if len(_LINE_FORMS) > 256:
            _LINE_FORMS.clear()
        _LINE_FORMS[key] = (convex, *_sparse_ends(aw, bw))
    return _LINE_FORMS[key]


def _sparse_ends(aw: np.ndarray, bw: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray]:
    """Line ends as at most two (corner, weight) terms each, for the coverage kernel."""
    idx = np.zeros((aw.shape[0], 4), dtype=np.int64)
    wts = np.zeros((aw.shape[0], 4))
    for j in range(aw.shape[0]):
        for side, w in enumerate((aw[j], bw[j])):
            nz = np.flatnonzero(w)
            if nz.size > 2:
                return False, idx, wts
            for t, c in enumerate(nz):
                idx[j, 2 * side + t], wts[j, 2 * side + t] = c, w[c]
            if nz.size == 1:
                idx[j, 2 * side + 1] = nz[0]  # weight 0: adds nothing
    return True, idx, wts


def _weights(w: np.ndarray) -> np.ndarray:
    w = np.ascontiguousarray(w, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 4:
        raise ValueError(f"line end weights must have shape (n_lines, 4), got {w.shape}")
    return w


class _ProjectedLikelihood(ABC):
    """Common plumbing: states -> joint angles and pose -> projection."""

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
        """Register this term's point sets with ``batch`` (see ``ProjectedStates.hidden``)."""

    def _projection_reference(self, states: np.ndarray) -> Any:
        theta, pose = self.state_space.to_render(states)
        return self.model.project(theta, pose, clip=self.clip_joints)


def _image_field(observation: Any, name: str) -> np.ndarray:
    a = getattr(observation, name, None)
    if a is None:
        raise TypeError(f"observation must have a {name!r} field (an hand Observation)")
    a = np.asarray(a)
    if a.ndim != 2:
        raise ValueError(f"observation.{name} must be a 2-D (H, W) image, got shape {a.shape}")
    return a


def _blur(mask: np.ndarray, sigma: float) -> np.ndarray:
    """``gaussian_filter(mask.astype(float), sigma, mode="constant")`` bit for bit, filtering
    only the bounding box of the mask grown by the kernel's radius: outside it the result is
    exactly 0, and inside it every tap reads the same values (zeros beyond the box)."""
    out = np.zeros(mask.shape)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return out
    r = int(4.0 * sigma + 0.5)  # scipy's radius for its default truncate=4.0
    y0, y1 = max(rows[0] - r, 0), min(rows[-1] + r + 1, mask.shape[0])
    x0, x1 = max(cols[0] - r, 0), min(cols[-1] + r + 1, mask.shape[1])
    crop = mask[y0:y1, x0:x1].astype(float)
    out[y0:y1, x0:x1] = gaussian_filter(crop, sigma, mode="constant")
    return out


def _obs_cache(observation: Any) -> dict:
    cache = getattr(observation, "cache", None)
    return cache if isinstance(cache, dict) else {}


# ---------------------------------------------------------------------------------- edges
class EdgeLikelihood(_ProjectedLikelihood):
    """The paper's edge term with occlusion, for all hypotheses at once.

    Implements :class:`smc.Likelihood`. See the module docstring for the exact definition.

    Parameters
    ----------
    model
        The :class:`hand.ArticulatedModel`.
    state_space
        How states map to (joint angles, pose).
    n_samples
        ``K``: sample points per lateral.
    window
        Half-length (pixels) of the edge search along the normal.
    sigma_e
        Edge localisation noise (pixels).
    detection
        ``P_d``: probability that the boundary's own edge is detected, in (0, 1).
    clutter
        ``lambda``: clutter edge density (edge pixels per step along the normal), or
        ``"auto"``: each observation's fraction of edge pixels.
    form
        ``"ratio"``: the likelihood ratio against clutter alone (with the per-point
        ``log(1 - P_d)``); ``"paper"``: the paper's form without it (see the module notes).
    n_orient
        Number of normal orientations in [0, 180) degrees.
    min_length
        Laterals shorter than this (pixels) are not sampled.
    links
        Names of the links whose laterals are sampled (default: all).
    clip_joints
        Clip joint angles to the model's limits before projecting.
    """

    def __init__(
        self,
        model: Any,
        state_space: StateSpace,
        *,
        n_samples: int = 8,
        window: float = 6.0,
        sigma_e: float = 2.0,
        detection: float = 0.9,
        clutter: float | str = "auto",
        form: str = "ratio",
        n_orient: int = 16,
        min_length: float = 1.0,
        links: Sequence[str] | None = None,
        clip_joints: bool = False,
    ) -> None:
        super().__init__(model, state_space, clip_joints)
        if int(n_samples) < 1:
            raise ValueError(f"n_samples must be >= 1, got {n_samples}")
        if int(n_orient) < 1:
            raise ValueError(f"n_orient must be >= 1, got {n_orient}")
        if isinstance(clutter, str):
            if clutter != "auto":
                raise ValueError(f"clutter must be a positive number or 'auto', got {clutter!r}")
        elif not (math.isfinite(clutter) and clutter > 0):
            raise ValueError(f"clutter must be a positive number or 'auto', got {clutter}")
        for name, v in (("window", window), ("sigma_e", sigma_e)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v}")
        if not 0 < detection < 1:
            raise ValueError(f"detection must be in (0, 1), got {detection}")
        if form not in ("ratio", "paper"):
            raise ValueError(f"form must be 'ratio' or 'paper', got {form!r}")
        if not min_length >= 0:
            raise ValueError(f"min_length must be >= 0, got {min_length}")
        self.n_samples = int(n_samples)
        self.window = float(window)
        self.sigma_e = float(sigma_e)
        self.detection = float(detection)
        self.clutter = clutter if isinstance(clutter, str) else float(clutter)
        self.form = form
        self.n_orient = int(n_orient)
        self.min_length = float(min_length)
        names = tuple(model.link_names)
        if links is None:
            self.links = np.arange(len(names))
        else:
            unknown = [n for n in links if n not in names]
            if unknown:
                raise KeyError(f"unknown links {unknown}; the model's links: {names}")
            self.links = np.array(sorted(names.index(n) for n in links), dtype=np.int64)
        # log p_k = offset + log1p(gain(lambda) * response)
        q = 1.0 - self.detection  # probability that the boundary's edge is missed
        if form == "ratio":
            self._gain_times_lambda = self.detection / (q * math.sqrt(2.0 * math.pi) * self.sigma_e)
            self.offset = math.log(q)
        else:
            self._gain_times_lambda = 1.0 / (q * math.sqrt(2.0 * math.pi) * self.sigma_e)
            self.offset = 0.0
        self._fractions = (np.arange(self.n_samples) + 0.5) / self.n_samples
        eye = np.eye(4)
        self._line_a = eye[[a for a, _ in _LATERALS]]
        self._line_b = eye[[b for _, b in _LATERALS]]
        self._taps = [
            line_taps(o * math.pi / self.n_orient, self.window, self.sigma_e)
            for o in range(self.n_orient)
        ]
        self._tap_total = sum(dx.size for dx, _, _ in self._taps)
        self._tap_max = max(dx.size for dx, _, _ in self._taps)
        # the taps as padded (n_orient, T) arrays for the kernels, tap_n[o] of them each
        t_max = self._tap_max
        dx_a = np.zeros((self.n_orient, t_max), dtype=np.int64)
        dy_a = np.zeros((self.n_orient, t_max), dtype=np.int64)
        wt_a = np.zeros((self.n_orient, t_max))
        for o, (dx, dy, wt) in enumerate(self._taps):
            dx_a[o, : dx.size], dy_a[o, : dx.size], wt_a[o, : dx.size] = dx, dy, wt
        n_taps = np.array([dx.size for dx, _, _ in self._taps], dtype=np.int64)
        self._tap_arrays = (dx_a, dy_a, wt_a, n_taps)
        self._tap_offset: dict[int, np.ndarray] = {}
        self._kernel_lateral_args = (
            np.array([a for a, _ in _LATERALS], dtype=np.int64),
            np.array([b for _, b in _LATERALS], dtype=np.int64),
            np.ascontiguousarray(self._fractions),
            math.pi / self.n_orient,
            self.n_orient,
            self.min_length,
        )
        self._scratch = threading.local()  # the lazily filled log-response table

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        del state["_scratch"]  # per-thread scratch space: not copied or pickled
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._scratch = threading.local()

    def clutter_density(self, observation: Any) -> float:
        """``lambda``: the fixed clutter density, or (``"auto"``) the observation's fraction
        of edge pixels, floored at ``1e-4`` (memoised in ``observation.cache``)."""
        if not isinstance(self.clutter, str):
            return self.clutter
        cache = _obs_cache(observation)
        key = "EdgeLikelihood.edge_density"
        if key not in cache:
            edges = _image_field(observation, "edges")
            cache[key] = max(float(np.count_nonzero(edges)) / edges.size, 1e-4)
        return cache[key]

    def gain(self, observation: Any) -> float:
        """``C`` of the module docstring for ``observation``: ``log p_k = offset +
        log(1 + C * response)`` at a visible point."""
        return self._gain_times_lambda / self.clutter_density(observation)

    @property
    def _cache_key(self) -> tuple:
        return ("EdgeLikelihood.response", self.window, self.sigma_e, self.n_orient)

    def response(self, observation: Any) -> np.ndarray:
        """``(n_orient, H, W)``: for a point in each pixel, ``sum_m exp(-z_m^2 / 2 sigma_e^2)``.

        The Gaussian-weighted count of edge pixels on the point's search line; ``log p_k =
        log(1 + gain * response)``. Memoised in ``observation.cache`` (``8 n_orient H W``
        bytes: 9.8 MB at 320x240). Built by scattering every edge pixel's contribution along
        each orientation's taps (a compiled loop), so the cost grows with the number of edge
        pixels, not the image size.
        """
        cache = _obs_cache(observation)
        key = self._cache_key
        if key in cache:
            return cache[key]
        edges = _image_field(observation, "edges").astype(bool)
        h, w = edges.shape
        ey, ex = np.nonzero(edges)
        dx, dy, wt, n_taps = self._tap_arrays
        out = _kernels.response_table_kernel(ey, ex, h, w, dx, dy, wt, n_taps)
        cache[key] = out
        return out

    def _padded_edges(self, observation: Any) -> tuple[np.ndarray, int, int]:
        """The edge map as uint8, zero-padded by the taps' reach (memoised), the pad and the
        number of edge pixels."""
        cache = _obs_cache(observation)
        key = ("EdgeLikelihood.padded", self.window)
        if key not in cache:
            edges = np.asarray(_image_field(observation, "edges"), dtype=bool)
            pad = int(math.ceil(self.window * math.sqrt(2.0))) + 1
            e = np.zeros((edges.shape[0] + 2 * pad, edges.shape[1] + 2 * pad), dtype=np.uint8)
            e[pad:-pad, pad:-pad] = edges
            cache[key] = (e, pad, int(np.count_nonzero(edges)))
        return cache[key]

    def _tap_offsets(self, width: int) -> np.ndarray:
        """``(n_orient, T)`` flat offsets of the taps in an image ``width`` pixels wide."""
        if width not in self._tap_offset:
            dx, dy, _, _ = self._tap_arrays
            self._tap_offset[width] = np.ascontiguousarray(dy * width + dx)
        return self._tap_offset[width]

    def _log_table(self, observation: Any, gain: float) -> tuple[np.ndarray, np.ndarray, int]:
        """``log(1 + gain * response)`` of every pixel and orientation of ``observation``,
        filled in lazily by :func:`hand.tracking._kernels.edge_kernel`: entry ``i`` is computed when
        ``stamp[i] == generation``.

        The arrays are scratch space of this likelihood (one pair per thread), re-used from
        frame to frame: a new frame (told by a token kept in ``observation.cache``) or gain
        takes the next generation, which invalidates every entry at no cost (the stamps are
        cleared once every 65535 generations). So a cached observation keeps no table, and a
        frame's first hypotheses do not pay for fresh memory pages.
        """
        token = _obs_cache(observation).setdefault("EdgeLikelihood.frame", object())
        h, w = _image_field(observation, "edges").shape
        shape = (self.n_orient, h, w)
        state = getattr(self._scratch, "state", None)
        if state is None or state[2].shape != shape:
            state = self._scratch.state = [
                None,
                None,
                np.empty(shape),
                np.zeros(shape, np.uint16),
                0,
            ]
        if state[0] is not token or state[1] != gain:
            state[0], state[1] = token, gain
            state[4] += 1
            if state[4] > np.iinfo(np.uint16).max:
                state[3].fill(0)
                state[4] = 1
        return state[2], state[3], state[4]

    def response_at(
        self,
        observation: Any,
        o: np.ndarray,
        py: np.ndarray,
        px: np.ndarray,
        valid: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`response` at query pixels ``(o, py, px)`` (in-image), shape of ``o``.

        Reads the memoised full array when there is one, else sums along the queried lines
        directly. Where ``valid`` is given and False the result is 0.
        """
        o, py, px = np.broadcast_arrays(*(np.asarray(v, dtype=np.int64) for v in (o, py, px)))
        sel = np.ones(o.shape, bool) if valid is None else np.asarray(valid, bool)
        out = np.zeros(o.shape)
        cache = _obs_cache(observation)
        if self._cache_key in cache:
            out[sel] = cache[self._cache_key][o[sel], py[sel], px[sel]]
        elif sel.any():
            e, pad, _ = self._padded_edges(observation)
            _, _, wt, n_taps = self._tap_arrays
            out[sel] = _kernels.response_direct_kernel(
                e, pad, self._tap_offsets(e.shape[1]), wt, n_taps, o[sel], py[sel], px[sel]
            )
        return out

    @property
    def line_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """The laterals as corner weights ``(2, 4)`` of their start and end (see
        :meth:`ProjectedStates.add_points`)."""
        return self._line_a, self._line_b

    def sample_points(self, quads: np.ndarray) -> tuple[np.ndarray, ...]:
        """Sample points, orientation index and usable flag of the laterals.

        ``quads (N, L, 4, 2)`` -> ``x, y`` of the points ``(N, L, 2, K)`` (lateral 0-3 then
        1-2, ``(1 - f) start + f end``), orientation index ``(N, L, 2)``, ``long_enough
        (N, L, 2)``.
        """
        quads = np.ascontiguousarray(quads, dtype=np.float64)
        return _kernels.edge_points_kernel(quads, *self._kernel_lateral_args)

    def register_points(self, batch: ProjectedStates) -> None:
        """Register this term's sample points with ``batch`` (see ``ProjectedStates.hidden``)."""
        n, l = batch.projection.quads.shape[:2]
        batch._add_lines(("edge", id(self)), (n, l, 2, self.n_samples), *self.line_weights)

    def counted(
        self, batch: ProjectedStates, image_shape: tuple[int, int]
    ) -> tuple[np.ndarray, ...]:
        """Which sample points count and where they read the response.

        Returns
        -------
        valid
            ``(N, L_sel, 2, K)`` bool: inside the image, on a long-enough lateral, not
            covered by a nearer patch (``L_sel`` = the sampled links).
        o, py, px
            ``(N, L_sel, 2, K)`` int: orientation and pixel of each point (clipped into the
            image where invalid), the index into :meth:`response`.
        """
        h, w = image_shape
        x, y, orient, ok = self.sample_points(batch.projection.quads)
        self.register_points(batch)
        hidden = batch.hidden(("edge", id(self)))
        if self.links.size < x.shape[1]:  # a subset of the links is sampled
            sel = self.links
            x, y, orient, ok = x[:, sel], y[:, sel], orient[:, sel], ok[:, sel]
            hidden = hidden[:, sel]
        px = np.floor(x + 0.5)
        py = np.floor(y + 0.5)
        valid = (px >= 0) & (px < w) & (py >= 0) & (py < h) & ~hidden & ok[..., None]
        o = np.broadcast_to(orient[..., None], valid.shape)
        px = np.clip(px, 0, w - 1).astype(np.int64)
        py = np.clip(py, 0, h - 1).astype(np.int64)
        return valid, o, py, px

    def _link_terms(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """``(N, L_sel)``: each sampled link's ``sum_k log p_k`` over its counted points."""
        quads, _ = batch.geometry()
        self.register_points(batch)
        hidden = batch.hidden(("edge", id(self)))
        gain = self.gain(observation)
        e, pad, _ = self._padded_edges(observation)
        _, _, wt, n_taps = self._tap_arrays
        sums, counts = _kernels.edge_kernel(
            quads, hidden, self.links, *self._kernel_lateral_args, gain,
            *self._log_table(observation, gain), e, pad, self._tap_offsets(e.shape[1]), wt,
            n_taps,
        )  # fmt: skip
        if self.offset:
            sums += self.offset * counts
        return sums

    def log_likelihood_projected(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """Edge log likelihood ``(N,)`` of projected hypotheses."""
        return self._link_terms(batch, observation).sum(axis=1)

    def log_likelihood_links(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """Per-link edge log likelihood ``(N, L)`` (all links; unsampled links are 0).

        The row sums equal :meth:`log_likelihood_projected`; occlusion is decided in the full
        hypothesis (a point hidden by another link's patch counts 0 for its own link).
        """
        per = self._link_terms(batch, observation)
        n_links = batch.projection.quads.shape[1]
        if per.shape[1] == n_links:
            return per
        out = np.zeros((per.shape[0], n_links))
        out[:, self.links] = per
        return out

    def log_likelihood_reference(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """Straightforward per-hypothesis, per-point implementation (tests and benchmarks).

        Loops over hypotheses, links, laterals and points; searches the edge map pixel by
        pixel along each point's line; shares no table, gather or pair filter with
        :meth:`log_likelihood`, only the definition (:func:`line_taps`, the rounding rules).
        """
        proj = self._projection_reference(states)
        edges = _image_field(observation, "edges").astype(bool)
        h, w = edges.shape
        step = math.pi / self.n_orient
        n_edges = int(edges.sum())
        lam = self.clutter if not isinstance(self.clutter, str) else max(n_edges / (h * w), 1e-4)
        gain = self._gain_times_lambda / lam
        out = np.zeros(proj.quads.shape[0])
        for n in range(proj.quads.shape[0]):
            quads, depth = proj.quads[n], proj.depth[n]
            total = 0.0
            for l in self.links.tolist():
                for a_i, b_i in _LATERALS:
                    ax, ay = float(quads[l, a_i, 0]), float(quads[l, a_i, 1])
                    vx, vy = float(quads[l, b_i, 0]) - ax, float(quads[l, b_i, 1]) - ay
                    if math.hypot(vx, vy) < self.min_length:
                        continue
                    o = int(math.floor(math.atan2(vx, -vy) / step + 0.5)) % self.n_orient
                    dx, dy, wt = self._taps[o]
                    bx, by = float(quads[l, b_i, 0]), float(quads[l, b_i, 1])
                    lat = _LATERALS.index((a_i, b_i))
                    cover = _covering_intervals(
                        self._line_a[lat], self._line_b[lat], quads, depth, l
                    )
                    for k, f in enumerate(self._fractions.tolist()):
                        x, y = (1.0 - f) * ax + f * bx, (1.0 - f) * ay + f * by
                        px, py = math.floor(x + 0.5), math.floor(y + 0.5)
                        if not (0 <= px < w and 0 <= py < h):
                            continue
                        if any(k_lo <= k <= k_hi for k_lo, k_hi in _ranges(cover, self.n_samples)):
                            continue
                        s = 0.0
                        for ox, oy, g in zip(dx.tolist(), dy.tolist(), wt.tolist(), strict=True):
                            qx, qy = px + ox, py + oy
                            if 0 <= qx < w and 0 <= qy < h and edges[qy, qx]:
                                s += g
                        total += self.offset + math.log1p(gain * s)
            out[n] = total
        return out


# ---------------------------------------------------------------------------------- silhouette
class SilhouetteLikelihood(_ProjectedLikelihood):
    """Silhouette term: symmetric difference per pixel (``mode="pixels"``), the paper's area
    term (``"area"``) or a Gaussian in the symmetric difference (``"overlap"``).

    Implements :class:`smc.Likelihood`. See the module docstring for the exact definition.

    Parameters
    ----------
    model
        The :class:`hand.ArticulatedModel`.
    state_space
        How states map to (joint angles, pose).
    sigma_a
        Standard deviation (pixels^2) of the area (or symmetric-difference) discrepancy
        (modes ``"area"`` and ``"overlap"``).
    mode
        ``"pixels"``, ``"area"`` or ``"overlap"`` (see the module notes).
    pixel_cost
        ``c``: log likelihood lost per pixel of symmetric difference (``"pixels"`` only).
    grid
        ``(n_u, n_v)`` quadrature points per patch along and across the link.
    blur
        Gaussian smoothing (pixels) of the silhouette read at the quadrature points
        (``"overlap"`` and ``"pixels"``; 0 reads it raw).
    clip_joints
        Clip joint angles to the model's limits before projecting.
    """

    def __init__(
        self,
        model: Any,
        state_space: StateSpace,
        *,
        sigma_a: float = 500.0,
        mode: str = "pixels",
        pixel_cost: float = 0.05,
        grid: tuple[int, int] = (5, 3),
        blur: float = 1.5,
        clip_joints: bool = False,
    ) -> None:
        super().__init__(model, state_space, clip_joints)
        if mode not in ("pixels", "area", "overlap"):
            raise ValueError(f"mode must be 'pixels', 'area' or 'overlap', got {mode!r}")
        if not (math.isfinite(sigma_a) and sigma_a > 0):
            raise ValueError(f"sigma_a must be positive, got {sigma_a}")
        if not (math.isfinite(pixel_cost) and pixel_cost > 0):
            raise ValueError(f"pixel_cost must be positive, got {pixel_cost}")
        self.pixel_cost = float(pixel_cost)
        nu, nv = (int(g) for g in grid)
        if nu < 1 or nv < 1:
            raise ValueError(f"grid must be two positive integers, got {grid}")
        if not blur >= 0:
            raise ValueError(f"blur must be >= 0, got {blur}")
        self.sigma_a = float(sigma_a)
        self.mode = mode
        self.grid = (nu, nv)
        self.blur = float(blur)
        u = (np.arange(nu) + 0.5) / nu
        v = (np.arange(nv) + 0.5) / nv
        vv, uu = np.meshgrid(v, u, indexing="ij")  # v-major: each row of the grid is a line
        u, v = uu.ravel(), vv.ravel()  # (G,)
        rows = (np.arange(nv) + 0.5) / nv
        # ends of the grid rows (u = 0 and u = 1) as corner weights (nv, 4)
        self._w_row_a = np.stack([1 - rows, rows, 0 * rows, 0 * rows], axis=1)
        self._w_row_b = np.stack([0 * rows, 0 * rows, rows, 1 - rows], axis=1)
        # corner weights (G, 4) of P(u, v) and of its two partial derivatives
        self._w_point = np.stack([(1 - u) * (1 - v), (1 - u) * v, u * v, u * (1 - v)], axis=1)

    def quadrature(self, quads: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Quadrature points ``x, y`` and area weights, each ``(N, L, n_v, n_u)``.

        Bilinear map ``P(u, v) = (1-u)((1-v) c0 + v c1) + u((1-v) c3 + v c2)`` (u along the
        link, v from the left to the right lateral); weight ``|det dP/d(u, v)| / G``. Each
        grid row (fixed v) is a line along the link. ``P = a + b u + c v + d uv``, so ``det
        dP/d(u, v)`` is bilinear: it is interpolated from its four corner values like the
        points themselves.
        """
        n, l = quads.shape[:2]
        nu, nv = self.grid
        quads = np.ascontiguousarray(quads, dtype=np.float64)
        x, y, wt = _kernels.quadrature_kernel(quads, self._w_point)
        shape = (n, l, nv, nu)
        return x.reshape(shape), y.reshape(shape), wt.reshape(shape)

    @property
    def line_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """The quadrature grid rows (u = 0 and u = 1 ends) as corner weights ``(n_v, 4)``."""
        return self._w_row_a, self._w_row_b

    def register_points(self, batch: ProjectedStates) -> None:
        """Register this term's quadrature points with ``batch``."""
        n, l = batch.projection.quads.shape[:2]
        nu, nv = self.grid
        batch._add_lines(("area", id(self)), (n, l, nv, nu), *self.line_weights)

    def _silhouette(self, observation: Any) -> tuple[np.ndarray, float]:
        cache = _obs_cache(observation)
        key = ("SilhouetteLikelihood.silhouette", self.blur if self.mode != "area" else None)
        if key not in cache:
            sil = np.asarray(_image_field(observation, "silhouette"), dtype=bool)
            if self.mode != "area" and self.blur > 0:
                img = _blur(sil, self.blur)
            else:
                img = sil.astype(float)
            cache[key] = (np.ascontiguousarray(img), float(np.count_nonzero(sil)))
        return cache[key]

    def link_areas(self, batch: ProjectedStates, observation: Any) -> tuple[np.ndarray, np.ndarray]:
        """``A_M`` and ``A_{M and I}`` per hypothesis and link, ``(N, L)`` each (pixels).

        A pixel covered by several patches counts once, for the patch that owns it.
        """
        img, _ = self._silhouette(observation)
        h, w = img.shape
        quads, _ = batch.geometry()
        self.register_points(batch)
        hidden = batch.hidden(("area", id(self)))
        n, l = quads.shape[:2]
        read = img if self.mode != "area" else _NO_IMAGE
        return _kernels.silhouette_kernel(
            quads, hidden.reshape(n, l, -1), self._w_point, read, h, w
        )

    def areas(self, batch: ProjectedStates, observation: Any) -> tuple[np.ndarray, np.ndarray]:
        """``A_M`` and ``A_{M and I}`` per hypothesis, ``(N,)`` each (pixels)."""
        area, inter = self.link_areas(batch, observation)
        return area.sum(axis=1), inter.sum(axis=1)

    def log_likelihood_links(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """Per-link silhouette terms ``(N, L)``: each link's share of the score.

        ``mode="pixels"``: ``-c (A_l - 2 A_{l and I})`` per link, plus ``-c A_I`` (the
        image's side, the same for every hypothesis) on link 0, so the row sums equal the
        full score. The quadratic modes do not split into links: link 0 carries the whole
        score and the others 0.
        """
        a_img = self._silhouette(observation)[1]
        if self.mode == "pixels":
            area, inter = self.link_areas(batch, observation)
            per = -self.pixel_cost * (area - 2.0 * inter)
            per[:, 0] -= self.pixel_cost * a_img
            return per
        area, inter = self.areas(batch, observation)
        out = np.zeros((batch.n, batch.projection.quads.shape[1]))
        out[:, 0] = self._score(area, inter, a_img)
        return out

    def _score(self, area: np.ndarray, inter: np.ndarray, a_img: float) -> np.ndarray:
        if self.mode == "area":
            d = a_img - area
        else:
            d = area + a_img - 2.0 * inter
            if self.mode == "pixels":
                return -self.pixel_cost * d
        return -(d * d) / (2.0 * self.sigma_a**2)

    def log_likelihood_projected(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """Silhouette log likelihood ``(N,)`` of projected hypotheses."""
        area, inter = self.areas(batch, observation)
        return self._score(area, inter, self._silhouette(observation)[1])

    def log_likelihood_reference(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """Per-hypothesis, per-point loop implementation of the same definition."""
        proj = self._projection_reference(states)
        img, a_img = self._silhouette(observation)
        h, w = img.shape
        out = np.zeros(proj.quads.shape[0])
        x_all, y_all, wt_all = self.quadrature(proj.quads)  # (N, L, n_v, n_u)
        nu, nv = self.grid
        for n in range(proj.quads.shape[0]):
            quads, depth = proj.quads[n], proj.depth[n]
            area = inter = 0.0
            for l in range(quads.shape[0]):
                for j in range(nv):
                    cover = _covering_intervals(self._w_row_a[j], self._w_row_b[j], quads, depth, l)
                    ranges = _ranges(cover, nu)
                    for i in range(nu):
                        x, y = float(x_all[n, l, j, i]), float(y_all[n, l, j, i])
                        px, py = math.floor(x + 0.5), math.floor(y + 0.5)
                        if not (0 <= px < w and 0 <= py < h):
                            continue
                        if any(k_lo <= i <= k_hi for k_lo, k_hi in ranges):
                            continue
                        area += wt_all[n, l, j, i]
                        inter += wt_all[n, l, j, i] * img[py, px]
            out[n] = self._score(np.array(area), np.array(inter), a_img)
        return out


# ---------------------------------------------------------------------------------- combined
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

    def log_likelihood(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """``sum_i w_i log p_i(z | states[n])``: ``(N, D) -> (N,)``."""
        return self.log_likelihood_projected(self.project(states), observation)

    def log_likelihood_projected(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """The same from already projected states."""
        total = np.zeros(batch.n)
        for lik, w in self.terms:
            if w:
                lik.register_points(batch)  # one coverage pass for every term's points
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
                from hand.tracking.state_space import StateSpace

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

    def log_likelihood_reference(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """Sum of the terms' per-hypothesis reference implementations."""
        total = np.zeros(np.asarray(states).shape[0])
        for lik, w in self.terms:
            if w:
                total += w * lik.log_likelihood_reference(states, observation)
        total /= self.temperature
        if self.prior is not None:
            total += self.prior.log_density(np.asarray(states, dtype=float))
        return total
