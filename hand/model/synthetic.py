"""Synthetic camera frames of an articulated model, with their ground truth.

A frame is a textured RGB image: a cluttered background with edges of its own, the model's
patches shaded like skin (darker towards each patch's laterals, a contact shadow where a
nearer patch overlaps a farther one, back faces a little darker), rendered supersampled and
averaged down (anti-aliased borders), then optionally blurred and corrupted by sensor noise.
Optionally the rendered object's proportions differ slightly from the tracker's model
(``mismatch``). The ground truth (joint angles, global pose, 2-D joint and end-effector
positions) comes from the same :class:`~hand.model.kinematics.Projection` the tracker uses.

The tracker must see such a frame only through :class:`hand.model.observation.ObservationPipeline`,
never its ground-truth labels.

Examples
--------
>>> from hand.model.cardboard import cardboard_hand, named_pose
>>> rng = np.random.default_rng(0)
>>> renderer = SyntheticRenderer(cardboard_hand(), rng=rng)
>>> frame = renderer.render(named_pose("open"), [160, 120], rng)
>>> frame.image.shape, frame.image.dtype, frame.tips_2d.shape
((240, 320, 3), dtype('uint8'), (5, 2))
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage as ndi
from skimage import color, draw

from hand.model.kinematics import ArticulatedModel, Projection
from hand.model.render import DEFAULT_IMAGE_SHAPE, render_labels
from hand.model.spec import ArticulatedSpec

__all__ = [
    "SKIN_RGB",
    "SyntheticFrame",
    "SyntheticSequence",
    "SyntheticRenderer",
    "clutter_background",
    "perturb_proportions",
    "shade_labels",
]

#: Base skin colour of synthetic hands.
SKIN_RGB: tuple[int, int, int] = (222, 170, 138)


def _rng(rng: np.random.Generator | None, what: str) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"{what} needs rng=numpy.random.Generator, got {type(rng).__name__}")
    return rng


def clutter_background(
    image_shape: tuple[int, int], rng: np.random.Generator, n_shapes: int = 40
) -> np.ndarray:
    """A cluttered, non-skin-coloured background (H, W, 3) uint8 with plenty of edges.

    A colour gradient overlaid with random rectangles, ellipses, polygons and lines whose
    hues avoid skin tones (greens, blues, violets and greys), so a skin-colour segmentation
    does not pick them up while the edge detector does.
    """
    rng = _rng(rng, "clutter_background")
    H, W = (int(v) for v in image_shape)

    def colour() -> np.ndarray:
        if rng.random() < 0.3:  # a grey
            return np.full(3, rng.uniform(0.1, 0.9))
        hsv = np.array([rng.uniform(0.28, 0.78), rng.uniform(0.25, 0.9), rng.uniform(0.2, 0.9)])
        return color.hsv2rgb(hsv[None, None, :])[0, 0]

    yy, xx = np.mgrid[0:H, 0:W] / max(H, W)
    c0, c1 = colour(), colour()
    a = rng.uniform(0, 2 * np.pi)
    t = np.clip(0.5 + (np.cos(a) * xx + np.sin(a) * yy - 0.5), 0, 1)[..., None]
    img = (1 - t) * c0 + t * c1
    for _ in range(n_shapes):
        kind = rng.integers(4)
        cy, cx = rng.uniform(0, H), rng.uniform(0, W)
        if kind == 0:
            h, w = rng.uniform(8, H / 3), rng.uniform(8, W / 3)
            rr, cc = draw.rectangle((cy, cx), extent=(h, w), shape=(H, W))
        elif kind == 1:
            rr, cc = draw.ellipse(cy, cx, rng.uniform(5, H / 5), rng.uniform(5, W / 5),
                                  shape=(H, W), rotation=rng.uniform(0, np.pi))  # fmt: skip
        elif kind == 2:
            k = rng.integers(3, 6)
            rr, cc = draw.polygon(cy + rng.uniform(-40, 40, k), cx + rng.uniform(-40, 40, k),
                                  shape=(H, W))  # fmt: skip
        else:
            ang, length = rng.uniform(0, np.pi), rng.uniform(20, max(H, W) / 2)
            rr, cc = draw.line(int(cy), int(cx), int(cy + length * np.sin(ang)),
                               int(cx + length * np.cos(ang)))  # fmt: skip
            keep = (rr >= 0) & (rr < H) & (cc >= 0) & (cc < W)
            rr, cc = rr[keep], cc[keep]
            for d in range(1, int(rng.integers(1, 4))):  # a few pixels thick
                img[np.clip(rr + d, 0, H - 1), cc] = img[rr, cc]
        img[rr, cc] = colour()
    return np.clip(np.round(img * 255), 0, 255).astype(np.uint8)


def perturb_proportions(
    spec: ArticulatedSpec, relative: float, rng: np.random.Generator
) -> ArticulatedSpec:
    """A copy of ``spec`` whose link lengths, widths and explicit offsets are each scaled by
    an independent factor uniform in ``[1 - relative, 1 + relative]`` (model mismatch)."""
    rng = _rng(rng, "perturb_proportions")
    if not 0 <= relative < 1:
        raise ValueError(f"relative mismatch must be in [0, 1), got {relative}")
    links = []
    for link in spec.links:
        f = 1.0 + rng.uniform(-relative, relative, 4)
        upd: dict = {
            "length": link.length * f[0],
            "width_base": link.width_base * f[1],
            "width_tip": link.tip_width * f[2],
        }
        if link.offset is not None:
            upd["offset"] = (link.offset[0] * f[3], link.offset[1] * f[3])
        links.append(link.model_copy(update=upd))
    return ArticulatedSpec.model_validate({**spec.model_dump(), "links": [
        lk.model_dump() for lk in links]})  # fmt: skip


def _lateral_position(quad: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Position across a patch, -1 at its left lateral (edge 0-3), +1 at its right (1-2)."""

    def dist(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        d = q - p
        n = np.hypot(*d)
        if n < 1e-9:
            return np.hypot(xs - p[0], ys - p[1])
        return np.abs(d[0] * (ys - p[1]) - d[1] * (xs - p[0])) / n

    left, right = dist(quad[0], quad[3]), dist(quad[1], quad[2])
    return (left - right) / np.maximum(left + right, 1e-9)


def shade_labels(
    labels: np.ndarray,
    proj: Projection,
    index: int = 0,
    skin_rgb: tuple[int, int, int] = SKIN_RGB,
    shadow: float = 0.72,
    shadow_width: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Skin-shade one label image: returns (rgb float (H, W, 3) in [0, 1], mask (H, W)).

    ``proj`` must be in the label image's pixel coordinates; ``index`` picks its pose.
    """
    H, W = labels.shape
    ys, xs = np.mgrid[0:H, 0:W].astype(float)
    shade = np.zeros((H, W))
    depth = np.full((H, W), -np.inf)
    for link in range(proj.quads.shape[1]):
        m = labels == link
        if not m.any():
            continue
        t = _lateral_position(proj.quads[index, link], xs[m], ys[m])
        cyl = np.sqrt(np.clip(1.0 - t**2, 0.0, 1.0))
        light = 0.78 + 0.22 * abs(proj.facing[index, link])
        tone = 1.0 if proj.front[index, link] else 0.88  # back (dorsal) side a little darker
        shade[m] = tone * light * (0.62 + 0.38 * cyl)
        depth[m] = proj.depth[index, link]
    # contact shadow: farther pixels next to a nearer patch
    near = np.zeros((H, W), dtype=bool)
    pad = shadow_width
    dp = np.pad(depth, pad, constant_values=-np.inf)
    for dy in range(-pad, pad + 1):
        for dx in range(-pad, pad + 1):
            if dx or dy:
                nb = dp[pad + dy : pad + dy + H, pad + dx : pad + dx + W]
                near |= nb > depth + 1e-6
    mask = labels >= 0
    shade = np.where(mask & near, shade * shadow, shade)
    rgb = shade[..., None] * (np.asarray(skin_rgb, dtype=float) / 255.0)
    return rgb, mask


@dataclass(frozen=True)
class SyntheticFrame:
    """One synthetic frame and its ground truth.

    Attributes
    ----------
    image : ndarray (H, W, 3) uint8
        What a camera would deliver.
    joint_angles : ndarray (J,)
        True joint angles (degrees).
    pose : ndarray (2,) or (4,)
        True global pose.
    joints_2d : ndarray (L, 2)
        Image position of each link's base (its joint), in ``link_names`` order.
    tips_2d : ndarray (E, 2)
        Image position of each end effector's tip (fingertips), in ``end_effectors`` order.
    labels : ndarray (H, W) int
        True link ownership of every pixel (-1 background); for evaluation only.
    link_names, end_effectors : tuple of str
    """

    image: np.ndarray
    joint_angles: np.ndarray
    pose: np.ndarray
    joints_2d: np.ndarray
    tips_2d: np.ndarray
    labels: np.ndarray
    link_names: tuple[str, ...]
    end_effectors: tuple[str, ...]

    @property
    def silhouette(self) -> np.ndarray:
        """True silhouette (H, W) bool."""
        return self.labels >= 0


@dataclass(frozen=True)
class SyntheticSequence:
    """A rendered sequence: stacked frames and ground truth (leading axis T)."""

    images: np.ndarray
    joint_angles: np.ndarray
    poses: np.ndarray
    joints_2d: np.ndarray
    tips_2d: np.ndarray
    background: np.ndarray
    link_names: tuple[str, ...]
    end_effectors: tuple[str, ...]
    extra: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return self.images.shape[0]


class SyntheticRenderer:
    """Renders textured frames of one articulated object in front of one background.

    Parameters
    ----------
    spec : ArticulatedSpec
        The tracker's model of the object.
    image_shape : (H, W)
        Frame size (default 240 x 320).
    rng : numpy.random.Generator, optional
        Draws the clutter background (when ``background`` is None) and the mismatch; needed
        when either is random.
    background : ndarray (H, W, 3) uint8, optional
        A fixed background; default a :func:`clutter_background`.
    mismatch : float
        Relative proportion error of the rendered object vs ``spec`` (0 = identical); see
        :func:`perturb_proportions`.
    noise_sigma : float
        Std of additive Gaussian sensor noise, grey levels (0..255).
    blur_sigma : float
        Gaussian blur (pixels) before the noise; 0 = none.
    skin_rgb : (r, g, b)
        Skin colour of a fully lit patch.
    supersample : int
        Render at this factor and average down (anti-aliased borders).
    """

    def __init__(
        self,
        spec: ArticulatedSpec,
        image_shape: tuple[int, int] = DEFAULT_IMAGE_SHAPE,
        *,
        rng: np.random.Generator | None = None,
        background: np.ndarray | None = None,
        mismatch: float = 0.0,
        noise_sigma: float = 3.0,
        blur_sigma: float = 0.0,
        skin_rgb: tuple[int, int, int] = SKIN_RGB,
        supersample: int = 2,
    ) -> None:
        self.image_shape = tuple(int(v) for v in image_shape)
        H, W = self.image_shape
        if background is None:
            background = clutter_background(self.image_shape, _rng(rng, "a random background"))
        background = np.asarray(background)
        if background.shape != (H, W, 3) or background.dtype != np.uint8:
            raise ValueError(
                f"background must be a ({H}, {W}, 3) uint8 image, got {background.shape} "
                f"{background.dtype}"
            )
        if noise_sigma < 0 or blur_sigma < 0:
            raise ValueError("noise_sigma and blur_sigma must be >= 0")
        if int(supersample) < 1:
            raise ValueError(f"supersample must be a positive integer, got {supersample}")
        self.background = background
        self.spec = spec
        self.render_spec = (
            perturb_proportions(spec, mismatch, _rng(rng, "mismatch")) if mismatch else spec
        )
        self.model = ArticulatedModel(self.render_spec)
        self.noise_sigma = float(noise_sigma)
        self.blur_sigma = float(blur_sigma)
        self.skin_rgb = skin_rgb
        self.supersample = int(supersample)

    def _clean(self, proj: Projection) -> np.ndarray:
        """Noise-free float image (H, W, 3) in [0, 1] of pose 0 of ``proj``."""
        H, W = self.image_shape
        s = self.supersample
        # pixel centres of the fine grid: fine = s * coarse + (s - 1) / 2
        off = (s - 1) / 2.0
        fine = Projection(
            quads=proj.quads * s + off,
            front=proj.front,
            depth=proj.depth,
            base=proj.base * s + off,
            tip=proj.tip * s + off,
            facing=proj.facing,
            link_names=proj.link_names,
        )
        labels = render_labels(fine, (H * s, W * s))[0]
        rgb, mask = shade_labels(labels, fine, 0, self.skin_rgb, shadow_width=s)
        bg = np.repeat(np.repeat(self.background / 255.0, s, axis=0), s, axis=1)
        img = np.where(mask[..., None], rgb, bg)
        return img.reshape(H, s, W, s, 3).mean(axis=(1, 3))

    def render(
        self, joint_angles: np.ndarray, pose: np.ndarray, rng: np.random.Generator
    ) -> SyntheticFrame:
        """One frame of the object at ``joint_angles (J,)`` and ``pose (2,) or (4,)``."""
        rng = _rng(rng, "SyntheticRenderer.render")
        q = np.asarray(joint_angles, dtype=float).reshape(-1)
        p = np.asarray(pose, dtype=float).reshape(-1)
        proj = self.model.project(q[None, :], p[None, :])
        img = self._clean(proj)
        if self.blur_sigma > 0:
            img = ndi.gaussian_filter(img, sigma=(self.blur_sigma, self.blur_sigma, 0))
        img = img * 255.0
        if self.noise_sigma > 0:
            img = img + rng.normal(0.0, self.noise_sigma, img.shape)
        image = np.clip(np.round(img), 0, 255).astype(np.uint8)
        return SyntheticFrame(
            image=image,
            joint_angles=q,
            pose=p,
            joints_2d=proj.base[0],
            tips_2d=proj.end_effector_tips[0],
            labels=render_labels(proj, self.image_shape)[0],
            link_names=proj.link_names,
            end_effectors=proj.end_effectors,
        )

    def render_sequence(
        self, joint_angles: np.ndarray, poses: np.ndarray, rng: np.random.Generator
    ) -> SyntheticSequence:
        """Frames for a trajectory: ``joint_angles (T, J)``, ``poses (T, 2|4)`` or one pose."""
        q = np.atleast_2d(np.asarray(joint_angles, dtype=float))
        p = np.asarray(poses, dtype=float)
        p = np.broadcast_to(p, (q.shape[0], p.shape[-1])) if p.ndim == 1 else p
        if p.shape[0] != q.shape[0]:
            raise ValueError(f"poses has {p.shape[0]} rows but joint_angles has {q.shape[0]}")
        frames = [self.render(q[t], p[t], rng) for t in range(q.shape[0])]
        return SyntheticSequence(
            images=np.stack([f.image for f in frames]),
            joint_angles=q.copy(),
            poses=np.array(p),
            joints_2d=np.stack([f.joints_2d for f in frames]),
            tips_2d=np.stack([f.tips_2d for f in frames]),
            background=self.background,
            link_names=frames[0].link_names if frames else self.model.link_names,
            end_effectors=self.model.end_effectors,
        )
