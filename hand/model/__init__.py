"""The articulated model: specs, kinematics, the cardboard hand, rendering and observations.

Nothing here knows about tracking: these modules turn a spec and joint angles into
projected patches, images and the edge/silhouette observations computed from images.
"""

# the cardboard hand registers itself with hand.model.spec.load_spec as "hand"
from hand.model import cardboard as _cardboard  # noqa: F401
