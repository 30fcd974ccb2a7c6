"""hand: articulated cardboard models, the natural-motion model and the hand plug-ins."""

from hand.joints import FINGERS, JOINT_LIMITS, JOINT_NAMES, N_JOINTS

__all__ = ["FINGERS", "JOINT_LIMITS", "JOINT_NAMES", "N_JOINTS"]
