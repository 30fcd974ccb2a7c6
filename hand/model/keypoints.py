"""The 21 standard hand keypoints of the cardboard model, for scoring against 2-D ground truth.

Datasets and detectors (MediaPipe Hands, the real-world set of Ge et al. 2019, FreiHAND...)
describe a hand by 21 points: the wrist, then four points per digit from the palm outwards.
The cardboard model's joints map to them as follows (``<digit>`` is one of
:data:`hand.model.joints.FINGERS`):

=====================  ===================================================================
keypoint               model point
=====================  ===================================================================
``wrist``              the middle of the palm patch's base (the wrist crease)
``thumb_mcp``          the base of ``thumb_metacarpal`` (the thumb's CMC joint; datasets
                       name the thumb's first point ``mcp`` by analogy with the fingers)
``thumb_pip``          the base of ``thumb_proximal`` (the thumb's MCP joint)
``thumb_dip``          the base of ``thumb_distal`` (the thumb's IP joint)
``thumb_tip``          the tip of ``thumb_distal``
``<finger>_mcp``       the base of ``<finger>_proximal``
``<finger>_pip``       the base of ``<finger>_middle``
``<finger>_dip``       the base of ``<finger>_distal``
``<finger>_tip``       the tip of ``<finger>_distal``
=====================  ===================================================================

Examples
--------
>>> from hand.model.cardboard import cardboard_hand, named_pose
>>> from hand.model.kinematics import ArticulatedModel
>>> model = ArticulatedModel(cardboard_hand(hand_length=160))
>>> model_keypoints(model.project(named_pose("open"), [160, 120])).shape
(1, 21, 2)
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from hand.model.joints import FINGERS
from hand.model.kinematics import Projection

__all__ = ["KEYPOINT_NAMES", "TIP_KEYPOINTS", "keypoint_columns", "model_keypoints"]

_SEGMENTS = {
    "thumb": ("metacarpal", "proximal", "distal"),
    **{f: ("proximal", "middle", "distal") for f in FINGERS[1:]},
}
#: The 21 keypoint names in the usual order (wrist, then thumb to little, palm outwards).
KEYPOINT_NAMES: tuple[str, ...] = ("wrist",) + tuple(
    f"{f}_{p}" for f in FINGERS for p in ("mcp", "pip", "dip", "tip")
)
#: Indices of the five fingertips in :data:`KEYPOINT_NAMES`.
TIP_KEYPOINTS: tuple[int, ...] = tuple(KEYPOINT_NAMES.index(f"{f}_tip") for f in FINGERS)


def keypoint_columns() -> list[str]:
    """The CSV columns of 21 keypoints: ``wrist_u, wrist_v, thumb_mcp_u, ...``."""
    return [f"{name}_{axis}" for name in KEYPOINT_NAMES for axis in ("u", "v")]


@lru_cache(maxsize=8)
def _link_rows(link_names: tuple[str, ...]) -> tuple[int, np.ndarray, np.ndarray]:
    """The palm's link index and, per keypoint after the wrist, the link index and whether
    its tip (True) or its base (False)."""
    names = ["palm"] + [f"{f}_{s}" for f in FINGERS for s in (*_SEGMENTS[f], _SEGMENTS[f][-1])]
    missing = [n for n in dict.fromkeys(names) if n not in link_names]
    if missing:
        raise ValueError(
            f"the projection has no link {missing[0]!r}: keypoints need the cardboard hand's "
            "links (palm and <digit>_<segment>)"
        )
    rows = np.array([link_names.index(n) for n in names[1:]])
    tips = np.arange(len(rows)) % 4 == 3  # four points per digit, the last its tip
    return link_names.index("palm"), rows, tips


def model_keypoints(projection: Projection) -> np.ndarray:
    """The 21 keypoints (u right, v down, pixels) of every projected hand.

    Parameters
    ----------
    projection : Projection
        Of a cardboard hand (:func:`hand.model.cardboard.cardboard_hand`), N poses.

    Returns
    -------
    ndarray, shape (N, 21, 2)
        In :data:`KEYPOINT_NAMES` order.
    """
    palm, links, tips = _link_rows(tuple(projection.link_names))
    base = np.asarray(projection.base)
    tip = np.asarray(projection.tip)
    quads = np.asarray(projection.quads)
    wrist = 0.5 * (quads[:, palm, 0] + quads[:, palm, 1])  # middle of the palm's base edge
    joints = np.where(tips[None, :, None], tip[:, links], base[:, links])
    return np.concatenate([wrist[:, None, :], joints], axis=1)
