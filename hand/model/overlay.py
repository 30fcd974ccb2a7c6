"""Draw projected models on frames, as in the paper's figures: front faces green, back red.

Patches are drawn far to near, each as a translucent fill and an outline, so a nearer patch
(a finger flexed over the palm) visibly covers what lies beneath it.

Examples
--------
>>> from hand.model.cardboard import cardboard_hand, named_pose
>>> from hand.model.kinematics import ArticulatedModel
>>> proj = ArticulatedModel(cardboard_hand()).project(named_pose("fist"), [160, 120])
>>> draw_projection(None, proj).shape
(240, 320, 3)
"""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
from skimage import draw

from hand.model.kinematics import Projection
from hand.model.render import DEFAULT_IMAGE_SHAPE

__all__ = [
    "FRONT_COLOUR",
    "BACK_COLOUR",
    "draw_projection",
    "overlay_sequence",
    "save_png",
    "save_gif",
]

#: RGB of a patch whose front faces the camera (green, as in the paper).
FRONT_COLOUR: tuple[int, int, int] = (0, 210, 0)
#: RGB of a patch whose back faces the camera (red, as in the paper).
BACK_COLOUR: tuple[int, int, int] = (230, 20, 20)


def _as_rgb(image: np.ndarray | None, shape: tuple[int, int]) -> np.ndarray:
    if image is None:
        return np.full((*shape, 3), 255, dtype=np.uint8)
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"image must be (H, W) or (H, W, 3|4), got {np.shape(image)}")
    img = img[..., :3]
    if img.dtype != np.uint8:
        if np.issubdtype(img.dtype, np.floating) and img.size and 0 <= img.min() <= img.max() <= 1:
            img = np.round(img * 255)
        img = np.clip(img, 0, 255).astype(np.uint8)
    return img.copy()


def draw_projection(
    image: np.ndarray | None,
    proj: Projection,
    index: int = 0,
    *,
    image_shape: tuple[int, int] = DEFAULT_IMAGE_SHAPE,
    fill_alpha: float = 0.35,
    upscale: int = 1,
    front_colour: tuple[int, int, int] = FRONT_COLOUR,
    back_colour: tuple[int, int, int] = BACK_COLOUR,
    draw_joints: bool = True,
) -> np.ndarray:
    """The frame with pose ``index`` of ``proj`` drawn on it, (H', W', 3) uint8.

    Parameters
    ----------
    image : ndarray or None
        Frame (grey or RGB); None draws on white of size ``image_shape``.
    proj : Projection
    index : int
        Which pose of ``proj``.
    fill_alpha : float
        Opacity of the patch fills (outlines are opaque).
    upscale : int
        Enlarge the frame (nearest neighbour) before drawing, for crisper figures.
    draw_joints : bool
        Mark each link's base (its joint) with a dot.
    """
    if not 0 <= index < proj.n_poses:
        raise IndexError(f"index {index} out of range for a projection of {proj.n_poses} poses")
    k = int(upscale)
    if k < 1:
        raise ValueError(f"upscale must be a positive integer, got {upscale}")
    img = _as_rgb(image, image_shape)
    if k > 1:
        img = np.repeat(np.repeat(img, k, axis=0), k, axis=1)
    shape = img.shape[:2]
    out = img.astype(float)
    off = (k - 1) / 2.0  # pixel-centre mapping of the enlarged frame
    for link in np.argsort(proj.depth[index], kind="stable"):
        q = proj.quads[index, link] * k + off
        col = np.array(front_colour if proj.front[index, link] else back_colour, dtype=float)
        rr, cc = draw.polygon(q[:, 1], q[:, 0], shape=shape)
        out[rr, cc] = (1 - fill_alpha) * out[rr, cc] + fill_alpha * col
        for a, b in ((0, 1), (1, 2), (2, 3), (3, 0)):
            rr, cc, val = draw.line_aa(
                int(round(q[a, 1])), int(round(q[a, 0])), int(round(q[b, 1])), int(round(q[b, 0]))
            )
            ok = (rr >= 0) & (rr < shape[0]) & (cc >= 0) & (cc < shape[1])
            rr, cc, val = rr[ok], cc[ok], val[ok, None]
            out[rr, cc] = (1 - val) * out[rr, cc] + val * col
    if draw_joints:
        for p in proj.base[index] * k + off:
            rr, cc = draw.disk((p[1], p[0]), max(1.2, 1.2 * k), shape=shape)
            out[rr, cc] = (40, 40, 160)
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def overlay_sequence(frames: np.ndarray, proj: Projection, **kwargs: object) -> np.ndarray:
    """Draw pose t of ``proj`` on frame t for every frame: (T, H', W', 3) uint8."""
    frames = np.asarray(frames)
    if frames.shape[0] != proj.n_poses:
        raise ValueError(f"{frames.shape[0]} frames but {proj.n_poses} poses in the projection")
    return np.stack(
        [draw_projection(frames[t], proj, t, **kwargs) for t in range(frames.shape[0])]  # type: ignore[arg-type]
    )


def save_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an (H, W) or (H, W, 3) uint8 image as PNG; returns the path."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"save_png writes .png files, got {path.name!r}")
    iio.imwrite(path, _as_rgb(image, np.shape(image)[:2]))
    return path


def save_gif(path: str | Path, frames: np.ndarray, fps: float = 10.0) -> Path:
    """Write frames (T, H, W, 3) uint8 as a looping animated GIF; returns the path."""
    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise ValueError(f"save_gif writes .gif files, got {path.name!r}")
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.shape[0] < 1:
        raise ValueError(f"frames must be (T, H, W, 3), got {frames.shape}")
    if fps <= 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    iio.imwrite(path, frames.astype(np.uint8), duration=1000.0 / fps, loop=0)
    return path
