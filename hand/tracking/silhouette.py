"""The silhouette term: the model's area against the observed silhouette.

The model's area ``A_M`` is the area of the union of its patches inside the image, by
quadrature: a ``grid = (n_u, n_v)`` midpoint grid in each patch's bilinear parameters,
each point weighted by its area element, counted only where it is visible (no other patch
occludes it, :mod:`hand.tracking.occlusion`: every point of the union is counted once, by
the patch in front) and it lies in the image. A patch's own area is exact (its area element
is bilinear); overlaps are resolved at the grid's resolution, a few per cent of ``A_M`` with
the default grid.

``mode="area"`` is the paper's ``log p_a = -(A_I - A_M)^2 / (2 sigma_a^2)`` with ``A_I`` the
observed silhouette's pixel count; ``mode="overlap"`` uses the symmetric difference
``D = A_M + A_I - 2 A_{M and I}`` (the silhouette at each visible point read from the
silhouette smoothed by ``blur`` pixels): ``log p = -D^2 / (2 sigma_a^2)``.
``mode="pixels"`` (the default) scores the same ``D`` linearly, ``log p = -c D`` with ``c =
pixel_cost``: the model of every pixel's foreground label being wrong independently with
probability ``eps`` gives ``log p = const - D log((1 - eps) / eps)``; neighbouring labels are
strongly correlated, so ``c = log((1 - eps) / eps) / A_c`` counts blocks of ``A_c`` pixels
as independent (the default ``c = 0.05``: e.g. ``eps = 0.1`` and ``A_c = 44`` px, a block
about a finger wide). Unlike the area terms it says *where* the model should be: a finger
moved off the silhouette costs ``2 c`` per pixel it uncovers, whatever the total area.

``rasterise=True`` measures ``A_M`` and ``A_{M and I}`` on the image's own pixels instead,
the union of the patches as the renderer fills it (:func:`hand.model.render.silhouette_overlap`:
row spans and prefix sums, every pixel once). The quadrature resolves overlaps only at its
grid points, so a patch lying over a larger one between the latter's points is counted
twice; inside the silhouette that *pays* ``c`` per pixel counted twice, and hypotheses that
fold fingers over the palm win. On rendered test motion (``s7_screwdriver_t3``, frame 80)
the quadrature put a tracker's estimate at a symmetric difference of -611 px (impossible;
45 nats above the truth), while on the pixels the truth wins by 13 nats.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter

from hand.model.render import link_overlap, row_prefix_sums, union_overlap
from hand.tracking import _kernels
from hand.tracking.occlusion import (
    ProjectedStates,
    _image_field,
    _observation_cache,
    _ProjectedLikelihood,
)
from hand.tracking.state_space import StateSpace

__all__ = ["SilhouetteLikelihood"]

_NO_IMAGE = np.zeros((0, 0))  # "no silhouette to read" for _kernels.silhouette_kernel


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


class SilhouetteLikelihood(_ProjectedLikelihood):
    """Silhouette term: symmetric difference per pixel (``mode="pixels"``), the paper's area
    term (``"area"``) or a Gaussian in the symmetric difference (``"overlap"``).

    Implements :class:`smc.Likelihood`. See :mod:`hand.tracking.silhouette` for the exact
    definition.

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
        ``"pixels"``, ``"area"`` or ``"overlap"`` (see :mod:`hand.tracking.silhouette`).
    pixel_cost
        ``c``: log likelihood lost per pixel of symmetric difference (``"pixels"`` only).
    grid
        ``(n_u, n_v)`` quadrature points per patch along and across the link.
    blur
        Gaussian smoothing (pixels) of the silhouette read at the quadrature points
        (``"overlap"`` and ``"pixels"``; 0 reads it raw).
    clip_joints
        Clip joint angles to the model's limits before projecting.
    rasterise
        Measure the model's area and its overlap with the silhouette on the image's pixels
        (exact, every pixel once) instead of by quadrature (see
        :mod:`hand.tracking.silhouette`). ``grid`` is then unused.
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
        rasterise: bool = False,
    ) -> None:
        super().__init__(model, state_space, clip_joints)
        if not isinstance(rasterise, (bool, np.bool_)):
            raise TypeError(f"rasterise must be True or False, got {rasterise!r}")
        self.rasterise = bool(rasterise)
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
        self._row_starts = np.stack([1 - rows, rows, 0 * rows, 0 * rows], axis=1)
        self._row_ends = np.stack([0 * rows, 0 * rows, rows, 1 - rows], axis=1)
        # corner weights (G, 4) of the grid points P(u, v) (and of their area elements)
        self._point_weights = np.stack([(1 - u) * (1 - v), (1 - u) * v, u * v, u * (1 - v)], axis=1)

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
        x, y, wt = _kernels.quadrature_kernel(quads, self._point_weights)
        shape = (n, l, nv, nu)
        return x.reshape(shape), y.reshape(shape), wt.reshape(shape)

    @property
    def line_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """The quadrature grid rows (u = 0 and u = 1 ends) as corner weights ``(n_v, 4)``."""
        return self._row_starts, self._row_ends

    def register_points(self, batch: ProjectedStates) -> None:
        """Register this term's quadrature points with ``batch`` (none when rasterising)."""
        if self.rasterise:
            return
        n, l = batch.projection.quads.shape[:2]
        nu, nv = self.grid
        batch._add_lines(("area", id(self)), (n, l, nv, nu), *self.line_weights)

    def _silhouette(self, observation: Any) -> tuple[np.ndarray, float]:
        cache = _observation_cache(observation)
        key = ("SilhouetteLikelihood.silhouette", self.blur if self.mode != "area" else None)
        if key not in cache:
            mask = np.asarray(_image_field(observation, "silhouette"), dtype=bool)
            if self.mode != "area" and self.blur > 0:
                image = _blur(mask, self.blur)
            else:
                image = mask.astype(float)
            cache[key] = (np.ascontiguousarray(image), float(np.count_nonzero(mask)))
        return cache[key]

    def _prefix(self, observation: Any) -> np.ndarray:
        """The read silhouette's row prefix sums (memoised per frame: every batch reuses them)."""
        cache = _observation_cache(observation)
        key = ("SilhouetteLikelihood.prefix", self.blur if self.mode != "area" else None)
        if key not in cache:
            cache[key] = row_prefix_sums(self._silhouette(observation)[0])
        return cache[key]

    def link_areas(self, batch: ProjectedStates, observation: Any) -> tuple[np.ndarray, np.ndarray]:
        """``A_M`` and ``A_{M and I}`` per hypothesis and link, ``(N, L)`` each (pixels).

        A pixel under several patches counts once, for the patch in front.
        """
        image, _ = self._silhouette(observation)
        if self.rasterise:
            return link_overlap(batch.projection, image)
        h, w = image.shape
        quads, _ = batch.geometry()
        self.register_points(batch)
        occluded = batch.occluded(("area", id(self)))
        n, l = quads.shape[:2]
        read = image if self.mode != "area" else _NO_IMAGE
        return _kernels.silhouette_kernel(
            quads, occluded.reshape(n, l, -1), self._point_weights, read, h, w
        )

    def areas(self, batch: ProjectedStates, observation: Any) -> tuple[np.ndarray, np.ndarray]:
        """``A_M`` and ``A_{M and I}`` per hypothesis, ``(N,)`` each (pixels)."""
        if self.rasterise:
            return union_overlap(batch.projection, self._prefix(observation))
        area, overlap = self.link_areas(batch, observation)
        return area.sum(axis=1), overlap.sum(axis=1)

    def log_likelihood_links(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """Per-link silhouette terms ``(N, L)``: each link's share of the score.

        ``mode="pixels"``: ``-c (A_l - 2 A_{l and I})`` per link, plus ``-c A_I`` (the
        image's side, the same for every hypothesis) on link 0, so the row sums equal the
        full score. The quadratic modes do not split into links: link 0 carries the whole
        score and the others 0.
        """
        image_area = self._silhouette(observation)[1]
        if self.mode == "pixels":
            area, overlap = self.link_areas(batch, observation)
            per = -self.pixel_cost * (area - 2.0 * overlap)
            per[:, 0] -= self.pixel_cost * image_area
            return per
        area, overlap = self.areas(batch, observation)
        out = np.zeros((batch.n, batch.projection.quads.shape[1]))
        out[:, 0] = self._score(area, overlap, image_area)
        return out

    def _score(self, area: np.ndarray, overlap: np.ndarray, image_area: float) -> np.ndarray:
        if self.mode == "area":
            discrepancy = image_area - area
        else:
            discrepancy = area + image_area - 2.0 * overlap
            if self.mode == "pixels":
                return -self.pixel_cost * discrepancy
        return -(discrepancy * discrepancy) / (2.0 * self.sigma_a**2)

    def log_likelihood_projected(self, batch: ProjectedStates, observation: Any) -> np.ndarray:
        """Silhouette log likelihood ``(N,)`` of projected hypotheses."""
        area, overlap = self.areas(batch, observation)
        return self._score(area, overlap, self._silhouette(observation)[1])
