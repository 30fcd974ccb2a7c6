"""The 20-DOF cardboard hand: one :class:`~hand.model.spec.ArticulatedSpec` among others.

Seen along the palm normal, palm facing the camera, fingers pointing up in the image. For a
right hand the thumb is then on the image right. Proportions follow Buchholz, Armstrong &
Goldstein (1992), "Anthropometric data for describing the kinematics of the human hand"
(Ergonomics 35(3)): phalanx lengths as fractions of hand length HL, joint positions in
(HL, HB) with HB the hand breadth. The model origin (where a pose ``[tx, ty]`` puts it) is on
the middle finger's axis, half a hand length from the wrist.

Examples
--------
>>> from hand.model.kinematics import ArticulatedModel
>>> model = ArticulatedModel(cardboard_hand(hand_length=160))
>>> proj = model.project(named_pose("open"), [160, 120])
>>> proj.end_effector_tips.shape
(1, 5, 2)
"""

from __future__ import annotations

import numpy as np

from hand._checks import positive_number
from hand.model.joints import FINGERS, JOINT_LIMITS, JOINT_NAMES, joint_index
from hand.model.spec import ArticulatedSpec, JointSpec, LinkSpec, register_spec

__all__ = [
    "PHALANX_LENGTHS",
    "MCP_POSITIONS",
    "HAND_POSES",
    "cardboard_hand",
    "named_pose",
    "apply_dip_coupling",
    "dip_coupling_residual",
    "DEFAULT_HAND_LENGTH",
]

#: Default hand length HL in pixels (fits a 320x240 frame with margin).
DEFAULT_HAND_LENGTH = 160.0  # pixels; fits a 320x240 frame with margin
BREADTH_RATIO = 0.455  # HB / HL for an average adult (Buchholz et al. 1992: 86 / 189 mm)

#: Phalanx (thumb: metacarpal, proximal, distal) lengths as fractions of HL.
PHALANX_LENGTHS: dict[str, tuple[float, float, float]] = {
    "thumb": (0.251, 0.196, 0.158),
    "index": (0.245, 0.143, 0.097),
    "middle": (0.266, 0.170, 0.108),
    "ring": (0.244, 0.165, 0.107),
    "little": (0.204, 0.117, 0.093),
}
#: MCP (thumb: CMC) joint centres as (along the hand in HL from the wrist, radial in HB).
MCP_POSITIONS: dict[str, tuple[float, float]] = {
    "thumb": (0.073, 0.196),
    "index": (0.447, 0.251),
    "middle": (0.446, 0.0),
    "ring": (0.409, -0.206),
    "little": (0.368, -0.402),
}
# Width at the base of each digit as a fraction of HB, tapering distally.
_BASE_WIDTH = {"thumb": 0.25, "index": 0.21, "middle": 0.22, "ring": 0.205, "little": 0.19}
_TAPER = 0.935  # width ratio tip / base of each phalanx
# In-plane splay of each digit at rest (degrees, positive radially, i.e. towards the thumb),
# and the thumb's proximal / distal rest bends back towards the fingers.
_SPLAY = {"thumb": 30.0, "index": 4.0, "middle": 0.0, "ring": -4.0, "little": -9.0}
_THUMB_BENDS = (-6.0, -4.0)


def cardboard_hand(
    hand_length: float = DEFAULT_HAND_LENGTH,
    hand_breadth: float | None = None,
    *,
    handedness: str = "right",
    thumb_inclination: float = 50.0,
    distal_ratio: float = 1.0,
) -> ArticulatedSpec:
    """The 16-link, 20-joint cardboard hand as an :class:`~hand.model.spec.ArticulatedSpec`.

    Parameters
    ----------
    hand_length : float
        HL, wrist crease to middle fingertip, in pixels (at pose scale 1).
    hand_breadth : float or None
        HB, breadth across the metacarpals; default ``0.455 * hand_length``.
    handedness : {"right", "left"}
        Which hand (palm towards the camera: a right hand has its thumb on the image right).
    thumb_inclination : float
        Angle (degrees) between the thumb's flexion axes and the palm's lateral direction.
        0 would flex the thumb straight towards the camera; with the default the thumb's CMC
        rotation, MCP and IP flexion sweep it across the palm in the image.
    distal_ratio : float
        Length of the four fingers' distal segments relative to :data:`PHALANX_LENGTHS`.
        The table's segments run between joint centres (Buchholz et al. 1992); keypoint
        datasets and detectors mark the fingertip at the end of the skin, further out (on the
        real frames of Ge et al. 2019 the index tip lies 1.37 and the middle tip 1.21 table
        lengths from the DIP). :func:`hand.tracking.keypoint_fit.fit_to_keypoints` fits it.
        ``hand_length`` stays the nominal HL: with a ratio ``r`` the middle finger reaches
        ``(0.99 + 0.108 (r - 1)) HL`` from the wrist (0.99 HL with the table). The thumb's
        distal segment is not scaled (its table length matches the tip).

    Returns
    -------
    ArticulatedSpec
        Links ``palm`` and ``<digit>_<segment>`` (thumb: metacarpal, proximal, distal;
        fingers: proximal, middle, distal); joint order :data:`hand.model.joints.JOINT_NAMES`;
        end effectors the five distal links in :data:`hand.model.joints.FINGERS` order.
    """
    HL = float(hand_length)
    if not np.isfinite(HL) or HL <= 0:
        raise ValueError(f"hand_length must be a positive number of pixels, got {hand_length}")
    HB = BREADTH_RATIO * HL if hand_breadth is None else float(hand_breadth)
    if not np.isfinite(HB) or HB <= 0:
        raise ValueError(f"hand_breadth must be a positive number of pixels, got {hand_breadth}")
    if handedness not in ("right", "left"):
        raise ValueError(f"handedness must be 'right' or 'left', got {handedness!r}")
    distal_ratio = positive_number(distal_ratio, "distal_ratio")
    # The model's lateral axis v points to the image left; the radial (thumb) side of a right
    # hand seen palm-on is the image right, i.e. -v.
    r = -1.0 if handedness == "right" else 1.0
    beta = np.radians(thumb_inclination)
    flex = (0.0, -1.0, 0.0)  # turns u towards w: flexion towards the camera
    abduct = (0.0, 0.0, r)  # turns u towards the radial side
    thumb_flex = (0.0, -float(np.cos(beta)), -r * float(np.sin(beta)))  # towards w and ulnar

    def lim(name: str) -> tuple[float, float]:
        return JOINT_LIMITS[name]

    palm_centre = 0.5 * (MCP_POSITIONS["index"][1] + MCP_POSITIONS["little"][1]) * HB
    palm_len = MCP_POSITIONS["middle"][0] * HL
    links = [
        LinkSpec(
            name="palm",
            length=palm_len,
            width_base=0.80 * HB,
            width_tip=0.85 * HB,
            offset=(-0.5 * HL, r * palm_centre),
        )
    ]
    for f in FINGERS:
        along, radial = MCP_POSITIONS[f]
        seg_names = ("metacarpal", "proximal", "distal") if f == "thumb" else (
            "proximal", "middle", "distal")  # fmt: skip
        width = _BASE_WIDTH[f] * HB
        for k, (seg, frac) in enumerate(zip(seg_names, PHALANX_LENGTHS[f], strict=True)):
            if f == "thumb":
                joints = [
                    [JointSpec(name="thumb_cmc_abd", axis=abduct, limits=lim("thumb_cmc_abd")),
                     JointSpec(name="thumb_cmc_rot", axis=thumb_flex, limits=lim("thumb_cmc_rot"))],
                    [JointSpec(name="thumb_mcp", axis=thumb_flex, limits=lim("thumb_mcp"))],
                    [JointSpec(name="thumb_ip", axis=thumb_flex, limits=lim("thumb_ip"))],
                ][k]  # fmt: skip
                rest = _SPLAY[f] if k == 0 else _THUMB_BENDS[k - 1]
            else:
                joints = [
                    [JointSpec(name=f"{f}_abd", axis=abduct, limits=lim(f"{f}_abd")),
                     JointSpec(name=f"{f}_mcp", axis=flex, limits=lim(f"{f}_mcp"))],
                    [JointSpec(name=f"{f}_pip", axis=flex, limits=lim(f"{f}_pip"))],
                    [JointSpec(name=f"{f}_dip", axis=flex, limits=lim(f"{f}_dip"))],
                ][k]  # fmt: skip
                rest = _SPLAY[f] if k == 0 else 0.0
            if seg == "distal" and f != "thumb":
                frac *= distal_ratio
            links.append(
                LinkSpec(
                    name=f"{f}_{seg}",
                    parent="palm" if k == 0 else f"{f}_{seg_names[k - 1]}",
                    length=frac * HL,
                    width_base=width,
                    width_tip=width * _TAPER,
                    offset=(along * HL, r * (radial * HB - palm_centre)) if k == 0 else None,
                    rest_angle=r * rest,
                    joints=joints,
                )
            )
            width *= _TAPER
    return ArticulatedSpec(
        name=f"cardboard_hand_{handedness}",
        links=links,
        joint_order=JOINT_NAMES,
        end_effectors=tuple(f"{f}_distal" for f in FINGERS),
        description=(
            f"20-DOF cardboard {handedness} hand, HL = {HL:g} px, HB = {HB:g} px, proportions "
            "after Buchholz et al. (1992)"
            + (f", finger distal segments x {distal_ratio:g}" if distal_ratio != 1.0 else "")
            + "; palm towards the camera, fingers up."
        ),
    )


register_spec("hand", cardboard_hand)  # load_spec("hand"): the default hand


def _pose(values: dict[str, float]) -> np.ndarray:
    theta = np.zeros(len(JOINT_NAMES))
    for name, value in values.items():
        theta[joint_index(name)] = value
    return theta


def _fingers(mcp: float, pip: float, dip: float, which: tuple[str, ...]) -> dict[str, float]:
    return {f"{f}_{j}": v for f in which for j, v in (("mcp", mcp), ("pip", pip), ("dip", dip))}


#: A few recognisable hand shapes (degrees, JOINT_NAMES order) for examples and tests.
HAND_POSES: dict[str, np.ndarray] = {
    "open": _pose({}),
    "fist": _pose(
        {
            **_fingers(85.0, 100.0, 65.0, FINGERS[1:]),
            "thumb_cmc_rot": 45.0,
            "thumb_mcp": 20.0,
            "thumb_ip": 20.0,
        }
    ),
    "pinch": _pose(  # thumb tip on the index tip (fitted numerically)
        {
            "index_mcp": 40.0,
            "index_pip": 45.0,
            "index_dip": 30.0,
            **_fingers(25.0, 30.0, 20.0, ("middle", "ring", "little")),
            "thumb_cmc_rot": 56.5,
            "thumb_cmc_abd": 22.7,
            "thumb_mcp": -4.6,
            "thumb_ip": -9.3,
        }
    ),
    "spread": _pose(
        {
            "index_abd": 15.0,
            "ring_abd": -12.0,
            "little_abd": -25.0,
            "thumb_cmc_abd": 25.0,
        }
    ),
    "point": _pose(
        {
            **_fingers(85.0, 100.0, 65.0, ("middle", "ring", "little")),
            "thumb_cmc_rot": 55.0,
            "thumb_mcp": 40.0,
            "thumb_ip": 40.0,
        }
    ),
}


def named_pose(name: str) -> np.ndarray:
    """A copy of the joint angles (20,) of one of :data:`HAND_POSES`."""
    try:
        return HAND_POSES[name].copy()
    except KeyError:
        raise KeyError(f"unknown hand pose {name!r}; known: {', '.join(HAND_POSES)}") from None


_PIP = np.array([joint_index(f"{f}_pip") for f in FINGERS[1:]])
_DIP = np.array([joint_index(f"{f}_dip") for f in FINGERS[1:]])


def _check_theta(theta: np.ndarray) -> np.ndarray:
    theta = np.asarray(theta, dtype=float)
    if theta.shape[-1:] != (len(JOINT_NAMES),):
        raise ValueError(
            f"joint angles must have {len(JOINT_NAMES)} columns (JOINT_NAMES), got {theta.shape}"
        )
    return theta


def apply_dip_coupling(theta: np.ndarray, ratio: float = 2.0 / 3.0) -> np.ndarray:
    """Joint angles with each finger's DIP set to ``ratio * PIP`` (the natural coupling).

    Parameters
    ----------
    theta : ndarray, shape (..., 20)
        Degrees, :data:`hand.model.joints.JOINT_NAMES` order. Not modified.
    ratio : float
        DIP / PIP ratio (2/3 after Rijpkema & Girard 1991).
    """
    out = _check_theta(theta).copy()
    out[..., _DIP] = ratio * out[..., _PIP]
    return out


def dip_coupling_residual(theta: np.ndarray, ratio: float = 2.0 / 3.0) -> np.ndarray:
    """``DIP - ratio * PIP`` per finger (index, middle, ring, little), shape (..., 4)."""
    theta = _check_theta(theta)
    return theta[..., _DIP] - ratio * theta[..., _PIP]
