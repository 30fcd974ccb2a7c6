"""What every run of an experiment shares: the object, its motion model and the sequence.

:func:`build_scene` builds, once, from the ``object``, ``motion_model`` and ``sequence``
sections of a config: the object's spec, its articulated model, its length (the scale of the
loss threshold), the natural-motion model and the sequence (frames, observations, truth).
The runner, the overlay animations and the report take the :class:`Scene` instead of
rebuilding these.

:func:`cached_scene` keeps the scenes of the last two configs of the process (every method
of an experiment, and every seed, sees the same scene, so the frames are rendered and
processed once; forked pool workers inherit the parent's).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from experiments.config import ExperimentConfig
from experiments.loading import config_hash
from experiments.metrics import loss_threshold_px
from experiments.objects import build_object, load_motion_model
from experiments.sequences import FrameSequence, load_sequence
from hand.model.kinematics import ArticulatedModel
from hand.model.spec import ArticulatedSpec
from hand.motion.natural_motion import NaturalMotionModel

__all__ = ["Scene", "build_scene", "cached_scene", "scene_key", "MAX_CACHED_SCENES"]

#: How many scenes :func:`cached_scene` keeps per process.
MAX_CACHED_SCENES: int = 2


@dataclass(frozen=True, eq=False)
class Scene:
    """The object, its motion model and the sequence of one experiment (built once).

    Attributes
    ----------
    config
        The config it was built from (only ``object``, ``motion_model`` and ``sequence``
        matter: :func:`scene_key`).
    spec
        The object's :class:`hand.model.spec.ArticulatedSpec`.
    model
        Its :class:`hand.model.kinematics.ArticulatedModel`.
    hand_length
        The object's length in pixels at scale 1 (the hand length HL for the hand).
    sequence
        The frames, their observations and the truth.
    """

    config: ExperimentConfig
    spec: ArticulatedSpec
    model: ArticulatedModel
    hand_length: float
    sequence: FrameSequence

    @cached_property
    def motion_model(self) -> NaturalMotionModel:
        """The natural-motion model of ``config.motion_model`` (loaded on first use).

        Loaded lazily: a config whose methods all track joint angles never needs it, and
        its file need not exist then.
        """
        return load_motion_model(self.config)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The object's joints, in the model's order."""
        return tuple(self.model.joint_names)

    @property
    def hand_length_px(self) -> float:
        """The object's length in the frames (``hand_length`` times the initial scale)."""
        return self.hand_length * self.sequence.scale

    def sequence_info(self, config: ExperimentConfig | None = None) -> dict[str, Any]:
        """What the runs' records and the report say about the sequence (JSON-able).

        ``config`` is the run's (its ``metrics`` set the loss threshold; default: the
        scene's own config).
        """
        config = self.config if config is None else config
        seq = self.sequence
        m = config.metrics
        hl_px = self.hand_length_px
        return {
            "name": seq.name,
            "source": config.sequence.source,
            "n_frames": seq.n_frames,
            "hand_length_px": hl_px,
            "threshold_px": loss_threshold_px(hl_px, m.lost_fraction),
            "lost_fraction": m.lost_fraction,
            "lost_run": m.lost_run,
            "has_truth": seq.truth_angles is not None,
            "has_tip_truth": seq.truth_pose is not None or seq.truth_keypoints is not None,
            "has_keypoint_truth": seq.truth_keypoints is not None,
            "n_clipped": int(seq.n_clipped),
            "notes": list(seq.notes),
        }


def build_scene(config: ExperimentConfig) -> Scene:
    """Build the scene of ``config``: object, model, length, motion model and sequence.

    Raises
    ------
    SequenceError
        For an unreadable or malformed sequence or object spec.
    """
    spec, model, hand_length = build_object(config.object)
    # a synthetic sequence's generator loads the motion model (the process-wide one that
    # Scene.motion_model returns too); other sources never load it
    sequence = load_sequence(config, spec, model, lambda: load_motion_model(config))
    if sequence.spec is not None:  # the start fitted (or searched for) the hand itself
        spec = sequence.spec
        model = ArticulatedModel(spec)
        if sequence.fit is not None:
            hand_length = sequence.fit.hand_length
    return Scene(config, spec, model, float(hand_length), sequence)


def scene_key(config: ExperimentConfig) -> str:
    """The hash of the parts of ``config`` a scene depends on."""
    return config_hash(
        {
            "object": config.object.model_dump(mode="json"),
            "sequence": config.sequence.model_dump(mode="json"),
            "motion_model": config.motion_model.model_dump(mode="json"),
        }
    )


_SCENES: OrderedDict[str, Scene] = OrderedDict()


def cached_scene(config: ExperimentConfig) -> Scene:
    """:func:`build_scene`, memoised per process (the last :data:`MAX_CACHED_SCENES` keys)."""
    key = scene_key(config)
    if key not in _SCENES:
        _SCENES[key] = build_scene(config)
        while len(_SCENES) > MAX_CACHED_SCENES:
            _SCENES.popitem(last=False)
    _SCENES.move_to_end(key)
    return _SCENES[key]
