"""From a camera frame to what the likelihoods see: an edge map and a foreground silhouette.

The same :class:`ObservationPipeline` serves synthetic and real frames; the tracker never
sees anything else. Edges come from scikit-image's Canny detector; the foreground from one of
several configurable segmentations:

``"skin"``
    Skin-colour thresholds on the chroma channels of YCbCr (RGB frames only). The default
    box ``Cb in [77, 127], Cr in [133, 173]`` is the classic one of Chai & Ngan (1999).
``"hsv"``
    Skin-colour thresholds on hue (wrapping through red), saturation and value.
``"background"``
    Background subtraction: pixels whose largest channel difference to a given background
    image exceeds ``background_threshold`` (grey or RGB frames).
``"otsu"``
    Grey-level threshold by Otsu's method, foreground brighter (or darker) than the rest.
``"learned"``
    A :class:`~hand.model.skin.SkinColourModel` learned from a frame where the hand is
    known (histograms of skin and background chroma; real footage with skin-like
    backgrounds), thresholded at ``learned_threshold`` after a ``learned_blur`` smoothing.
``"none"``
    An empty silhouette (edge-only tracking).

The raw mask is cleaned by a binary opening and closing with a disk of radius
``morph_radius``, hole filling, and removal of connected regions smaller than
``min_region`` pixels; with ``largest_region`` only the largest region is kept (one hand
in the frame). With ``edge_band > 0`` only the edges within that many pixels of the
silhouette are kept, which removes the texture of a cluttered background and keeps the
hand's outline and its inner contours.

Examples
--------
>>> frame = np.zeros((60, 80, 3), np.uint8); frame[20:40, 30:50] = (222, 170, 138)
>>> obs = ObservationPipeline().process(frame)  # the opening rounds the square's corners
>>> obs.image_shape, int(obs.silhouette.sum()), bool(obs.edges.any())
((60, 80), 396, True)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage as ndi
from skimage import color, feature, filters, morphology

from hand.model.skin import SkinColourModel

__all__ = ["Observation", "ObservationPipeline", "SEGMENTATIONS"]

#: The foreground segmentation methods of :class:`ObservationPipeline`.
SEGMENTATIONS = ("skin", "hsv", "background", "otsu", "learned", "none")


@dataclass
class Observation:
    """What the likelihoods receive for one frame.

    Attributes
    ----------
    edges : ndarray (H, W) bool
        Edge pixels (Canny).
    silhouette : ndarray (H, W) bool
        Foreground pixels.
    image_shape : (H, W)
    cache : dict
        Scratch space where likelihoods may memoise per-frame precomputations (distance
        transforms, filtered edge maps, ...); empty when the observation is made.
    grey : ndarray (H, W) float32 or None
        The grey-level frame in [0, 1] the edges were found in, in single precision (kept
        for display; no likelihood reads it, and a 300-frame sequence would otherwise hold
        176 MB of it at 320x240).
    keypoints : ndarray (21, 2) or None
        Keypoints found in the frame by a detector (``u, v`` pixels in
        :data:`hand.model.keypoints.KEYPOINT_NAMES` order; NaN rows not found), read by
        :class:`hand.tracking.keypoint_terms.KeypointLikelihood`; ``None``: no detector or no
        hand found.
    """

    edges: np.ndarray
    silhouette: np.ndarray
    image_shape: tuple[int, int]
    cache: dict = field(default_factory=dict)
    grey: np.ndarray | None = None
    keypoints: np.ndarray | None = None


def _as_float_image(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[..., :3]  # drop alpha
    if not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
        raise ValueError(
            f"image must be grey (H, W) or colour (H, W, 3|4), got shape {np.shape(image)}"
        )
    if img.dtype == np.uint8:
        return img.astype(float) / 255.0
    if img.dtype == np.uint16:
        return img.astype(float) / 65535.0
    if np.issubdtype(img.dtype, np.floating):
        if not np.all(np.isfinite(img)):
            raise ValueError("image contains NaN or infinite values")
        if img.min() < 0 or img.max() > 1:
            raise ValueError(
                "a float image must have values in [0, 1] "
                f"(got {img.min():g}..{img.max():g}); pass uint8 for 0..255"
            )
        return img.astype(float)
    raise TypeError(f"image dtype must be uint8, uint16 or float in [0, 1], got {img.dtype}")


class ObservationPipeline:
    """Turns any RGB or grey frame into an :class:`Observation`.

    Parameters
    ----------
    edge_sigma : float
        Gaussian smoothing of the Canny detector (pixels).
    low_threshold, high_threshold : float
        Canny hysteresis thresholds on the gradient magnitude of the grey image in [0, 1]
        (or quantiles of it when ``use_quantiles``).
    use_quantiles : bool
        Interpret the thresholds as quantiles of the gradient magnitude.
    edge_channels : {"rgb", "grey"}
        ``"rgb"``: run Canny on each colour channel and keep an edge found in any (catches
        boundaries with colour but little brightness contrast); ``"grey"``: on the grey image
        only. Grey frames always use the grey image.
    segmentation : {"skin", "hsv", "background", "otsu", "learned", "none"}
        Foreground segmentation (see the module notes).
    skin_cb, skin_cr : (min, max)
        YCbCr chroma box for ``"skin"`` (0..255 scale).
    skin_hue, skin_saturation, skin_value : (min, max)
        HSV box for ``"hsv"`` (all in [0, 1]; ``skin_hue`` may wrap, e.g. ``(0.9, 0.14)``).
    background : ndarray, optional
        Background image (same shape as the frames) for ``"background"``.
    background_threshold : float
        Largest per-channel difference (in [0, 1]) still counted as background.
    otsu_foreground : {"bright", "dark"}
        Which side of Otsu's threshold is foreground.
    morph_radius : int
        Disk radius of the opening / closing (0 disables them).
    fill_holes : bool
        Fill holes in the foreground.
    min_region : int
        Remove foreground regions smaller than this many pixels.
    skin_model : SkinColourModel, optional
        The learned colour model for ``"learned"``.
    learned_threshold, learned_blur : float
        Log-ratio threshold and Gaussian smoothing (pixels) of ``"learned"``.
    largest_region : bool
        Keep only the largest foreground region.
    edge_band : int
        Keep only edges within this many pixels of the silhouette (0: all edges).
    """

    def __init__(
        self,
        *,
        edge_sigma: float = 1.5,
        low_threshold: float = 0.03,
        high_threshold: float = 0.08,
        use_quantiles: bool = False,
        edge_channels: str = "rgb",
        segmentation: str = "skin",
        skin_cb: tuple[float, float] = (77.0, 127.0),
        skin_cr: tuple[float, float] = (133.0, 173.0),
        skin_hue: tuple[float, float] = (0.92, 0.14),
        skin_saturation: tuple[float, float] = (0.15, 0.75),
        skin_value: tuple[float, float] = (0.2, 1.0),
        background: np.ndarray | None = None,
        background_threshold: float = 0.12,
        otsu_foreground: str = "bright",
        morph_radius: int = 1,
        fill_holes: bool = True,
        min_region: int = 30,
        skin_model: SkinColourModel | None = None,
        learned_threshold: float = 0.0,
        learned_blur: float = 1.5,
        largest_region: bool = False,
        edge_band: int = 0,
    ) -> None:
        if segmentation not in SEGMENTATIONS:
            raise ValueError(
                f"segmentation must be one of {', '.join(SEGMENTATIONS)}, got {segmentation!r}"
            )
        if edge_sigma < 0:
            raise ValueError(f"edge_sigma must be >= 0, got {edge_sigma}")
        if low_threshold > high_threshold:
            raise ValueError(
                f"low_threshold ({low_threshold}) must not exceed high_threshold ({high_threshold})"
            )
        if edge_channels not in ("rgb", "grey"):
            raise ValueError(f"edge_channels must be 'rgb' or 'grey', got {edge_channels!r}")
        if segmentation == "learned" and skin_model is None:
            raise ValueError(
                "segmentation='learned' needs a skin_model (hand.model.skin.SkinColourModel)"
            )
        if edge_band < 0:
            raise ValueError(f"edge_band must be >= 0, got {edge_band}")
        if segmentation == "background" and background is None:
            raise ValueError("segmentation='background' needs a background image")
        if otsu_foreground not in ("bright", "dark"):
            raise ValueError(f"otsu_foreground must be 'bright' or 'dark', got {otsu_foreground!r}")
        boxes = {"skin_cb": skin_cb, "skin_cr": skin_cr, "skin_saturation": skin_saturation,
                 "skin_value": skin_value}  # fmt: skip
        for name, box in boxes.items():
            if len(box) != 2 or box[0] > box[1]:
                raise ValueError(f"{name} must be (min, max) with min <= max, got {box}")
        self.edge_sigma = float(edge_sigma)
        self.low_threshold = float(low_threshold)
        self.high_threshold = float(high_threshold)
        self.use_quantiles = bool(use_quantiles)
        self.edge_channels = edge_channels
        self.segmentation = segmentation
        self.skin_cb, self.skin_cr = tuple(skin_cb), tuple(skin_cr)
        self.skin_hue = tuple(skin_hue)
        self.skin_saturation, self.skin_value = tuple(skin_saturation), tuple(skin_value)
        self.background = None if background is None else _as_float_image(background)
        self.background_threshold = float(background_threshold)
        self.otsu_foreground = otsu_foreground
        self.morph_radius = int(morph_radius)
        self.fill_holes = bool(fill_holes)
        self.min_region = int(min_region)
        self.skin_model = skin_model
        self.learned_threshold = float(learned_threshold)
        self.learned_blur = float(learned_blur)
        self.largest_region = bool(largest_region)
        self.edge_band = int(edge_band)

    # ------------------------------------------------------------------ parts
    def edges(self, image: np.ndarray) -> np.ndarray:
        """Canny edge map (H, W) bool of a grey or RGB float image in [0, 1]."""
        if image.ndim == 3 and self.edge_channels == "grey":
            image = color.rgb2gray(image)
        channels = [image] if image.ndim == 2 else [image[..., c] for c in range(3)]
        out = np.zeros(image.shape[:2], dtype=bool)
        for ch in channels:
            out |= feature.canny(
                ch,
                sigma=self.edge_sigma,
                low_threshold=self.low_threshold,
                high_threshold=self.high_threshold,
                use_quantiles=self.use_quantiles,
            )
        return out

    def raw_foreground(self, image: np.ndarray) -> np.ndarray:
        """The segmentation's mask before clean-up, (H, W) bool; ``image`` float in [0, 1]."""
        mode = self.segmentation
        if mode == "none":
            return np.zeros(image.shape[:2], dtype=bool)
        if mode in ("skin", "hsv", "learned") and image.ndim != 3:
            raise ValueError(
                f"segmentation={mode!r} needs a colour (H, W, 3) frame; for grey frames use "
                "'background' or 'otsu'"
            )
        if mode == "skin":
            ycc = color.rgb2ycbcr(image)
            cb, cr = ycc[..., 1], ycc[..., 2]
            return (
                (cb >= self.skin_cb[0]) & (cb <= self.skin_cb[1])
                & (cr >= self.skin_cr[0]) & (cr <= self.skin_cr[1])
            )  # fmt: skip
        if mode == "learned":
            ratio = self.skin_model.log_ratio(image)
            if self.learned_blur > 0:
                ratio = ndi.gaussian_filter(ratio, self.learned_blur)
            return ratio > self.learned_threshold
        if mode == "hsv":
            hsv = color.rgb2hsv(image)
            h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
            h0, h1 = self.skin_hue
            hue_ok = (h >= h0) & (h <= h1) if h0 <= h1 else (h >= h0) | (h <= h1)
            return (
                hue_ok
                & (s >= self.skin_saturation[0]) & (s <= self.skin_saturation[1])
                & (v >= self.skin_value[0]) & (v <= self.skin_value[1])
            )  # fmt: skip
        if mode == "background":
            bg = self.background
            if bg.shape[:2] != image.shape[:2]:
                raise ValueError(
                    f"background has shape {bg.shape[:2]} but the frame is {image.shape[:2]}"
                )
            a = image if image.ndim == 3 else image[..., None]
            b = bg if bg.ndim == 3 else bg[..., None]
            if a.shape[2] != b.shape[2]:  # grey frame vs colour background or vice versa
                a = a.mean(axis=2, keepdims=True)
                b = b.mean(axis=2, keepdims=True)
            return np.abs(a - b).max(axis=2) > self.background_threshold
        grey = color.rgb2gray(image) if image.ndim == 3 else image
        if np.ptp(grey) == 0:
            return np.zeros(grey.shape, dtype=bool)
        t = filters.threshold_otsu(grey)
        return grey > t if self.otsu_foreground == "bright" else grey < t

    def clean(self, mask: np.ndarray) -> np.ndarray:
        """Morphological clean-up of a foreground mask (see the class parameters)."""
        if self.morph_radius > 0:
            disk = morphology.disk(self.morph_radius)
            mask = ndi.binary_opening(mask, structure=disk)
            mask = ndi.binary_closing(mask, structure=disk, border_value=0)
        if self.fill_holes:
            mask = ndi.binary_fill_holes(mask)
        if (self.min_region > 1 or self.largest_region) and mask.any():
            lab, n = ndi.label(mask)
            sizes = np.bincount(lab.ravel())
            keep = sizes >= max(self.min_region, 1)
            if self.largest_region:
                keep &= sizes == sizes[1:].max()
            keep[0] = False
            mask = keep[lab]
        return mask.astype(bool)

    def silhouette(self, image: np.ndarray) -> np.ndarray:
        """Cleaned foreground (H, W) bool of a float image in [0, 1]."""
        return self.clean(self.raw_foreground(image))

    # ------------------------------------------------------------------ main entry
    def process(self, image: np.ndarray) -> Observation:
        """Edges and silhouette of one frame.

        Parameters
        ----------
        image : ndarray
            ``(H, W)`` grey or ``(H, W, 3|4)`` colour; uint8, uint16 or float in [0, 1].

        Returns
        -------
        Observation
        """
        img = _as_float_image(image)
        grey = color.rgb2gray(img) if img.ndim == 3 else img
        silhouette = self.silhouette(img)
        edges = self.edges(img)
        if self.edge_band > 0:
            edges &= ndi.binary_dilation(silhouette, iterations=self.edge_band)
        return Observation(
            edges=edges,
            silhouette=silhouette,
            image_shape=(int(img.shape[0]), int(img.shape[1])),
            grey=grey.astype(np.float32),
        )
