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
>>> from hand.hand_model import cardboard_hand, named_pose
>>> from hand.kinematics import ArticulatedModel
>>> model = ArticulatedModel(cardboard_hand())
>>> proj = model.project(np.stack([named_pose("open"), named_pose("fist")]), [160, 120])
>>> labels = render_labels(proj, (240, 320))
>>> labels.shape, bool(silhouette_area(proj, (240, 320))[1] < silhouette_area(proj)[0])
((2, 240, 320), True)
"""

from __future__ import annotations

import numpy as np
from skimage.draw import polygon as _sk_polygon

from hand.kinematics import Projection

__all__ = [
    "DEFAULT_IMAGE_SHAPE",
    "render_labels",
    "render_silhouettes",
    "silhouette_area",
    "render_labels_reference",
    "label_dtype",
]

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
    n = q.shape[0]
    x, y = q[..., 0], q[..., 1]
    xn, yn = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)
    sgn = np.sign(np.sum(x * yn - xn * y, axis=1))  # orientation of the quad
    ex, ey = xn - x, yn - y
    # pixel (px, py) is inside edge k when A_k px + B_k(py) >= 0 (sgn-oriented cross product)
    A = -sgn[:, None] * ey  # (N, 4)
    c0 = sgn[:, None] * (ey * x - ex * y)  # B = sgn * ex * py + c0
    c1 = sgn[:, None] * ex
    r0 = np.clip(np.floor(y.min(axis=1)), 0, H).astype(np.intp)
    r1 = np.clip(np.ceil(y.max(axis=1)), -1, H - 1).astype(np.intp)
    hb = int(max(0, (r1 - r0).max(initial=-1) + 1))
    rows = r0[:, None] + np.arange(hb)  # (N, hb)
    B = c1[:, None, :] * rows[:, :, None] + c0[:, None, :]  # (N, hb, 4)
    Ab = np.broadcast_to(A[:, None, :], B.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = -B / Ab
    lo = np.where(Ab > 0, bound, -np.inf).max(axis=2)
    hi = np.where(Ab < 0, bound, np.inf).min(axis=2)
    flat_ok = np.all((Ab != 0) | (B >= 0), axis=2)
    start = np.clip(np.ceil(lo), 0, W)
    end = np.clip(np.ceil(hi), 0, W)
    ok = flat_ok & (rows <= r1[:, None]) & (sgn != 0)[:, None] & (end > start)
    start = start[ok].astype(np.int64)
    count = (end[ok] - start).astype(np.int64)
    pose = np.broadcast_to(np.arange(n)[:, None], ok.shape)[ok]
    return (pose * H + rows[ok]) * W + start, count, pose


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
        links.append(np.full(s.shape, link))
        ranks.append(rank[pose, link])
    return (np.concatenate(starts), np.concatenate(counts), np.concatenate(links),
            np.concatenate(ranks))  # fmt: skip


def _expand(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Flat pixel indices of spans (a ragged arange)."""
    total = int(counts.sum())
    offsets = np.cumsum(counts) - counts
    return np.repeat(starts - offsets, counts) + np.arange(total, dtype=np.int64)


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
        order = np.argsort(ranks, kind="stable")
        starts, counts, links, ranks = starts[order], counts[order], links[order], ranks[order]
        idx = _expand(starts, counts)
        vals = np.repeat(links.astype(out.dtype), counts)
        # one write per rank: within a rank each pose draws one link, so no index repeats and
        # the nearer ranks, written later, win
        per_rank = np.bincount(ranks, weights=counts, minlength=L).astype(np.int64)
        bounds = np.concatenate([[0], np.cumsum(per_rank)])
        for r in range(L):
            lo, hi = bounds[r], bounds[r + 1]
            if hi > lo:
                flat[idx[lo:hi]] = vals[lo:hi]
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

    Computed block by block, so it needs no (N, H, W) array.
    """
    _check(proj)
    H, W = _shape(image_shape)
    n = proj.n_poses
    area = np.zeros(n, dtype=np.int64)
    blocks = _blocks(n, H, W)
    for a in blocks:
        part = proj.take(slice(a, a + blocks.step))
        canvas = np.zeros(part.n_poses * H * W, dtype=bool)
        starts, counts, _, _ = _spans(part, H, W)
        canvas[_expand(starts, counts)] = True
        area[a : a + part.n_poses] = canvas.reshape(part.n_poses, -1).sum(axis=1)
    return area


def render_labels_reference(
    proj: Projection, image_shape: tuple[int, int] = DEFAULT_IMAGE_SHAPE
) -> np.ndarray:
    """Straightforward per-pose renderer (for tests and benchmarks): one
    ``skimage.draw.polygon`` per pose and link, composited with a depth buffer.

    Its pixel rule at patch borders is scikit-image's, so a few border pixels may differ
    from :func:`render_labels`.
    """
    _check(proj)
    H, W = _shape(image_shape)
    n, L = proj.depth.shape
    out = np.full((n, H, W), -1, dtype=label_dtype(L))
    for p in range(n):
        zbuf = np.full((H, W), -np.inf)
        for link in range(L):
            q = proj.quads[p, link]
            rr, cc = _sk_polygon(q[:, 1], q[:, 0], shape=(H, W))
            d = proj.depth[p, link]
            win = zbuf[rr, cc] <= d  # ties: the later link wins
            out[p, rr[win], cc[win]] = link
            zbuf[rr[win], cc[win]] = d
    return out
