"""Edge and silhouette likelihoods of projected cardboard models, for N hypotheses at once.

Shared geometry
---------------
Every likelihood maps states through its :class:`~hand.state_space.StateSpace` to joint angles
and a global pose, projects them with the :class:`~hand.kinematics.ArticulatedModel`, and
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

For every observation the array of Gaussian-weighted edge counts of every pixel and
orientation is computed once (each edge pixel scattered along every orientation's taps) and
memoised in ``observation.cache``, so a sample point costs one gather and one ``log1p``; a
call with few points (fewer tap reads than building that array) sums along their lines
directly instead.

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
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter

from hand.state_space import StateSpace

__all__ = [
    "ProjectedStates",
    "EdgeLikelihood",
    "SilhouetteLikelihood",
    "CombinedLikelihood",
    "line_taps",
]

_LATERALS = ((0, 3), (1, 2))  # quad corner pairs (start, end) of the two laterals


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


_PAIRWISE_BLOCK = 128  # numpy's pairwise-summation block (PW_BLOCKSIZE)


def _row_sum(cols: list[np.ndarray]) -> np.ndarray:
    """``np.stack(cols, axis=1).sum(axis=1)`` bit for bit, from the columns.

    numpy sums a contiguous row of ``t <= 128`` doubles sequentially from 0 when ``t < 8``,
    else into 8 interleaved accumulators combined as ``((r0+r1)+(r2+r3))+((r4+r5)+(r6+r7))``
    and then adds the remaining ``t % 8`` values in order; this repeats those additions.
    The columns are used as scratch space (overwritten).
    """
    t = len(cols)
    if t < 8:
        out = cols[0]
        out += 0.0  # numpy's sequential sum starts from 0.0
        for c in cols[1:]:
            out += c
        return out
    acc = cols[:8]
    i = 8
    while i < t - t % 8:
        for k in range(8):
            acc[k] += cols[i + k]
        i += 8
    for k in (0, 2, 4, 6):
        acc[k] += acc[k + 1]
    acc[0] += acc[2]
    acc[4] += acc[6]
    out = acc[0]
    out += acc[4]
    for c in cols[i:]:
        out += c
    return out


def _combine(quads: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear combinations of the corners: ``quads (N, L, 4, 2)``, ``weights (S, 4)`` ->
    ``x, y`` each ``(N, L, S)`` (one matrix product per coordinate)."""
    n, l = quads.shape[:2]
    flat = quads.reshape(n * l, 4, 2)
    x = np.ascontiguousarray(flat[:, :, 0]) @ weights.T
    y = np.ascontiguousarray(flat[:, :, 1]) @ weights.T
    return x.reshape(n, l, -1), y.reshape(n, l, -1)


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


def _weighted(weights: np.ndarray, values: list[np.ndarray]) -> np.ndarray:
    """``sum_c weights[c] * values[c]`` over the nonzero weights, in corner order."""
    out = None
    for c in np.flatnonzero(weights):
        w = weights[c]
        if out is None:
            out = values[c] if w == 1.0 else w * values[c]
        else:
            out = out + (values[c] if w == 1.0 else w * values[c])
    return out


def _fraction_range(lo: np.ndarray, hi: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``k`` with ``lo < (k + 0.5) / n < hi``: ``k_lo..k_hi`` (possibly empty)."""
    k_lo = np.floor(lo * n - 0.5) + 1.0
    k_hi = np.ceil(hi * n - 0.5) - 1.0
    return np.clip(k_lo, 0.0, float(n)), np.clip(k_hi, -1.0, n - 1.0)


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
    find, per covering pair, the candidate points of a line by clipping the segment to the
    covering patch's bounding box (a slab test), instead of testing every point.

    Attributes
    ----------
    projection
        The :class:`hand.kinematics.Projection` of the N states.
    cache
        Per-batch memo (covering pairs, boxes, edge lines, term points), shared by terms.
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
            lies at fraction ``(k + 0.5) / n_per`` of the segment ``a_j -> b_j``.
        a_weights, b_weights
            ``(n_lines, 4)``: the segment ends as weights of the link's quad corners,
            ``a_j = sum_c a_weights[j, c] corner_c`` (the same for every link).
        """
        if key not in self._points:
            self._points[key] = (x, y, np.asarray(a_weights, float), np.asarray(b_weights, float))

    def hidden(self, key: Any) -> np.ndarray:
        """Coverage ``(N, L, n_lines, n_per)`` of the point set registered under ``key``.

        The first call handles every registered set not handled yet in one pass.
        """
        if key not in self._hidden:
            if key not in self._points:
                raise KeyError(f"no point set registered under {key!r}")
            todo = [k for k in self._points if k not in self._hidden]
            sets = [self._points[k] for k in todo]
            for k, out in zip(todo, self.covered(sets), strict=True):
                self._hidden[k] = out
        return self._hidden[key]

    @property
    def n(self) -> int:
        """Number of hypotheses N."""
        return int(self.projection.quads.shape[0])

    def _corners(self) -> tuple[np.ndarray, np.ndarray]:
        """Quad corners as two ``(4, N*L)`` arrays (x, y): long contiguous rows."""
        if "corners" not in self.cache:
            q = self.projection.quads
            nl = q.shape[0] * q.shape[1]
            flat = q.reshape(nl, 4, 2)
            self.cache["corners"] = (
                np.ascontiguousarray(flat[:, :, 0].T),
                np.ascontiguousarray(flat[:, :, 1].T),
            )
        return self.cache["corners"]

    def covering_pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(n, l, l2)`` index arrays: link ``l2`` owns pixels over ``l`` and their boxes meet.

        Ownership follows the renderer: nearer (larger depth), or as near and later.
        """
        if "pairs" not in self.cache:
            nn, nlk = self.projection.quads.shape[:2]
            cx, cy = self._corners()
            # (L, N) layouts so every broadcast below runs over long contiguous N rows
            x0, x1 = (v.reshape(nn, nlk).T for v in (cx.min(0), cx.max(0)))
            y0, y1 = (v.reshape(nn, nlk).T for v in (cy.min(0), cy.max(0)))
            meet = (x0[:, None] <= x1[None, :]) & (x0[None, :] <= x1[:, None])
            meet &= (y0[:, None] <= y1[None, :]) & (y0[None, :] <= y1[:, None])
            d = np.ascontiguousarray(self.projection.depth.T)  # (L, N)
            idx = np.arange(nlk)
            later = (idx[None, :] > idx[:, None])[:, :, None]
            meet &= (d[None, :] > d[:, None]) | ((d[None, :] == d[:, None]) & later)
            l, l2, n = np.nonzero(meet)
            self.cache["pairs"] = (n, l, l2)
        return self.cache["pairs"]

    def _lines(self) -> tuple[np.ndarray, ...]:
        """Oriented edge-line coefficients ``A, B, C``, each ``(4, N*L)`` (row = quad edge).

        ``A x + B y + C`` is the cross product ``(q1 - q0) x (p - q0)`` of edge ``q0 -> q1``
        times the quad's orientation sign: positive on all four edges = strictly inside, and a
        degenerate (zero-area) quad contains nothing.
        """
        if "lines" not in self.cache:
            x, y = self._corners()
            xn, yn = x[[1, 2, 3, 0]], y[[1, 2, 3, 0]]
            ex, ey = xn - x, yn - y
            sign = np.sign((x * yn - xn * y).sum(axis=0))
            self.cache["lines"] = (-ey * sign, ex * sign, (ey * x - ex * y) * sign)
        return self.cache["lines"]

    def covered(self, sets: Sequence[tuple[np.ndarray, ...]]) -> list[np.ndarray]:
        """Coverage of line-organised point sets ``(x, y, a_weights, b_weights)``.

        Point ``k`` of line ``j`` is covered when its fraction ``(k + 0.5) / n_per`` lies
        strictly inside the interval where the segment crosses a covering patch (the segment
        clipped to the convex quad, Cyrus-Beck). The clipping works on the edge functions of
        the covering quad evaluated at the 4 corners of the covered one (the segment ends are
        corner combinations, and the edge functions are affine); a pair whose corners all lie
        outside one edge is rejected at once. Only covered points are expanded.

        Returns
        -------
        list of ndarray
            One ``(N, L, n_lines, n_per)`` bool array per set.
        """
        outs = [np.zeros(x.shape, dtype=bool) for x, *_ in sets]
        n, l, l2 = self.covering_pairs()
        if n.size == 0 or not sets:
            return outs
        nlk = sets[0][0].shape[1]
        own = n * nlk + l  # flat (pose, link) rows
        cov = n * nlk + l2
        qx, qy = self._corners()
        cx, cy = qx[:, own], qy[:, own]  # (4 corners, P)
        # edge functions of the covering quad at the covered quad's corners: kk[e][c] (P,)
        kk = []
        outside = np.zeros(own.shape, dtype=bool)
        for la, lb, lc in zip(*self._lines(), strict=True):
            la, lb, lc = la[cov], lb[cov], lc[cov]
            row = [la * cx[c] + lb * cy[c] + lc for c in range(4)]
            outside |= np.maximum(np.maximum(row[0], row[1]), np.maximum(row[2], row[3])) <= 0
            kk.append(row)
        keep = np.flatnonzero(~outside)
        if keep.size == 0:
            return outs
        if keep.size < own.size:
            kk = [[v[keep] for v in row] for row in kk]
            own = own[keep]
        aw = np.concatenate([s[2] for s in sets])  # (J, 4)
        bw = np.concatenate([s[3] for s in sets])
        # Work with nlo = -lo: for slope >= 0 the bound is f > -ca / slope, i.e. nlo =
        # min(nlo, ca / slope); slope == 0 then gives +inf (no bound), -inf (ca < 0: empty)
        # or NaN (ca == 0, the segment on the edge line: empty, flagged after the loop).
        nlo = np.zeros((aw.shape[0], keep.size))
        hi = np.ones_like(nlo)
        with np.errstate(divide="ignore", invalid="ignore"):
            for j in range(aw.shape[0]):
                for e in range(4):
                    ca = _weighted(aw[j], kk[e])
                    cb = _weighted(bw[j], kk[e])
                    slope = cb - ca
                    r = ca / slope
                    up = slope < 0
                    np.minimum(nlo[j], np.where(up, np.inf, r), out=nlo[j])
                    np.minimum(hi[j], np.where(up, -r, np.inf), out=hi[j])
        empty = np.isnan(nlo)
        lo = -nlo
        row = 0
        for (x, *_), out in zip(sets, outs, strict=True):
            n_lines, n_per = x.shape[2:]
            sl = slice(row, row + n_lines)
            row += n_lines
            k_lo, k_hi = _fraction_range(lo[sl], hi[sl], n_per)
            k_lo = np.where(empty[sl], 0.0, k_lo)  # no NaN / inf reaches the integer cast
            count = np.where(empty[sl], 0.0, np.maximum(k_hi - k_lo + 1.0, 0.0))
            count = count.T.astype(np.int64).ravel()  # (P', n_lines) order
            total = int(count.sum())
            if total == 0:
                continue
            seg = np.repeat(np.arange(count.size), count)
            start = np.cumsum(count) - count
            k = np.arange(total) - start[seg] + k_lo.T.ravel().astype(np.int64)[seg]
            flat = (own[seg // n_lines] * n_lines + seg % n_lines) * n_per + k
            out.reshape(-1)[flat] = True
        return outs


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
        # corner weights of the 2K sample points: (1 - f) start + f end on each lateral
        wts = np.zeros((2, self.n_samples, 4))
        for lat, (a, b) in enumerate(_LATERALS):
            wts[lat, :, a] = 1.0 - self._fractions
            wts[lat, :, b] = self._fractions
        self._weights = wts.reshape(2 * self.n_samples, 4)
        eye = np.eye(4)
        self._line_a = eye[[a for a, _ in _LATERALS]]
        self._line_b = eye[[b for _, b in _LATERALS]]
        self._taps = [
            line_taps(o * math.pi / self.n_orient, self.window, self.sigma_e)
            for o in range(self.n_orient)
        ]
        self._tap_total = sum(dx.size for dx, _, _ in self._taps)
        self._tap_max = max(dx.size for dx, _, _ in self._taps)
        self._tap_table: tuple | None = None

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
        log(1 + gain * response)``. Memoised in ``observation.cache``. Built by scattering
        every edge pixel's contribution along each orientation's taps (``np.bincount``), so
        the cost grows with the number of edge pixels, not the image size.
        """
        cache = _obs_cache(observation)
        key = self._cache_key
        if key in cache:
            return cache[key]
        edges = _image_field(observation, "edges").astype(bool)
        h, w = edges.shape
        ey, ex = np.nonzero(edges)
        out = np.empty((self.n_orient, h * w))
        for o, (dx, dy, wt) in enumerate(self._taps):
            # an edge at (ey, ex) is on the line of pixel (ey - dy, ex - dx) at offset z
            ty = ey[:, None] - dy[None, :]
            tx = ex[:, None] - dx[None, :]
            ok = (ty >= 0) & (ty < h) & (tx >= 0) & (tx < w)
            out[o] = np.bincount(
                (ty * w + tx)[ok], weights=np.broadcast_to(wt, ty.shape)[ok], minlength=h * w
            )
        out = out.reshape(self.n_orient, h, w)
        cache[key] = out
        return out

    def _padded_edges(self, observation: Any) -> tuple[np.ndarray, int]:
        """The edge map as float, zero-padded by the taps' reach (memoised), and the pad."""
        cache = _obs_cache(observation)
        key = ("EdgeLikelihood.padded", self.window)
        if key not in cache:
            edges = _image_field(observation, "edges").astype(bool)
            pad = int(math.ceil(self.window * math.sqrt(2.0))) + 1
            e = np.zeros((edges.shape[0] + 2 * pad, edges.shape[1] + 2 * pad))
            e[pad:-pad, pad:-pad] = edges
            cache[key] = (e, pad, int(edges.sum()))
        return cache[key]

    def _direct(
        self, observation: Any, o: np.ndarray, py: np.ndarray, px: np.ndarray
    ) -> np.ndarray:
        """:meth:`response` at a few query pixels, summed along their lines directly."""
        e, pad, _ = self._padded_edges(observation)
        wp = e.shape[1]
        if self._tap_table is None or self._tap_table[0] != wp:
            t_max = max(dx.size for dx, _, _ in self._taps)
            off = np.zeros((self.n_orient, t_max), dtype=np.int64)
            g = np.zeros((self.n_orient, t_max))
            for i, (dx, dy, wt) in enumerate(self._taps):
                off[i, : dx.size] = dy * wp + dx
                g[i, : dx.size] = wt
            # per-tap columns (t_max, n_orient): one 1-D gather per tap below
            self._tap_table = (wp, off, g, np.ascontiguousarray(off.T), np.ascontiguousarray(g.T))
        _, off, g, off_t, g_t = self._tap_table
        base = (py + pad) * wp + (px + pad)
        if off.shape[1] > _PAIRWISE_BLOCK:
            return (e.ravel()[base[:, None] + off[o]] * g[o]).sum(axis=1)
        # Column by column, without the (m, t_max) temporaries; _row_sum adds the columns in
        # the order numpy's row sum (pairwise summation) uses, so the result is bit-identical.
        ef = e.ravel()
        return _row_sum([ef[base + off_t[j][o]] * g_t[j][o] for j in range(off.shape[1])])

    def response_at(
        self,
        observation: Any,
        o: np.ndarray,
        py: np.ndarray,
        px: np.ndarray,
        valid: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`response` at query pixels ``(o, py, px)`` (in-image), shape of ``o``.

        Reads the memoised full array when there is one; for few queries (fewer tap reads
        than building the array would take) sums along the lines directly instead. Where
        ``valid`` is given and False the result is 0.
        """
        cache = _obs_cache(observation)
        if self._cache_key not in cache:
            _, _, n_edges = self._padded_edges(observation)
            h, w = _image_field(observation, "edges").shape
            build = n_edges * self._tap_total + self.n_orient * h * w
            m = o.size if valid is None else int(np.count_nonzero(valid))
            if m * self._tap_max * 2 < build:
                if valid is None:
                    return self._direct(observation, o.ravel(), py.ravel(), px.ravel()).reshape(
                        o.shape
                    )
                out = np.zeros(o.shape)
                out[valid] = self._direct(observation, o[valid], py[valid], px[valid])
                return out
        resp = self.response(observation)
        h, w = resp.shape[1:]
        out = resp.ravel()[(o * h + py) * w + px]
        if valid is not None:
            out[~valid] = 0.0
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
        n, l = quads.shape[:2]
        k = self.n_samples
        x, y = _combine(quads, self._weights)
        starts = quads[:, :, [a for a, _ in _LATERALS]]  # (N, L, 2, 2)
        vec = quads[:, :, [b for _, b in _LATERALS]] - starts
        angle = np.arctan2(vec[..., 0], -vec[..., 1])  # normal of (dx, dy) is (-dy, dx)
        orient = np.floor(angle / (math.pi / self.n_orient) + 0.5).astype(np.int64) % self.n_orient
        long_enough = np.hypot(vec[..., 0], vec[..., 1]) >= self.min_length
        return x.reshape(n, l, 2, k), y.reshape(n, l, 2, k), orient, long_enough

    def _points(self, batch: ProjectedStates) -> tuple[np.ndarray, ...]:
        key = ("edge_points", id(self))
        if key not in batch.cache:
            x, y, orient, ok = self.sample_points(batch.projection.quads)
            batch.add_points(("edge", id(self)), x, y, *self.line_weights)
            batch.cache[key] = (x, y, orient, ok)
        return batch.cache[key]

    def register_points(self, batch: ProjectedStates) -> None:
        """Register this term's sample points with ``batch`` (see ``ProjectedStates.hidden``)."""
        self._points(batch)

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
        x, y, orient, ok = self._points(batch)
        hidden = batch.hidden(("edge", id(self)))
        if self.links.size < x.shape[1]:  # a subset of the links is sampled
            sel = self.links
            x, y, orient, ok, hidden = (
                x[:, sel],
                y[:, sel],
                orient[:, sel],
                ok[:, sel],
                hidden[:, sel],
            )
        px = np.floor(x + 0.5).astype(np.int64)
        py = np.floor(y + 0.5).astype(np.int64)
        valid = (px >= 0) & (px < w) & (py >= 0) & (py < h) & ~hidden & ok[..., None]
        o = np.broadcast_to(orient[..., None], valid.shape)
        return valid, o, np.clip(py, 0, h - 1), np.clip(px, 0, w - 1)

    def _point_terms(
        self, batch: ProjectedStates, observation: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        shape = _image_field(observation, "edges").shape
        valid, o, py, px = self.counted(batch, shape)
        vals = self.response_at(observation, o, py, px, valid)  # 0 where not valid
        vals *= self.gain(observation)
        np.log1p(vals, out=vals)  # log 1 = 0 where not valid
        return vals, valid

    def log_likelihood_projected(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """Edge log likelihood ``(N,)`` of projected hypotheses."""
        vals, valid = self._point_terms(batch, observation)
        total = vals.sum(axis=(1, 2, 3))
        if self.offset:
            total += self.offset * np.count_nonzero(valid, axis=(1, 2, 3))
        return total

    def log_likelihood_links(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """Per-link edge log likelihood ``(N, L)`` (all links; unsampled links are 0).

        The row sums equal :meth:`log_likelihood_projected` up to float summation order;
        occlusion is decided in the full hypothesis (a point hidden by another link's patch
        counts 0 for its own link).
        """
        vals, valid = self._point_terms(batch, observation)
        per = vals.sum(axis=(2, 3))
        if self.offset:
            per += self.offset * np.count_nonzero(valid, axis=(2, 3))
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
        grid row (fixed v) is a line along the link.
        """
        n, l = quads.shape[:2]
        nu, nv = self.grid
        x, y = _combine(quads, self._w_point)
        # P = a + b u + c v + d uv, so det dP/d(u, v) = b x c + u (b x d) + v (d x c) is
        # bilinear: interpolate its four corner values like the points themselves.
        c0, c1, c2, c3 = (quads[:, :, i] for i in range(4))
        du0, du1 = c3 - c0, c2 - c1  # dP/du at v = 0 and v = 1
        dv0, dv1 = c1 - c0, c2 - c3  # dP/dv at u = 0 and u = 1

        def cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
            return p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0]

        corner_det = np.stack(
            [cross(du0, dv0), cross(du1, dv0), cross(du1, dv1), cross(du0, dv1)], axis=-1
        )  # at (u, v) = (0, 0), (0, 1), (1, 1), (1, 0): the corner order of the weights
        det = np.abs(corner_det.reshape(n * l, 4) @ self._w_point.T)
        det *= 1.0 / self._w_point.shape[0]
        shape = (n, l, nv, nu)
        return x.reshape(shape), y.reshape(shape), det.reshape(shape)

    @property
    def line_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """The quadrature grid rows (u = 0 and u = 1 ends) as corner weights ``(n_v, 4)``."""
        return self._w_row_a, self._w_row_b

    def _points(self, batch: ProjectedStates) -> tuple[np.ndarray, ...]:
        key = ("area_points", id(self))
        if key not in batch.cache:
            x, y, wt = self.quadrature(batch.projection.quads)
            batch.add_points(("area", id(self)), x, y, *self.line_weights)
            batch.cache[key] = (x, y, wt)
        return batch.cache[key]

    def register_points(self, batch: ProjectedStates) -> None:
        """Register this term's quadrature points with ``batch``."""
        self._points(batch)

    def _silhouette(self, observation: Any) -> tuple[np.ndarray, float]:
        cache = _obs_cache(observation)
        key = ("SilhouetteLikelihood.silhouette", self.blur if self.mode != "area" else None)
        if key not in cache:
            sil = _image_field(observation, "silhouette").astype(bool)
            img = sil.astype(float)
            if self.mode != "area" and self.blur > 0:
                img = gaussian_filter(img, self.blur, mode="constant")
            cache[key] = (img, float(sil.sum()))
        return cache[key]

    def _weighted_points(
        self, batch: ProjectedStates, observation: Any
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Quadrature weights of the counted points and the silhouette read at them."""
        img, _ = self._silhouette(observation)
        h, w = img.shape
        x, y, wt = self._points(batch)
        px = np.floor(x + 0.5).astype(np.int64)
        py = np.floor(y + 0.5).astype(np.int64)
        keep = (px >= 0) & (px < w) & (py >= 0) & (py < h) & ~batch.hidden(("area", id(self)))
        wt = np.where(keep, wt, 0.0)
        if self.mode == "area":
            return wt, None
        return wt, img[np.clip(py, 0, h - 1), np.clip(px, 0, w - 1)]

    def areas(self, batch: ProjectedStates, observation: Any) -> tuple[np.ndarray, np.ndarray]:
        """``A_M`` and ``A_{M and I}`` per hypothesis, ``(N,)`` each (pixels)."""
        wt, s = self._weighted_points(batch, observation)
        area = wt.sum(axis=(1, 2, 3))
        if s is None:
            return area, np.zeros_like(area)
        return area, (wt * s).sum(axis=(1, 2, 3))

    def link_areas(
        self, batch: ProjectedStates, observation: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        """``A_M`` and ``A_{M and I}`` per hypothesis and link, ``(N, L)`` each (pixels).

        A pixel covered by several patches counts once, for the patch that owns it.
        """
        wt, s = self._weighted_points(batch, observation)
        area = wt.sum(axis=(2, 3))
        if s is None:
            return area, np.zeros_like(area)
        return area, (wt * s).sum(axis=(2, 3))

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
        default: the model's branches (:func:`hand.partitions.branch_partitions`: palm,
        thumb, index, middle, ring, little for the hand).
    """

    def __init__(
        self,
        terms: Sequence[tuple[_ProjectedLikelihood, float]],
        temperature: float = 1.0,
        parts: Sequence[Sequence[int]] | None = None,
    ) -> None:
        if not (isinstance(temperature, int | float) and math.isfinite(temperature)):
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
            groups = [list(g) for g in parts]
            seen: set[int] = set()
            for j, g in enumerate(groups):
                for i, l in enumerate(g):
                    if not (isinstance(l, int | np.integer) and 0 <= int(l) < n_links):
                        raise ValueError(
                            f"parts[{j}][{i}]={l!r} is not a link index in [0, {n_links})"
                        )
                    if int(l) in seen:
                        raise ValueError(f"parts[{j}][{i}]: link {int(l)} is in two parts")
                    seen.add(int(l))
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
        batch = self.terms[0][0].project(states)
        return self.log_likelihood_projected(batch, observation)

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
        return total

    def link_groups(self) -> list[np.ndarray]:
        """The link-index groups of :meth:`log_likelihood_parts`."""
        if self.parts is None:
            from hand.partitions import branch_partitions

            space = self.state_space
            if space.kind != "joint":  # the links' branches do not depend on the space
                from hand.state_space import StateSpace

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
        return np.stack([per[:, g].sum(axis=1) for g in self.link_groups()], axis=1)

    def log_likelihood_reference(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """Sum of the terms' per-hypothesis reference implementations."""
        total = np.zeros(np.asarray(states).shape[0])
        for lik, w in self.terms:
            if w:
                total += w * lik.log_likelihood_reference(states, observation)
        return total
