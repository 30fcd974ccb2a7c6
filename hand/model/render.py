"""Rasterise projected articulated models to label images, with occlusion.

Pixels are addressed ``[row, col]`` with the pixel centre at image point ``(x=col, y=row)``.
A pixel belongs to a patch when its centre lies inside the patch's convex quadrilateral
(left edges inclusive, right edges exclusive, so patches sharing an edge do not both claim
it). Where patches overlap the nearer one (larger :attr:`Projection.depth`) owns the pixel;
ties go to the later link (children are drawn over their parents).

The rasteriser works on row spans: for every pose, link and row it intersects the row with the
quad's four half-planes (vectorised over poses and rows, a loop over links), then writes the
spans link rank by link rank (nearest last). No Python loop touches poses or pixels.

Examples
--------
>>> from hand.model.cardboard import cardboard_hand, named_pose
>>> from hand.model.kinematics import ArticulatedModel
>>> model = ArticulatedModel(cardboard_hand())
>>> proj = model.project(np.stack([named_pose("open"), named_pose("fist")]), [160, 120])
>>> labels = render_labels(proj, (240, 320))
>>> labels.shape, bool(silhouette_area(proj, (240, 320))[1] < silhouette_area(proj)[0])
((2, 240, 320), True)
"""

from __future__ import annotations

import numpy as np

from hand.model.kinematics import Projection
from hand.tracking._kernels import union_overlap_kernel

__all__ = [
    "DEFAULT_IMAGE_SHAPE",
    "render_labels",
    "render_silhouettes",
    "silhouette_area",
    "silhouette_overlap",
    "link_overlap",
    "row_prefix_sums",
    "union_overlap",
    "label_dtype",
]

#: Default image size ``(H, W)``: 320x240 frames.
DEFAULT_IMAGE_SHAPE: tuple[int, int] = (240, 320)  # (H, W): 320x240 frames
_CHUNK_PIXELS = 24_000_000  # poses per internal block: keeps temporaries to some 100 MB


def _shape(image_shape: tuple[int, int]) -> tuple[int, int]:
    try:
        H, W = (int(v) for v in image_shape)
    except (TypeError, ValueError):
        raise ValueError(f"image_shape must be (H, W), got {image_shape!r}") from None
    if H <= 0 or W <= 0:
        raise ValueError(f"image_shape must be positive (H, W), got {image_shape!r}")
    return H, W


def _check(proj: Projection) -> None:
    if not isinstance(proj, Projection):
        raise TypeError(f"proj must be a Projection, got {type(proj).__name__}")


def label_dtype(n_links: int) -> np.dtype:
    """Smallest signed integer type holding link indices ``0..n_links-1`` and -1."""
    return np.dtype(np.int8 if n_links < 128 else np.int16 if n_links < 32768 else np.int32)


def _link_spans(q: np.ndarray, H: int, W: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row spans of N convex quads ``q (N, 4, 2)``: flat pixel start, length, pose index."""
    x, y = q[..., 0], q[..., 1]
    xn, yn = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)
    sgn = np.sign(np.sum(x * yn - xn * y, axis=1))[:, None]  # orientation of the quad
    ex, ey = xn - x, yn - y
    # pixel (px, py) is inside edge k when A px + c1 py + c0 >= 0 (sgn-oriented cross product)
    A, c1, c0 = -sgn * ey, sgn * ex, sgn * (ey * x - ex * y)
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha, beta = -c1 / A, -c0 / A  # edge k bounds px at alpha * py + beta
        y_edge = -c0 / c1
    lo_edge, hi_edge, flat = A > 0, A < 0, A == 0
    # horizontal edges bound the rows instead: c1 py + c0 >= 0
    top = np.where(flat & (c1 > 0), np.ceil(y_edge), -np.inf).max(axis=1)
    bottom = np.where(flat & (c1 < 0), np.floor(y_edge), np.inf).min(axis=1)
    r0 = np.clip(np.maximum(np.floor(y.min(axis=1)), top), 0, H)
    r1 = np.clip(np.minimum(np.ceil(y.max(axis=1)), bottom), -1, H - 1)
    r1[sgn[:, 0] == 0] = -1  # degenerate (zero-area) quad: covers nothing
    n_rows = (r1 - r0 + 1).astype(np.int64)
    hb = int(max(0, n_rows.max(initial=0)))
    # A convex quad has at most 3 left (lower-bound) and 3 right (upper-bound) edges: gather
    # them into 3 slots each (unused slots bound nothing) and fold r0 into the offsets.
    k = np.arange(hb, dtype=np.float32)
    alpha, beta = np.nan_to_num(alpha), np.nan_to_num(beta)
    bounds = []
    for side, fill, combine in ((lo_edge, -np.inf, np.maximum), (hi_edge, np.inf, np.minimum)):
        slot = np.argsort(~side, axis=1, kind="stable")[:, :3]
        on = np.take_along_axis(side, slot, axis=1)
        a_s = np.where(on, np.take_along_axis(alpha, slot, axis=1), 0.0)
        b_s = np.where(on, np.take_along_axis(beta, slot, axis=1), fill) + a_s * r0[:, None]
        a_s, b_s = a_s.astype(np.float32), b_s.astype(np.float32)
        acc = a_s[:, :1] * k + b_s[:, :1]
        for j in (1, 2):
            combine(acc, a_s[:, j : j + 1] * k + b_s[:, j : j + 1], out=acc)
        np.ceil(acc, out=acc)
        np.clip(acc, 0, W, out=acc)
        bounds.append(acc)
    lo, hi = bounds
    ok = np.flatnonzero((hi > lo) & (k < n_rows[:, None]))
    start = lo.reshape(-1)[ok].astype(np.int64)
    count = hi.reshape(-1)[ok].astype(np.int64) - start
    pose = ok // max(hb, 1)
    row = r0.astype(np.int64)[pose] + ok % max(hb, 1)
    return (pose * H + row) * W + start, count, pose


def _spans(proj: Projection, H: int, W: int) -> tuple[np.ndarray, ...]:
    """All spans of all links: flat start, length, link index, depth rank of the link."""
    n, L = proj.depth.shape
    # rank of each link in its pose's drawing order (far first; ties: later link later)
    order = np.argsort(proj.depth, axis=1, kind="stable")
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(L)[None, :], axis=1)
    starts, counts, links, ranks = [], [], [], []
    for link in range(L):
        s, c, pose = _link_spans(proj.quads[:, link], H, W)
        starts.append(s)
        counts.append(c)
        links.append(np.full(s.shape, link, dtype=np.int16))
        ranks.append(rank[pose, link].astype(np.int16))
    return (np.concatenate(starts), np.concatenate(counts), np.concatenate(links),
            np.concatenate(ranks))  # fmt: skip


def _expand(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Flat pixel indices (intp) of spans: a ragged arange."""
    total = int(counts.sum())
    offsets = np.cumsum(counts) - counts
    # int32 arithmetic is markedly faster here; blocks keep indices below 2**31
    small = starts.size == 0 or int(starts.max()) + total < 2**31
    dtype = np.int32 if small else np.int64
    idx = np.repeat((starts - offsets).astype(dtype), counts) + np.arange(total, dtype=dtype)
    return idx.astype(np.intp, copy=False)


def _blocks(n: int, H: int, W: int) -> range:
    step = max(1, _CHUNK_PIXELS // (H * W))
    return range(0, n, step)


def render_labels(
    proj: Projection, image_shape: tuple[int, int] = DEFAULT_IMAGE_SHAPE
) -> np.ndarray:
    """Label images: which link owns each pixel, for every pose.

    Parameters
    ----------
    proj : Projection
        N projected poses of an L-link model.
    image_shape : (H, W)
        Output size (default 240 x 320).

    Returns
    -------
    ndarray of shape (N, H, W), signed integers (:func:`label_dtype`)
        Link index (position in ``proj.link_names``) or -1 for background.
    """
    _check(proj)
    H, W = _shape(image_shape)
    n, L = proj.depth.shape
    out = np.full((n, H, W), -1, dtype=label_dtype(L))
    blocks = _blocks(n, H, W)
    for a in blocks:
        part = proj.take(slice(a, a + blocks.step))
        flat = out[a : a + blocks.step].reshape(-1)
        starts, counts, links, ranks = _spans(part, H, W)
        # draw rank by rank (far first); within a rank each pose draws one link, so no pixel
        # is written twice in one assignment and nearer ranks, written later, win
        key = ranks * L + links
        order = np.argsort(key, kind="stable")
        starts, counts, key = starts[order], counts[order], key[order]
        idx = _expand(starts, counts)
        per_group = np.bincount(key, weights=counts, minlength=L * L).astype(np.int64)
        bounds = np.concatenate([[0], np.cumsum(per_group)])
        for g in np.flatnonzero(per_group):
            flat[idx[bounds[g] : bounds[g + 1]]] = g % L
    return out


def render_silhouettes(
    proj: Projection, image_shape: tuple[int, int] = DEFAULT_IMAGE_SHAPE
) -> np.ndarray:
    """Union silhouettes, boolean (N, H, W): pixels covered by any link."""
    _check(proj)
    H, W = _shape(image_shape)
    n = proj.n_poses
    out = np.zeros((n, H, W), dtype=bool)
    blocks = _blocks(n, H, W)
    for a in blocks:
        starts, counts, _, _ = _spans(proj.take(slice(a, a + blocks.step)), H, W)
        out[a : a + blocks.step].reshape(-1)[_expand(starts, counts)] = True
    return out


def silhouette_area(
    proj: Projection, image_shape: tuple[int, int] = DEFAULT_IMAGE_SHAPE
) -> np.ndarray:
    """Area (pixels inside the image) of each pose's union silhouette, int64 (N,).

    :func:`silhouette_overlap`'s area: the row spans merged per row, no image per pose.
    """
    _check(proj)
    H, W = _shape(image_shape)
    ones = np.broadcast_to(np.arange(W + 1, dtype=float), (H, W + 1))
    area, _ = union_overlap(proj, np.ascontiguousarray(ones))
    return area.astype(np.int64)


def _image(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image, dtype=float)
    if image.ndim != 2 or image.size == 0:
        raise ValueError(f"image must be a non-empty 2-D array (H, W), got shape {image.shape}")
    return image


def silhouette_overlap(proj: Projection, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each pose's union silhouette: its area and the sum of ``image`` over it, (N,) each.

    The pixels are the renderer's (:func:`render_silhouettes`), every pixel counted once
    however many patches cover it, so a patch over another adds no area. Computed from the
    row spans (merged per row) and the rows' prefix sums of ``image``, in a compiled loop: no
    image per pose is built.

    Parameters
    ----------
    proj
        N projected poses.
    image
        ``(H, W)`` values to sum (e.g. a silhouette, smoothed or not); its shape is the
        image's.

    Returns
    -------
    area, overlap
        ``(N,)`` float: pixels of the union inside the image, and ``sum image`` over them.

    Examples
    --------
    >>> from hand.model.cardboard import cardboard_hand, named_pose
    >>> from hand.model.kinematics import ArticulatedModel
    >>> proj = ArticulatedModel(cardboard_hand()).project(named_pose("fist")[None], [160, 120])
    >>> area, overlap = silhouette_overlap(proj, np.ones((240, 320)))
    >>> bool(area[0] == overlap[0] == render_silhouettes(proj)[0].sum())
    True
    """
    _check(proj)
    return union_overlap(proj, row_prefix_sums(image))


def row_prefix_sums(image: np.ndarray) -> np.ndarray:
    """``(H, W + 1)``: ``out[r, c]`` is the sum of the first ``c`` pixels of row ``r``."""
    image = _image(image)
    prefix = np.zeros((image.shape[0], image.shape[1] + 1))
    np.cumsum(image, axis=1, out=prefix[:, 1:])
    return prefix


def union_overlap(proj: Projection, prefix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`silhouette_overlap` from the image's :func:`row_prefix_sums`, for callers that
    score many batches against one image (the silhouette term keeps them per frame)."""
    return union_overlap_kernel(np.ascontiguousarray(proj.quads, dtype=np.float64), prefix)


def link_overlap(proj: Projection, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per link, the pixels it owns in the rendered labels and the sum of ``image`` over them.

    The per-link split of :func:`silhouette_overlap` (the rows sum to it): a pixel under
    several patches belongs to the nearest (:func:`render_labels`).

    Parameters
    ----------
    proj
        N projected poses of an L-link model.
    image
        ``(H, W)`` values to sum.

    Returns
    -------
    area, overlap
        ``(N, L)`` float each.
    """
    _check(proj)
    image = _image(image)
    H, W = image.shape
    n, L = proj.depth.shape
    area, overlap = np.zeros((n, L)), np.zeros((n, L))
    blocks = _blocks(n, H, W)
    for a in blocks:
        part = proj.take(slice(a, a + blocks.step))
        labels = render_labels(part, (H, W)).reshape(part.n_poses, -1)
        pose, pixel = np.nonzero(labels >= 0)
        key = pose * L + labels[pose, pixel]
        size = part.n_poses * L
        area[a : a + part.n_poses] = np.bincount(key, minlength=size).reshape(-1, L)
        overlap[a : a + part.n_poses] = np.bincount(
            key, weights=image.reshape(-1)[pixel], minlength=size
        ).reshape(-1, L)
    return area, overlap
