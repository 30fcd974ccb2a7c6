"""The 20-joint hand layout shared by every part of handsmc.

Angles are in degrees, flexion positive. The column order of :data:`JOINT_NAMES` is the
order used everywhere: trajectories, the configuration-space model, tracker states and CSV
headers. Abduction is positive towards the thumb (radial) side.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "FINGERS",
    "JOINT_NAMES",
    "JOINT_LIMITS",
    "FLEXION_JOINTS",
    "N_JOINTS",
    "joint_index",
    "clip_to_limits",
]

#: The five fingers, thumb first (the order of the joint blocks).
FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")

#: The 20 joint names, in the column order used everywhere (degrees, flexion positive).
JOINT_NAMES: tuple[str, ...] = (
    "thumb_cmc_rot", "thumb_cmc_abd", "thumb_mcp", "thumb_ip",
    "index_mcp", "index_abd", "index_pip", "index_dip",
    "middle_mcp", "middle_abd", "middle_pip", "middle_dip",
    "ring_mcp", "ring_abd", "ring_pip", "ring_dip",
    "little_mcp", "little_abd", "little_pip", "little_dip",
)  # fmt: skip

#: Number of joints (20).
N_JOINTS: int = len(JOINT_NAMES)

#: Static limits (degrees): anatomical ranges widened to hold nearly all of the real CyberGlove
#: recordings (uncalibrated gloves read MCP flexion past 90 deg); the few values beyond them
#: (e.g. ring MCP above 120 deg) are clipped and counted on loading.
JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "thumb_cmc_rot": (-20.0, 140.0),
    "thumb_cmc_abd": (-30.0, 30.0),
    "thumb_mcp": (-20.0, 60.0),
    "thumb_ip": (-45.0, 90.0),
    **{
        f"{f}_{j}": lim
        for f in FINGERS[1:]
        for j, lim in (
            ("mcp", (-30.0, 120.0)),
            ("abd", (-30.0, 30.0)),
            ("pip", (-10.0, 120.0)),
            ("dip", (-10.0, 90.0)),
        )
    },
}

#: The flexion joints (every joint but the abductions and the thumb CMC rotation).
FLEXION_JOINTS: tuple[str, ...] = tuple(
    n for n in JOINT_NAMES if not n.endswith("_abd") and n != "thumb_cmc_rot"
)


def joint_index(name: str) -> int:
    """Column of joint ``name`` in :data:`JOINT_NAMES`; a clear error for unknown names."""
    try:
        return JOINT_NAMES.index(name)
    except ValueError:
        known = ", ".join(JOINT_NAMES)
        raise KeyError(f"unknown joint {name!r}; expected one of {known}") from None


def limits_array() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper limits as two ``(20,)`` arrays in :data:`JOINT_NAMES` order."""
    lo = np.array([JOINT_LIMITS[n][0] for n in JOINT_NAMES])
    hi = np.array([JOINT_LIMITS[n][1] for n in JOINT_NAMES])
    return lo, hi


def clip_to_limits(theta: np.ndarray) -> np.ndarray:
    """Clip ``(..., 20)`` joint angles (degrees) to the static limits."""
    theta = np.asarray(theta, dtype=float)
    if theta.shape[-1] != N_JOINTS:
        raise ValueError(f"theta must have {N_JOINTS} columns (one per joint), got {theta.shape}")
    lo, hi = limits_array()
    return np.clip(theta, lo, hi)
