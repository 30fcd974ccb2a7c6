"""Sequences to track: synthetic motion, a recorded joint-angle trajectory, or real frames.

``sequence.source``:

``synthetic``
    the natural-motion generator (:func:`hand.motion.synthetic.generate_natural_motion`,
    parameters in ``sequence.generator``) with ``sequence.seed`` produces ``n_frames`` of
    joint angles, rendered as below.
``trajectory``
    ``sequence.path`` is a CSV whose header is the object's joint names (the 20 hand joints,
    in any column order), degrees, one row per frame. The frames are rendered by
    :mod:`hand.model.synthetic` with a global translation that drifts as a bounded random walk
    (``render.drift_px`` per frame, within ``render.max_offset_px`` of ``render.start``),
    background clutter and sensor noise.
``frames``
    ``sequence.path`` is a folder of images (sorted by name) or a video file (read with
    imageio), with ``sequence.initial_pose``; ``sequence.truth_path`` optionally holds the
    true joint angles (a trajectory CSV) for the metrics.

Whatever the source, the tracker only sees what the observation pipeline
(:class:`hand.model.observation.ObservationPipeline`) extracts from the images.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import imageio.v3 as iio
import numpy as np

from experiments.config import ExperimentConfig, SequenceConfig
from experiments.errors import SequenceError
from experiments.loading import resolve_package_path
from experiments.objects import build_object, hand_spec, load_motion_model
from experiments.real_frames import (
    IMAGE_SUFFIXES,
    KEYPOINTS_FILE,
    detect_keypoints,
    frame_numbers,
    frames_layout,
    image_files,
    initial_fit,
    learn_skin,
    read_keypoints_csv,
    search_start,
)
from experiments.rendering import render_sequence
from hand.model.cardboard import HAND_POSES
from hand.model.kinematics import ArticulatedModel
from hand.model.observation import ObservationPipeline
from hand.motion.synthetic import generate_natural_motion

__all__ = [
    "FrameSequence",
    "build_object",
    "read_trajectory",
    "check_limits",
    "check_sequence",
    "drift_path",
    "read_frames",
    "load_sequence",
    "frames_without_hand",
    "IMAGE_SUFFIXES",
    "NO_HAND_FRACTION",
]

#: A frame whose silhouette covers less than this fraction of its pixels shows no hand.
NO_HAND_FRACTION: float = 1e-3



@dataclass
class FrameSequence:
    """Frames, their observations and (when known) the ground truth.

    The observations held here are shared by every run of the process and never handed
    to a likelihood: a run iterates :meth:`run_observations`, copies with their own memo.

    Attributes
    ----------
    name
        Identifier (the trajectory file's stem, ``synthetic-<seed>``, ...).
    images
        ``(T, H, W, 3)`` uint8 frames (kept for overlays).
    observations
        ``T`` observations from the observation pipeline.
    truth_angles, truth_pose
        ``(T, J)`` degrees and ``(T, 2)`` / ``(T, 4)`` pose, or ``None`` when unknown (real
        frames: the pose always, the angles unless ``sequence.truth_path`` gives them).
    initial_angles, initial_pose
        The state of the first frame that the trackers start from.
    image_shape
        ``(H, W)``.
    n_clipped
        Joint angles of the input trajectory clipped to the joint limits
        (``sequence.clip_to_limits``), 0 otherwise.
    notes
        Things about the input a report should say (fewer frames than asked for, ...).
    truth_keypoints
        ``(T, 21, 2)`` 2-D keypoint truth of real frames (NaN where not given), or ``None``.
    detected_keypoints
        ``(T, 21, 2)`` keypoints of ``sequence.detector`` (NaN where no hand was found), or
        ``None``.
    frame_numbers
        ``(T,)`` the tracked frames' numbers as keypoint files use them (the number in the
        file name, else the position in the input).
    fit
        The :class:`hand.tracking.keypoint_fit.KeypointFit` of ``sequence.init:
        keypoints``, or ``None``.
    spec
        The object a ``frames`` sequence's start was found for (the fitted or searched hand:
        the object of every run), or ``None`` (the config's object).
    """

    name: str
    images: np.ndarray
    observations: list[Any]
    truth_angles: np.ndarray | None
    truth_pose: np.ndarray | None
    initial_angles: np.ndarray
    initial_pose: np.ndarray
    image_shape: tuple[int, int]
    n_clipped: int = 0
    notes: list[str] = field(default_factory=list)
    truth_keypoints: np.ndarray | None = None
    detected_keypoints: np.ndarray | None = None
    frame_numbers: np.ndarray | None = None
    fit: Any = None
    spec: Any = None

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return len(self.observations)

    @property
    def scale(self) -> float:
        """Global scale of the object at the first frame (1 for a translation pose)."""
        p = self.initial_pose
        return float(p[3]) if p.shape[0] == 4 else 1.0

    def run_observations(self) -> Iterator[Any]:
        """The observations of one run, frame by frame, each with an empty ``cache``.

        Likelihoods memoise per-frame work in ``observation.cache`` (an edge table, a
        padded edge map), and may choose how to compute a value by what is memoised there
        (equal values, not equal bits), so a run must start from the empty memo an
        observation is made with, whatever ran before it in the process. Each frame is a
        shallow copy (the edge and silhouette maps are shared, not copied) whose memo is
        dropped when the next frame is asked for: a run holds one frame's memo at a time,
        and the shared observations hold none.
        """
        for obs in self.observations:
            run_obs = _with_empty_cache(obs)
            yield run_obs
            cache = getattr(run_obs, "cache", None)
            if isinstance(cache, dict):
                cache.clear()


def _with_empty_cache(obs: Any) -> Any:
    """A shallow copy of ``obs`` with an empty ``cache`` (``obs`` itself without one)."""
    if not isinstance(getattr(obs, "cache", None), dict):
        return obs
    obs = copy.copy(obs)
    try:
        obs.cache = {}
    except (AttributeError, dataclasses.FrozenInstanceError):
        object.__setattr__(obs, "cache", {})
    return obs


def read_trajectory(path: str | Path, joint_names: tuple[str, ...]) -> np.ndarray:
    """Read a trajectory CSV: a header naming exactly ``joint_names`` (any order), degrees.

    Returns
    -------
    numpy.ndarray
        ``(T, J)`` in ``joint_names`` order.

    Raises
    ------
    SequenceError
        Naming the file and the missing/unknown columns, or the line of a bad value.
    """
    p = resolve_package_path(str(path)) if str(path).startswith("package://") else Path(path)
    try:
        with open(p, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            rows, lines = [], []
            for r in reader:
                if any(c.strip() for c in r):
                    rows.append(r)
                    lines.append(reader.line_num)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SequenceError(f"trajectory {p}: cannot read ({err})") from None
    if not rows:
        raise SequenceError(f"trajectory {p}: empty file; expected a header of joint names")
    header = [h.strip() for h in rows[0]]
    missing = [n for n in joint_names if n not in header]
    unknown = [h for h in header if h not in joint_names]
    if missing or unknown or len(set(header)) != len(header):
        raise SequenceError(
            f"trajectory {p}: the header must name the {len(joint_names)} joints "
            f"(degrees, one row per frame); missing columns: {missing or 'none'}; "
            f"unknown columns: {unknown or 'none'}; expected: {', '.join(joint_names)}"
        )
    if len(rows) < 2:
        raise SequenceError(f"trajectory {p}: header but no frames")
    order = [header.index(n) for n in joint_names]
    out = np.empty((len(rows) - 1, len(joint_names)))
    for i, row in enumerate(rows[1:]):
        line = lines[i + 1]
        if len(row) != len(header):
            raise SequenceError(
                f"trajectory {p}, line {line}: {len(row)} fields, header has {len(header)}"
            )
        try:
            out[i] = [float(row[c]) for c in order]
        except ValueError:
            bad = next(header[c] for c in order if not _is_float(row[c]))
            raise SequenceError(
                f"trajectory {p}, line {line}, column {bad!r}: "
                f"{row[header.index(bad)]!r} is not a number"
            ) from None
        if not np.all(np.isfinite(out[i])):
            j = int(np.flatnonzero(~np.isfinite(out[i]))[0])
            raise SequenceError(
                f"trajectory {p}, line {line}, column {joint_names[j]!r}: "
                f"{row[order[j]].strip()!r} is not a finite angle"
            )
    return out


def check_limits(
    angles: np.ndarray,
    joint_names: tuple[str, ...],
    lower: np.ndarray,
    upper: np.ndarray,
    source: str,
    clip: bool = False,
) -> tuple[np.ndarray, int]:
    """Reject (or, with ``clip``, clip and count) angles outside the joint limits.

    Parameters
    ----------
    angles
        ``(T, J)`` degrees, in ``joint_names`` order.
    lower, upper
        ``(J,)`` limits in degrees (``ArticulatedModel.lower``/``upper``).
    source
        What the angles came from, for the message (``"trajectory motion.csv"``).
    clip
        Clip instead of raising.

    Returns
    -------
    (angles, n_clipped)
        The (clipped) angles and how many values were outside.

    Raises
    ------
    SequenceError
        Naming the first joint and frame outside, its value and limits, and how many
        values are outside in all, when ``clip`` is false.
    """
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    bad = (angles < lo) | (angles > hi)
    n_bad = int(np.count_nonzero(bad))
    if n_bad == 0:
        return angles, 0
    if clip:
        return np.clip(angles, lo, hi), n_bad
    t, j = (int(v) for v in np.argwhere(bad)[0])
    raise SequenceError(
        f"{source}: joint {joint_names[j]!r} at frame {t} is {angles[t, j]:g} deg, outside its "
        f"limits [{lo[j]:g}, {hi[j]:g}] ({n_bad} values outside in all); fix the file or set "
        "sequence.clip_to_limits: true to clip them (the report counts them)"
    )


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def drift_path(
    n: int, start: tuple[float, float], drift_px: float, max_offset_px: float, seed: int
) -> np.ndarray:
    """``(n, 2)`` global translations: a bounded Gaussian random walk from ``start``.

    Each step adds ``N(0, drift_px^2)`` per axis; an offset leaving the disc of radius
    ``max_offset_px`` around ``start`` is pulled back onto it.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x0D71F7]))
    steps = rng.standard_normal((n, 2)) * float(drift_px)
    steps[0] = 0.0
    off = np.zeros((n, 2))
    for t in range(1, n):  # a loop over frames (not particles): the bound is path-dependent
        o = off[t - 1] + steps[t]
        r = float(np.hypot(*o))
        if r > max_offset_px > 0:
            o *= max_offset_px / r
        elif max_offset_px == 0:
            o[:] = 0.0
        off[t] = o
    return np.asarray(start, dtype=float) + off


def read_frames(path: str | Path) -> np.ndarray:
    """Frames of a folder of images (sorted by file name) or of a video, ``(T, H, W, 3)`` uint8.

    Raises
    ------
    SequenceError
        When nothing readable is there, or frames differ in size.
    """
    p = resolve_package_path(str(path)) if str(path).startswith("package://") else Path(path)
    if not p.exists():
        raise SequenceError(f"frames {p}: no such folder or video file")
    try:
        if p.is_dir():
            files = image_files(p)
            if not files:
                raise SequenceError(
                    f"frames {p}: no images ({', '.join(IMAGE_SUFFIXES)}) in the folder"
                )
            frames = [iio.imread(f) for f in files]
        else:
            frames = list(iio.imiter(p))
    except SequenceError:
        raise
    except Exception as err:
        raise SequenceError(f"frames {p}: cannot read ({err})") from None
    out = []
    for i, f in enumerate(frames):
        a = np.asarray(f)
        if a.ndim == 2:
            a = np.repeat(a[..., None], 3, axis=2)
        if a.ndim != 3 or a.shape[2] not in (3, 4):
            raise SequenceError(f"frames {p}: frame {i} has shape {a.shape}, expected an image")
        a = a[..., :3]
        if a.dtype != np.uint8:
            a = np.clip(a.astype(float) * (255.0 / max(1.0, float(a.max()))), 0, 255)
            a = a.astype(np.uint8)
        out.append(a)
    if len({a.shape for a in out}) > 1:
        raise SequenceError(f"frames {p}: frames differ in size ({sorted({a.shape for a in out})})")
    if not out:
        raise SequenceError(f"frames {p}: the video has no frames")
    return np.stack(out)


def _select(n_total: int, seq: SequenceConfig, notes: list[str] | None = None) -> np.ndarray:
    idx = np.arange(seq.start_frame, n_total, seq.stride)
    if seq.n_frames is not None:
        if notes is not None and idx.size < seq.n_frames and seq.source != "synthetic":
            notes.append(
                f"sequence.n_frames asks for {seq.n_frames} frames but {seq.path} has "
                f"{n_total} (start_frame {seq.start_frame}, stride {seq.stride}): "
                f"{idx.size} frames were tracked"
            )
        idx = idx[: seq.n_frames]
    if idx.size == 0:
        raise SequenceError(
            f"sequence: start_frame {seq.start_frame} / stride {seq.stride} leave no frames "
            f"of {n_total}"
        )
    return idx


def _initial_angles(seq: SequenceConfig, joint_names: tuple[str, ...]) -> np.ndarray:
    ip = seq.initial_pose
    assert ip is not None
    if isinstance(ip.joint_angles, list):
        if len(ip.joint_angles) != len(joint_names):
            raise SequenceError(
                f"sequence.initial_pose.joint_angles: {len(ip.joint_angles)} values, the object "
                f"has {len(joint_names)} joints ({', '.join(joint_names)})"
            )
        return np.asarray(ip.joint_angles, dtype=float)
    unknown = [k for k in ip.joint_angles if k not in joint_names]
    if unknown:
        raise SequenceError(
            f"sequence.initial_pose.joint_angles: unknown joints {unknown}; "
            f"joints: {', '.join(joint_names)}"
        )
    return np.array([float(ip.joint_angles.get(n, 0.0)) for n in joint_names])


def _synthetic_angles(
    config: ExperimentConfig, motion: Callable[[], Any] | Any
) -> np.ndarray:
    """The generator's joint angles; ``motion`` is the natural-motion model (or a loader)."""
    seq = config.sequence
    if config.object.kind != "hand":
        raise SequenceError("sequence.source 'synthetic' generates hand motion; object.kind must "
                            "be 'hand' (use a trajectory CSV for other objects)")  # fmt: skip
    model = motion() if callable(motion) else motion
    n = seq.start_frame + seq.stride * int(seq.n_frames or 1)
    rng = np.random.default_rng(np.random.SeedSequence([seq.seed, 0x5E0]))
    try:
        generated = generate_natural_motion(model, n, rng, **seq.generator)
    except TypeError as err:  # an unknown generator parameter
        raise SequenceError(f"sequence.generator: {err}") from None
    return np.asarray(generated.angles, dtype=float)


def _limited(
    angles: np.ndarray, model: Any, source: str, seq: SequenceConfig
) -> tuple[np.ndarray, int]:
    return check_limits(
        angles, tuple(model.joint_names), model.lower, model.upper, source, seq.clip_to_limits
    )


def _trajectory_inputs(
    config: ExperimentConfig, model: Any, motion: Callable[[], Any] | Any = None
) -> tuple[np.ndarray, str, int, list[str]]:
    """The selected joint angles of a synthetic or trajectory sequence, its name, clips, notes."""
    seq = config.sequence
    names = tuple(model.joint_names)
    notes: list[str] = []
    n_clipped = 0
    if seq.source == "trajectory":
        angles = read_trajectory(str(seq.path), names)
        angles, n_clipped = _limited(angles, model, f"trajectory {seq.path}", seq)
        name = Path(str(seq.path)).stem
    else:
        angles = _synthetic_angles(
            config, motion if motion is not None else (lambda: load_motion_model(config))
        )
        name = f"synthetic-{seq.seed}"
    idx = _select(angles.shape[0], seq, notes)
    return angles[idx], name, n_clipped, notes


@dataclass(frozen=True)
class _FramesInputs:
    images: np.ndarray
    truth: np.ndarray | None
    n_clipped: int
    notes: list[str]
    index: np.ndarray
    truth_keypoints: np.ndarray | None


def _frames_inputs(config: ExperimentConfig, model: Any) -> _FramesInputs:
    """The selected images of a frames sequence, the truth (or None), clips, notes."""
    seq = config.sequence
    notes: list[str] = []
    layout = frames_layout(seq)
    images = read_frames(str(layout.images))
    idx = _select(len(images), seq, notes)
    truth_kp = None
    names = [f.name for f in image_files(layout.images)] if layout.images.is_dir() else [
        f"{i}" for i in range(len(images))]  # fmt: skip
    if layout.keypoints is not None:
        truth_kp = read_keypoints_csv(layout.keypoints, names)[idx]
    images = images[idx]
    truth = None
    n_clipped = 0
    if seq.truth_path is not None:
        truth_all = read_trajectory(seq.truth_path, tuple(model.joint_names))
        if truth_all.shape[0] < idx.max() + 1:
            raise SequenceError(
                f"sequence.truth_path {seq.truth_path}: {truth_all.shape[0]} rows, the "
                f"frames need {idx.max() + 1}"
            )
        truth, n_clipped = _limited(truth_all[idx], model, f"truth {seq.truth_path}", seq)
    return _FramesInputs(images, truth, n_clipped, notes, frame_numbers(names)[idx], truth_kp)


def check_sequence(config: ExperimentConfig) -> str:
    """Check that the sequence's files exist and parse, without rendering or tracking.

    A trajectory (or truth) CSV is read and checked against the joint limits, a frames
    folder or video is read, a synthetic sequence's generator parameters are tried.

    Returns
    -------
    str
        A one-line description (``"trajectory s6_harness_tied_t1: 300 frames"``).

    Raises
    ------
    SequenceError
        As :func:`load_sequence` would, before any output is written.
    """
    _, model, _ = build_object(config.object)
    seq = config.sequence
    if seq.source == "frames":
        inputs = _frames_inputs(config, model)
        n_clipped, notes = inputs.n_clipped, inputs.notes
        what = f"frames {seq.path}: {len(inputs.images)} frames" + (
            ", with truth" if inputs.truth is not None else ", no truth"
        )
        if inputs.truth_keypoints is not None:
            given = np.isfinite(inputs.truth_keypoints[:, :, 0]).any(axis=1)
            what += f", keypoint truth for {int(given.sum())} frames ({KEYPOINTS_FILE})"
    else:
        angles, name, n_clipped, notes = _trajectory_inputs(config, model)
        what = f"{seq.source} {name}: {angles.shape[0]} frames"
    if n_clipped:
        what += f", {n_clipped} joint angles clipped to the limits"
    return "; ".join([what, *notes])


def frames_without_hand(observations: list[Any], segmentation: str | None = None) -> list[int]:
    """Frames in which the segmentation found no hand (an all but empty silhouette).

    A silhouette with fewer foreground pixels than :data:`NO_HAND_FRACTION` of the frame
    means the hand is out of view, occluded, or not separated from the background; the
    tracker then follows the dynamics and the edges alone. With ``segmentation="none"``
    (edge-only tracking) every silhouette is empty by design and nothing is reported.

    Parameters
    ----------
    observations
        The frames' :class:`hand.model.observation.Observation` objects.
    segmentation
        The pipeline's segmentation method.

    Returns
    -------
    list of int
        0-based frame indices.
    """
    if segmentation == "none":
        return []
    out = []
    for t, obs in enumerate(observations):
        sil = np.asarray(obs.silhouette)
        if sil.size and np.count_nonzero(sil) < NO_HAND_FRACTION * sil.size:
            out.append(t)
    return out


def _no_hand_note(observations: list[Any], segmentation: str | None) -> list[str]:
    missing = frames_without_hand(observations, segmentation)
    if not missing:
        return []
    shown = ", ".join(str(t) for t in missing[:12]) + (", ..." if len(missing) > 12 else "")
    return [
        f"no hand found in {len(missing)} of {len(observations)} frames (the silhouette "
        f"covers under {100 * NO_HAND_FRACTION:g} % of the frame): frames {shown}; there "
        "the estimate follows the dynamics and the edges alone"
    ]


def load_sequence(
    config: ExperimentConfig,
    spec: Any = None,
    model: Any = None,
    motion: Callable[[], Any] | Any = None,
) -> FrameSequence:
    """Build the sequence of ``config``: frames, observations and ground truth.

    Parameters
    ----------
    config
        The experiment.
    spec, model
        The object's spec and articulated model (built from ``config.object`` when not
        given, see :func:`experiments.objects.build_object`).
    motion
        The natural-motion model, or a callable returning it (a synthetic sequence's
        generator; loaded from ``config.motion_model`` when not given).

    Raises
    ------
    SequenceError
        For unreadable or malformed inputs (the message names the file and field).
    """
    seq = config.sequence
    if spec is None or model is None:
        spec, model, _ = build_object(config.object)
    if seq.source == "frames":
        return _frames_sequence(config, model)
    angles, name, n_clipped, notes = _trajectory_inputs(config, model, motion)
    if seq.observation.get("segmentation") == "learned":
        raise SequenceError(
            "sequence.observation segmentation 'learned' learns the skin from the start of a "
            "'frames' sequence; rendered sources use 'skin', 'hsv', 'background' or 'otsu'"
        )
    pipeline = ObservationPipeline(**seq.observation)
    r = seq.render
    start = r.start if r.start is not None else (r.width / 2.0, r.height / 2.0)
    poses = drift_path(angles.shape[0], start, r.drift_px, r.max_offset_px, r.seed)
    images = render_sequence(config.object, spec, angles, poses, r)
    observations = [pipeline.process(im) for im in images]
    notes = [*notes, *_no_hand_note(observations, pipeline.segmentation)]
    return FrameSequence(
        name, images, observations, angles, poses, angles[0].copy(), poses[0].copy(),
        (r.height, r.width), n_clipped, notes,
    )  # fmt: skip


def _frames_sequence(config: ExperimentConfig, model: Any) -> FrameSequence:
    """A ``frames`` sequence: images, keypoints (truth, detector), the start, observations."""
    seq = config.sequence
    inputs = _frames_inputs(config, model)
    notes = list(inputs.notes)
    detected, note = detect_keypoints(seq, inputs.images)
    if note:
        notes.append(note)
    fit = None
    if seq.init == "keypoints":
        if config.object.kind != "hand":
            raise SequenceError("sequence.init 'keypoints' fits a hand: object.kind must be 'hand'")
        handedness = config.object.handedness
        fit = initial_fit(
            seq, inputs.truth_keypoints, detected, handedness, config.object.distal_ratio
        )
        model = ArticulatedModel(fit.spec())
        init_angles, init_pose = fit.joint_angles.copy(), fit.pose.copy()
        notes.append(
            f"start fitted to the first frame's keypoints: {fit.handedness} hand, HL "
            f"{fit.hand_length:.0f} px, HB {fit.hand_breadth:.0f} px, finger distal segments "
            f"x {fit.distal_ratio:g}, RMS {fit.rms_px:.1f} px"
        )
    elif seq.init == "search":
        if config.object.kind != "hand":
            raise SequenceError("sequence.init 'search' finds a hand: object.kind must be 'hand'")
        first = {**seq.observation}
        if first.get("segmentation") == "learned":  # nothing learned yet: the fixed skin box
            first["segmentation"] = "skin"
        try:
            first_obs = ObservationPipeline(**first).process(inputs.images[0])
        except (TypeError, ValueError) as err:
            raise SequenceError(f"sequence.observation: {err}") from None
        motion_model = load_motion_model(config)
        bases = np.vstack([
            motion_model.to_joint_angles(np.asarray(motion_model.bases, dtype=float)),
            np.stack([HAND_POSES[name] for name in sorted(HAND_POSES)]),
        ])  # fmt: skip
        rng = np.random.default_rng(np.random.SeedSequence([seq.seed, 0x5EA2C4]))
        found = search_start(first_obs, config.object, bases, rng)
        model = ArticulatedModel(hand_spec(config.object, found.handedness))
        init_angles, init_pose = found.angles, found.pose
        notes.append(
            f"start found by search in the first frame: {found.handedness} hand at "
            f"({found.pose[0]:.0f}, {found.pose[1]:.0f}) px, rotation "
            f"{np.degrees(found.pose[2]):.0f} deg, scale {found.pose[3]:.2f}"
        )
    else:
        assert seq.initial_pose is not None
        init_angles = _initial_angles(seq, tuple(model.joint_names))
        init_pose = np.asarray(seq.initial_pose.translation, dtype=float)
    params = dict(seq.observation)
    if params.get("segmentation") == "learned":
        params["skin_model"] = learn_skin(inputs.images[0], model, init_angles, init_pose)
    try:
        pipeline = ObservationPipeline(**params)
    except (TypeError, ValueError) as err:
        raise SequenceError(f"sequence.observation: {err}") from None
    observations = [pipeline.process(im) for im in inputs.images]
    if detected is not None:
        for obs, kp in zip(observations, detected, strict=True):
            obs.keypoints = kp if np.isfinite(kp).all(axis=1).any() else None
    notes += _no_hand_note(observations, pipeline.segmentation)
    name = Path(str(seq.path)).stem
    # the true pose of real frames is unknown: tips are scored against keypoint truth
    return FrameSequence(
        name, inputs.images, observations, inputs.truth, None, init_angles, init_pose,
        tuple(inputs.images.shape[1:3]), inputs.n_clipped, notes,
        truth_keypoints=inputs.truth_keypoints, detected_keypoints=detected,
        frame_numbers=inputs.index, fit=fit, spec=model.spec,
    )  # fmt: skip
