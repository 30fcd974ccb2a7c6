"""A skin-colour model learned from one frame: histograms of skin and of the background.

Fixed skin-colour boxes fail on real footage: a cluttered background has skin-like colours
(wood, cardboard, faces) and the lighting shifts the hand's own colour. Following Jones &
Rehg ("Statistical color models with application to skin detection", IJCV 2002), this model
learns two chroma histograms (YCbCr ``Cb, Cr``) from a frame where the hand is known, one of
the hand's pixels and one of the background's, and classifies a pixel by the log ratio of
the two. The hand's pixels are given by a mask (for example the model fitted to the first
frame's keypoints, rendered); pixels beyond the wrist (the forearm, also skin) can be left
out of both samples with ``ignore``.

Examples
--------
>>> import numpy as np
>>> frame = np.zeros((40, 40, 3)); frame[:] = (0.2, 0.4, 0.6)
>>> frame[10:30, 10:30] = (0.85, 0.6, 0.5)
>>> hand = np.zeros((40, 40), bool); hand[10:30, 10:30] = True
>>> skin = SkinColourModel.learn(frame, hand)
>>> bool(skin.log_ratio(frame)[20, 20] > 0), bool(skin.log_ratio(frame)[2, 2] < 0)
(True, True)
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi
from skimage import color

__all__ = ["SkinColourModel"]


def _bins(image: np.ndarray, n_bins: int) -> np.ndarray:
    """Histogram cell of every pixel from its YCbCr chroma, ``(H, W)`` int."""
    ycc = color.rgb2ycbcr(image)  # Cb, Cr in [16, 240]
    scale = n_bins / 225.0
    cb = np.clip(((ycc[..., 1] - 16.0) * scale).astype(int), 0, n_bins - 1)
    cr = np.clip(((ycc[..., 2] - 16.0) * scale).astype(int), 0, n_bins - 1)
    return cb * n_bins + cr


class SkinColourModel:
    """Log ratio of the skin and background chroma histograms.

    Parameters
    ----------
    log_ratio_table : ndarray (n_bins * n_bins,)
        ``log h_skin(c) - log h_background(c)`` per chroma cell.
    n_bins : int
        Cells per chroma axis.
    """

    def __init__(self, log_ratio_table: np.ndarray, n_bins: int) -> None:
        table = np.asarray(log_ratio_table, dtype=float)
        if table.shape != (n_bins * n_bins,):
            raise ValueError(
                f"log_ratio_table must have {n_bins * n_bins} cells, got {table.shape}"
            )
        self.table = table
        self.n_bins = int(n_bins)

    @classmethod
    def learn(
        cls,
        image: np.ndarray,
        hand: np.ndarray,
        *,
        ignore: np.ndarray | None = None,
        margin_px: int = 12,
        erode_px: int = 3,
        n_bins: int = 32,
        pseudo_count: float = 0.5,
    ) -> SkinColourModel:
        """Learn from one RGB frame (float in [0, 1]) and the hand's mask in it.

        Parameters
        ----------
        image : ndarray (H, W, 3)
        hand : ndarray (H, W) bool
            The hand's pixels; eroded by ``erode_px`` for the skin sample (the mask's border
            is uncertain) and dilated by ``margin_px`` to leave a gap before the background.
        ignore : ndarray (H, W) bool, optional
            Pixels in neither sample (the forearm).
        n_bins, pseudo_count
            Histogram cells per chroma axis and the count added to every cell.
        """
        img = np.asarray(image, dtype=float)
        hand = np.asarray(hand, dtype=bool)
        if img.ndim != 3 or img.shape[2] != 3:
            raise ValueError(f"image must be RGB (H, W, 3), got shape {img.shape}")
        if hand.shape != img.shape[:2]:
            raise ValueError(f"hand mask has shape {hand.shape}, the image {img.shape[:2]}")
        keep = np.ones(hand.shape, bool) if ignore is None else ~np.asarray(ignore, bool)
        skin = (ndi.binary_erosion(hand, iterations=erode_px) if erode_px else hand) & keep
        background = ~ndi.binary_dilation(hand, iterations=max(margin_px, 1)) & keep
        if skin.sum() < 50 or background.sum() < 50:
            raise ValueError(
                f"too few pixels to learn skin colour ({int(skin.sum())} hand, "
                f"{int(background.sum())} background; need 50 of each)"
            )
        cells = _bins(img, n_bins)
        h_skin = np.bincount(cells[skin], minlength=n_bins * n_bins) + pseudo_count
        h_back = np.bincount(cells[background], minlength=n_bins * n_bins) + pseudo_count
        table = np.log(h_skin / h_skin.sum()) - np.log(h_back / h_back.sum())
        return cls(table, n_bins)

    def log_ratio(self, image: np.ndarray) -> np.ndarray:
        """Per pixel ``log p(c | skin) - log p(c | background)``, ``(H, W)``."""
        img = np.asarray(image, dtype=float)
        if img.ndim != 3 or img.shape[2] != 3:
            raise ValueError(f"image must be RGB (H, W, 3), got shape {img.shape}")
        return self.table[_bins(img, self.n_bins)]
