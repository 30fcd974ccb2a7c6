"""The tracked object and its natural-motion model, built from an experiment's config.

:func:`build_object` gives the object's spec, its articulated model and its length (the
scale of the loss threshold); :func:`load_motion_model` the natural-motion model of
``config.motion_model`` (cached per process: it is read-only). Both are ingredients of an
:class:`experiments.scene.Scene`.
"""

from __future__ import annotations

import numpy as np

from experiments.config import ExperimentConfig, MotionModelConfig, ObjectConfig
from experiments.errors import SequenceError
from experiments.loading import resolve_package_path
from hand.model.cardboard import cardboard_hand
from hand.model.kinematics import ArticulatedModel
from hand.model.spec import ArticulatedSpec, load_spec
from hand.motion.natural_motion import NaturalMotionModel

__all__ = ["build_object", "hand_spec", "load_motion_model"]

_MOTION: dict[str, NaturalMotionModel] = {}


def hand_spec(obj: ObjectConfig, handedness: str) -> ArticulatedSpec:
    """The cardboard hand ``obj`` describes (length, breadth, distal ratio: the table's
    when unset), as a ``handedness`` hand."""
    return cardboard_hand(
        obj.hand_length, obj.hand_breadth, handedness=handedness,
        distal_ratio=obj.distal_ratio or 1.0,
    )  # fmt: skip


def build_object(obj: ObjectConfig) -> tuple[ArticulatedSpec, ArticulatedModel, float]:
    """The object's spec, its :class:`hand.model.kinematics.ArticulatedModel` and its length (px).

    The length is the hand length HL for the hand; for another spec, the largest distance
    from the model origin to an end effector's tip at zero joint angles (the loss threshold
    of the metrics is a fraction of it).

    Raises
    ------
    SequenceError
        For a spec without end effectors (the metrics need them).
    """
    if obj.kind == "hand":
        side = "right" if obj.handedness == "auto" else obj.handedness
        spec = hand_spec(obj, side)
        return spec, ArticulatedModel(spec), float(obj.hand_length)
    spec = load_spec(resolve_package_path(str(obj.path)))
    model = ArticulatedModel(spec)
    if not model.end_effectors:
        raise SequenceError(
            f"object spec {obj.path}: field 'end_effectors' is empty; the metrics need them"
        )
    proj = model.project(np.zeros((1, len(model.joint_names))), np.zeros((1, 2)))
    tips = np.asarray(proj.end_effector_tips)[0]
    return spec, model, float(np.linalg.norm(tips, axis=1).max())


def load_motion_model(config: ExperimentConfig | MotionModelConfig) -> NaturalMotionModel:
    """The natural-motion model of ``config`` (an experiment's ``motion_model``, or a
    ``motion_model`` section itself: a shipped model or a file), cached per process."""
    mm = config if isinstance(config, MotionModelConfig) else config.motion_model
    key = f"{mm.source}:{mm.name}:{mm.path}"
    if key not in _MOTION:
        if mm.source == "shipped":
            _MOTION[key] = NaturalMotionModel.shipped(mm.name)
        else:
            _MOTION[key] = NaturalMotionModel.load(resolve_package_path(str(mm.path)))
    return _MOTION[key]
