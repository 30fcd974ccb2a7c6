"""The edge term: edges found along the normals of the visible laterals.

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
constant is harmless only when every hypothesis has the same number of visible points; with
occlusion the number varies, and the paper's form then adds ``-log q > 0`` for every
visible point, so in clutter a hypothesis that shows more lateral length wins whether or
not its edges are there. The ratio form gives a visible point without an edge
``log(1 - P_d) < 0`` and its expectation under clutter alone is ``<= 0`` (Jensen), so
hypotheses with different numbers of visible points are compared fairly. ``form="paper"``
keeps ``log p_k = log(1 + sum_m exp(.) / (sqrt(2 pi) sigma_e (1 - P_d) lambda))``.

``clutter="auto"`` estimates ``lambda`` from each observation as its fraction of edge
pixels (the expected number of edge pixels per tap of a search line), floored at
``1e-4``; a number fixes it. Occluded points (:mod:`hand.tracking.occlusion`), points
outside the image and points of laterals shorter than ``min_length`` pixels contribute
``log 1 = 0`` (no information).

A point's ``log p_k`` depends only on its pixel and orientation, and the hypotheses of one
frame share most of them (3000 hypotheses around a hand: ~670,000 visible points, ~25,000
distinct pixel-orientations), so it is computed once per frame and pixel-orientation, on
first use, by summing along the search line, and memoised in per-thread scratch space that
the next frame re-uses (``observation.cache`` keeps only a token naming the frame).
:meth:`EdgeLikelihood.response` still builds the full ``(n_orient, H, W)`` array on request.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np

from hand.tracking import _kernels
from hand.tracking.occlusion import (
    ProjectedStates,
    _image_field,
    _observation_cache,
    _ProjectedLikelihood,
)
from hand.tracking.state_space import StateSpace

__all__ = ["EdgeLikelihood", "line_taps"]

_LATERALS = ((0, 3), (1, 2))  # quad corner pairs (start, end) of a link's two laterals


def line_taps(angle: float, window: float, sigma: float) -> tuple[np.ndarray, ...]:
    """Pixel offsets of the digital search line along ``angle`` and their Gaussian weights.

    One pixel per step along the dominant axis: for ``|cos| >= |sin|`` the offsets are
    ``(i, floor(i tan + 0.5))``, else ``(floor(i cot + 0.5), i)``; kept where the signed
    distance along the normal ``z = dx cos + dy sin`` satisfies ``|z| <= window``.

    Parameters
    ----------
    angle
        Direction of the normal (radians).
    window
        Half-length of the search (pixels).
    sigma
        Standard deviation of the Gaussian weight (pixels).

    Returns
    -------
    dx, dy, weight
        ``(T,)`` int offsets and ``exp(-z^2 / (2 sigma^2))``.
    """
    cos_a, sin_a = math.cos(angle), math.sin(angle)
    reach = int(math.ceil(window * math.sqrt(2.0))) + 1
    dx, dy, weight = [], [], []
    for i in range(-reach, reach + 1):
        if abs(cos_a) >= abs(sin_a):
            ox, oy = i, math.floor(i * sin_a / cos_a + 0.5)
        else:
            ox, oy = math.floor(i * cos_a / sin_a + 0.5), i
        z = ox * cos_a + oy * sin_a
        if abs(z) <= window:
            dx.append(ox)
            dy.append(oy)
            weight.append(math.exp(-(z * z) / (2.0 * sigma * sigma)))
    return np.array(dx, dtype=np.int64), np.array(dy, dtype=np.int64), np.array(weight)


class EdgeLikelihood(_ProjectedLikelihood):
    """The paper's edge term with occlusion, for all hypotheses at once.

    Implements :class:`smc.Likelihood`. See :mod:`hand.tracking.edge` for the exact definition.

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
        ``log(1 - P_d)``); ``"paper"``: the paper's form without it (see :mod:`hand.tracking.edge`).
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
        miss = 1.0 - self.detection  # probability that the boundary's edge is missed
        normaliser = miss * math.sqrt(2.0 * math.pi) * self.sigma_e
        if form == "ratio":
            self._gain_times_lambda = self.detection / normaliser
            self.offset = math.log(miss)
        else:
            self._gain_times_lambda = 1.0 / normaliser
            self.offset = 0.0
        self._fractions = (np.arange(self.n_samples) + 0.5) / self.n_samples
        eye = np.eye(4)
        self._lateral_starts = eye[[a for a, _ in _LATERALS]]
        self._lateral_ends = eye[[b for _, b in _LATERALS]]
        self._taps = [
            line_taps(o * math.pi / self.n_orient, self.window, self.sigma_e)
            for o in range(self.n_orient)
        ]
        # the taps as padded (n_orient, T) arrays for the kernels, n_taps[o] of them each
        t_max = max(dx.size for dx, _, _ in self._taps)
        tap_dx = np.zeros((self.n_orient, t_max), dtype=np.int64)
        tap_dy = np.zeros((self.n_orient, t_max), dtype=np.int64)
        tap_weight = np.zeros((self.n_orient, t_max))
        for o, (dx, dy, wt) in enumerate(self._taps):
            tap_dx[o, : dx.size], tap_dy[o, : dx.size], tap_weight[o, : dx.size] = dx, dy, wt
        n_taps = np.array([dx.size for dx, _, _ in self._taps], dtype=np.int64)
        self._tap_arrays = (tap_dx, tap_dy, tap_weight, n_taps)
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
        cache = _observation_cache(observation)
        key = "EdgeLikelihood.edge_density"
        if key not in cache:
            edges = _image_field(observation, "edges")
            cache[key] = max(float(np.count_nonzero(edges)) / edges.size, 1e-4)
        return cache[key]

    def gain(self, observation: Any) -> float:
        """``C`` of :mod:`hand.tracking.edge` for ``observation``: ``log p_k = offset +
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
        cache = _observation_cache(observation)
        key = self._cache_key
        if key in cache:
            return cache[key]
        edges = _image_field(observation, "edges").astype(bool)
        h, w = edges.shape
        ey, ex = np.nonzero(edges)
        tap_dx, tap_dy, tap_weight, n_taps = self._tap_arrays
        out = _kernels.response_table_kernel(ey, ex, h, w, tap_dx, tap_dy, tap_weight, n_taps)
        cache[key] = out
        return out

    def _padded_edges(self, observation: Any) -> tuple[np.ndarray, int, int]:
        """The edge map as uint8, zero-padded by the taps' reach (memoised), the pad and the
        number of edge pixels."""
        cache = _observation_cache(observation)
        key = ("EdgeLikelihood.padded", self.window)
        if key not in cache:
            edges = np.asarray(_image_field(observation, "edges"), dtype=bool)
            pad = int(math.ceil(self.window * math.sqrt(2.0))) + 1
            padded = np.zeros((edges.shape[0] + 2 * pad, edges.shape[1] + 2 * pad), np.uint8)
            padded[pad:-pad, pad:-pad] = edges
            cache[key] = (padded, pad, int(np.count_nonzero(edges)))
        return cache[key]

    def _tap_offsets(self, width: int) -> np.ndarray:
        """``(n_orient, T)`` flat offsets of the taps in an image ``width`` pixels wide."""
        if width not in self._tap_offset:
            tap_dx, tap_dy, _, _ = self._tap_arrays
            self._tap_offset[width] = np.ascontiguousarray(tap_dy * width + tap_dx)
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
        token = _observation_cache(observation).setdefault("EdgeLikelihood.frame", object())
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
        cache = _observation_cache(observation)
        if self._cache_key in cache:
            out[sel] = cache[self._cache_key][o[sel], py[sel], px[sel]]
        elif sel.any():
            edges, pad, _ = self._padded_edges(observation)
            _, _, tap_weight, n_taps = self._tap_arrays
            out[sel] = _kernels.response_direct_kernel(
                edges, pad, self._tap_offsets(edges.shape[1]), tap_weight, n_taps,
                o[sel], py[sel], px[sel],
            )  # fmt: skip
        return out

    @property
    def line_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """The laterals as corner weights ``(2, 4)`` of their start and end (see
        :meth:`ProjectedStates.add_points`)."""
        return self._lateral_starts, self._lateral_ends

    def sample_points(self, quads: np.ndarray) -> tuple[np.ndarray, ...]:
        """Sample points, orientation index and usable flag of the laterals.

        ``quads (N, L, 4, 2)`` -> ``x, y`` of the points ``(N, L, 2, K)`` (lateral 0-3 then
        1-2, ``(1 - f) start + f end``), orientation index ``(N, L, 2)``, ``long_enough
        (N, L, 2)``.
        """
        quads = np.ascontiguousarray(quads, dtype=np.float64)
        return _kernels.edge_points_kernel(quads, *self._kernel_lateral_args)

    def register_points(self, batch: ProjectedStates) -> None:
        """Register this term's sample points with ``batch`` (see ``ProjectedStates.occluded``)."""
        n, l = batch.projection.quads.shape[:2]
        batch._add_lines(("edge", id(self)), (n, l, 2, self.n_samples), *self.line_weights)

    def visible_points(
        self, batch: ProjectedStates, image_shape: tuple[int, int]
    ) -> tuple[np.ndarray, ...]:
        """Which sample points are visible and where they read the response.

        Parameters
        ----------
        batch
            The projected hypotheses.
        image_shape
            ``(H, W)`` of the observation.

        Returns
        -------
        visible
            ``(N, L_sel, 2, K)`` bool: inside the image, on a long-enough lateral, not
            occluded by a nearer patch (``L_sel`` = the sampled links).
        o, py, px
            ``(N, L_sel, 2, K)`` int: orientation and pixel of each point (clipped into the
            image where not visible), the index into :meth:`response`.
        """
        h, w = image_shape
        x, y, orient, long_enough = self.sample_points(batch.projection.quads)
        self.register_points(batch)
        occluded = batch.occluded(("edge", id(self)))
        if self.links.size < x.shape[1]:  # a subset of the links is sampled
            sel = self.links
            x, y, orient, long_enough = x[:, sel], y[:, sel], orient[:, sel], long_enough[:, sel]
            occluded = occluded[:, sel]
        px = np.floor(x + 0.5)
        py = np.floor(y + 0.5)
        inside = (px >= 0) & (px < w) & (py >= 0) & (py < h)
        visible = inside & ~occluded & long_enough[..., None]
        o = np.broadcast_to(orient[..., None], visible.shape)
        px = np.clip(px, 0, w - 1).astype(np.int64)
        py = np.clip(py, 0, h - 1).astype(np.int64)
        return visible, o, py, px

    def _link_terms(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """``(N, L_sel)``: each sampled link's ``sum_k log p_k`` over its visible points."""
        quads, _ = batch.geometry()
        self.register_points(batch)
        occluded = batch.occluded(("edge", id(self)))
        gain = self.gain(observation)
        edges, pad, _ = self._padded_edges(observation)
        _, _, tap_weight, n_taps = self._tap_arrays
        sums, counts = _kernels.edge_kernel(
            quads, occluded, self.links, *self._kernel_lateral_args, gain,
            *self._log_table(observation, gain), edges, pad, self._tap_offsets(edges.shape[1]),
            tap_weight, n_taps,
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
        hypothesis (a point occluded by another link's patch counts 0 for its own link).
        """
        per = self._link_terms(batch, observation)
        n_links = batch.projection.quads.shape[1]
        if per.shape[1] == n_links:
            return per
        out = np.zeros((per.shape[0], n_links))
        out[:, self.links] = per
        return out
