"""Real camera frames: the folder layout, 2-D keypoint truth, the keypoint start, skin colour.

A ``frames`` sequence whose ``sequence.path`` holds a ``frames/`` folder reads its images
from there and, when present, ``keypoints_2d.csv`` beside it as ground truth (or
``sequence.keypoints_path``). The CSV has a ``frame`` column (and optionally ``image``, the
frame's file), then ``<name>_u, <name>_v`` for the 21 names of
:data:`hand.model.keypoints.KEYPOINT_NAMES`; it may cover any subset of the frames. A row
belongs to the frame whose file name is its ``image`` (when the column is there), else to
the frame whose file-name number is its ``frame`` (``00042.jpg`` is frame 42), else to the
``frame``-th image in name order.

``sequence.init: keypoints`` fits the cardboard hand to the first frame's keypoints
(:func:`hand.tracking.keypoint_fit.fit_to_keypoints`: proportions, handedness, similarity
pose, joint angles); the fitted hand is the object of every run. ``observation:
{segmentation: learned}`` learns the skin colour from the first frame with the initial
hand's rendered silhouette as the skin sample (:class:`hand.model.skin.SkinColourModel`),
leaving out what lies beyond the wrist (the forearm is skin too).
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from experiments.config import MethodConfig, SequenceConfig
from experiments.errors import SequenceError
from experiments.objects import hand_spec
from hand.model.detector import MISSING_DETECTOR, MediaPipeHands, detector_available
from hand.model.keypoints import KEYPOINT_NAMES, keypoint_columns, model_keypoints
from hand.model.kinematics import ArticulatedModel
from hand.model.render import render_silhouettes
from hand.model.skin import SkinColourModel
from hand.tracking.combined import CombinedLikelihood
from hand.tracking.edge import EdgeLikelihood
from hand.tracking.keypoint_fit import DISTAL_RATIOS, KeypointFit, fit_to_keypoints
from hand.tracking.silhouette import SilhouetteLikelihood
from hand.tracking.silhouette_importance import SilhouetteImportance
from hand.tracking.state_space import StateSpace

__all__ = [
    "IMAGE_SUFFIXES",
    "KEYPOINTS_FILE",
    "image_files",
    "FramesLayout",
    "frames_layout",
    "read_keypoints_csv",
    "frame_numbers",
    "detect_keypoints",
    "initial_fit",
    "learn_skin",
    "uses_keypoints",
    "SearchStart",
    "search_start",
]

#: File suffixes read as frames from a ``frames`` folder.
IMAGE_SUFFIXES: tuple[str, ...] = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".gif")
#: The keypoint truth file looked for beside a ``frames/`` folder.
KEYPOINTS_FILE = "keypoints_2d.csv"
_NUMBER = re.compile(r"(\d+)")
#: :func:`search_start` keeps the scale within exp(+-0.5) of ``object.hand_length``.
MAX_LOG_SCALE = 0.5


def image_files(folder: Path) -> list[Path]:
    """The images of a frames folder, in file-name order."""
    return sorted(f for f in folder.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)


@dataclass(frozen=True)
class FramesLayout:
    """Where a frames sequence's images and keypoint truth are.

    Attributes
    ----------
    images : Path
        The folder of images (or a video file).
    keypoints : Path or None
        The 2-D keypoint truth CSV, if any.
    """

    images: Path
    keypoints: Path | None


def frames_layout(seq: SequenceConfig) -> FramesLayout:
    """The images and keypoint files of ``seq`` (``path`` with a ``frames/`` folder or not)."""
    root = Path(str(seq.path))
    images = root / "frames" if (root / "frames").is_dir() else root
    keypoints = None
    if seq.keypoints_path is not None:
        keypoints = Path(seq.keypoints_path)
        if not keypoints.is_file():
            raise SequenceError(f"sequence.keypoints_path {keypoints}: no such file")
    elif images != root and (root / KEYPOINTS_FILE).is_file():
        keypoints = root / KEYPOINTS_FILE
    return FramesLayout(images, keypoints)


def _frame_number(name: str) -> int | None:
    found = _NUMBER.findall(Path(name).stem)
    return int(found[-1]) if found else None


def frame_numbers(image_names: list[str]) -> np.ndarray:
    """The frames' numbers as keypoint files use them: the number in each file name when
    every name has a distinct one (``00042.jpg`` is 42), else the position in name order."""
    numbers = [_frame_number(n) for n in image_names]
    if all(n is not None for n in numbers) and len(set(numbers)) == len(numbers):
        return np.asarray(numbers, dtype=int)
    return np.arange(len(image_names))


def read_keypoints_csv(path: str | Path, image_names: list[str]) -> np.ndarray:
    """2-D keypoints per frame, ``(T, 21, 2)`` with NaN for frames (or points) not given.

    Parameters
    ----------
    path
        The CSV (see the module notes for its columns and how rows find their frames).
    image_names
        The sequence's image file names, in frame order (all frames of the folder).

    Raises
    ------
    SequenceError
        Naming the file, the row and the column for missing columns, unparsable values,
        rows that match no frame, or a frame given twice.
    """
    p = Path(path)
    try:
        with p.open(newline="", encoding="utf-8-sig") as fh:  # -sig: a spreadsheet's BOM
            rows = list(csv.DictReader(fh))
            header = list(rows[0].keys()) if rows else []
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SequenceError(f"keypoints {p}: cannot read ({err})") from None
    if not rows:
        raise SequenceError(f"keypoints {p}: no rows")
    missing = [c for c in ("frame", *keypoint_columns()) if c not in header]
    if missing:
        shown = ", ".join(missing[:6]) + (", ..." if len(missing) > 6 else "")
        raise SequenceError(f"keypoints {p}: missing columns {shown}")
    by_name = {Path(n).name: i for i, n in enumerate(image_names)}
    numbers = [_frame_number(n) for n in image_names]
    by_number = (
        {n: i for i, n in enumerate(numbers)}
        if all(n is not None for n in numbers) and len(set(numbers)) == len(numbers)
        else None
    )
    out = np.full((len(image_names), len(KEYPOINT_NAMES), 2), np.nan)
    seen: dict[int, int] = {}
    for r, row in enumerate(rows, start=2):  # line numbers as an editor shows them
        if row.get("image"):
            index = by_name.get(Path(row["image"]).name)
            what = f"image {row['image']!r}"
        else:
            try:
                frame = int(row["frame"])
            except ValueError:
                raise SequenceError(f"keypoints {p} line {r}: frame {row['frame']!r} is not an "
                                    "integer") from None  # fmt: skip
            index = by_number.get(frame) if by_number is not None else (
                frame if 0 <= frame < len(image_names) else None)  # fmt: skip
            what = f"frame {frame}"
        if index is None:
            raise SequenceError(f"keypoints {p} line {r}: {what} matches no image in the folder")
        if index in seen:
            raise SequenceError(
                f"keypoints {p} line {r}: {what} was already given on line {seen[index]}"
            )
        seen[index] = r
        for k, name in enumerate(KEYPOINT_NAMES):
            for a, axis in enumerate(("u", "v")):
                col = f"{name}_{axis}"
                text = (row.get(col) or "").strip()
                if text in ("", "nan", "NaN"):
                    continue
                try:
                    out[index, k, a] = float(text)
                except ValueError:
                    raise SequenceError(
                        f"keypoints {p} line {r}: column {col} = {text!r} is not a number"
                    ) from None
    return out


def detect_keypoints(seq: SequenceConfig, images: np.ndarray) -> tuple[np.ndarray | None, str]:
    """The detector's keypoints of every frame (or ``None``) and a note for the report."""
    det = seq.detector
    if det is None:
        return None, ""
    if not detector_available():
        return None, f"sequence.detector {det.name}: not installed ({MISSING_DETECTOR})"
    kp = MediaPipeHands(
        det.model_complexity, det.min_detection_confidence, det.min_tracking_confidence
    ).detect(images)
    found = np.isfinite(kp[:, 0, 0])
    return kp, f"detector {det.name}: a hand in {int(found.sum())} of {len(kp)} frames"


def initial_fit(
    seq: SequenceConfig,
    truth: np.ndarray | None,
    detected: np.ndarray | None,
    handedness: str,
    distal_ratio: float | None = None,
) -> KeypointFit:
    """The hand fitted to the first frame's keypoints (truth first, else the detector's);
    ``distal_ratio`` fixes the fingers' distal segments (``None``: fitted)."""
    ratios = DISTAL_RATIOS if distal_ratio is None else (distal_ratio,)
    for source, kp in (("keypoint truth", truth), ("detector", detected)):
        if kp is not None and np.isfinite(kp[0]).all(axis=1).sum() >= 6:
            try:
                return fit_to_keypoints(kp[0], handedness=handedness, distal_ratios=ratios)
            except ValueError as err:
                raise SequenceError(f"sequence.init keypoints ({source}): {err}") from None
    why = ""
    if seq.detector is not None and not detector_available():
        why = f"; sequence.detector is set but {MISSING_DETECTOR}"
    raise SequenceError(
        "sequence.init is 'keypoints' but the first frame has no keypoints (give a "
        f"{KEYPOINTS_FILE} with a row for it, sequence.keypoints_path, or a sequence.detector)"
        + why
    )


def learn_skin(
    image: np.ndarray, model: ArticulatedModel, angles: np.ndarray, pose: np.ndarray
) -> SkinColourModel:
    """A skin-colour model of the first frame, the initial hand's silhouette as the skin."""
    proj = model.project(np.asarray(angles, float)[None], np.asarray(pose, float)[None])
    shape = image.shape[:2]
    hand = render_silhouettes(proj, shape)[0]
    kp = model_keypoints(proj)[0]
    wrist, mcp = kp[0], kp[KEYPOINT_NAMES.index("middle_mcp")]
    axis = (mcp - wrist) / max(float(np.hypot(*(mcp - wrist))), 1e-9)
    v, u = np.mgrid[: shape[0], : shape[1]]
    beyond_wrist = (u - wrist[0]) * axis[0] + (v - wrist[1]) * axis[1] < 0
    try:
        return SkinColourModel.learn(np.asarray(image, float) / 255.0, hand, ignore=beyond_wrist)
    except ValueError as err:
        raise SequenceError(f"sequence.observation segmentation 'learned': {err}") from None


def uses_keypoints(method: MethodConfig) -> bool:
    """Whether a method reads detected keypoints (the keypoint term or proposal)."""
    if method.proposal.name == "keypoint_driven":
        return True
    return method.likelihood.name == "edge_silhouette" and (
        float(method.likelihood.params.get("keypoints", 0.0)) > 0
    )


@dataclass(frozen=True)
class SearchStart:
    """The hand found in a first frame by :func:`search_start`.

    Attributes
    ----------
    handedness : str
    angles : ndarray (20,)
        Degrees.
    pose : ndarray (4,)
        ``[tx, ty, rotation_rad, scale]``.
    log_likelihood : float
        Of the edge and silhouette terms at the start.
    """

    handedness: str
    angles: np.ndarray
    pose: np.ndarray
    log_likelihood: float


def search_start(
    observation: Any,
    object_config: Any,
    basis_angles: np.ndarray,
    rng: np.random.Generator,
    n_draws: int = 3000,
    rounds: int = 4,
    restarts: int = 3,
) -> SearchStart:
    """Find the hand in a frame without keypoints: silhouette moments, bases, likelihood.

    Draws ``n_draws`` hypotheses from :class:`hand.tracking.silhouette_importance.
    SilhouetteImportance` (pose from the silhouette's moments, articulation from the basis
    configurations), scores them with the edge and silhouette likelihood, and refines the
    best: ``rounds`` times, the best 5 % are perturbed with shrinking spreads and scored
    again (an annealed search, Deutscher et al. 2000, without its weighting); the best of
    ``restarts`` such searches is kept. With ``object.handedness: auto`` both sides are
    searched and the better kept. ``basis_angles`` are the postures tried (the basis
    configurations of the natural-motion model and the named poses).
    """
    sides = ("right", "left") if object_config.handedness == "auto" else (
        object_config.handedness,)  # fmt: skip
    best: SearchStart | None = None
    for side in sides:
        model = ArticulatedModel(hand_spec(object_config, side))
        space = StateSpace.joint_space(model.joint_names, pose="similarity")
        # the size from object.hand_length, not the blob's area (a skin-coloured background
        # or the forearm inflate it), and broad spreads: the likelihood sorts the draws
        importance = SilhouetteImportance(
            model, space, basis_angles, sigma_translation_px=0.25 * object_config.hand_length,
            sigma_rotation_rad=0.4, sigma_log_scale=0.25, scale_from_area=False,
        )  # fmt: skip
        lik = CombinedLikelihood(
            [(EdgeLikelihood(model, space), 1.0), (SilhouetteLikelihood(model, space), 1.0)]
        )
        for _ in range(restarts):
            found = _anneal(importance, lik, model, space, observation, rng, n_draws, rounds)
            found = SearchStart(side, *found)
            if best is None or found.log_likelihood > best.log_likelihood:
                best = found
    assert best is not None
    return best


def _anneal(
    importance: SilhouetteImportance,
    lik: CombinedLikelihood,
    model: ArticulatedModel,
    space: StateSpace,
    observation: Any,
    rng: np.random.Generator,
    n_draws: int,
    rounds: int,
) -> tuple[np.ndarray, np.ndarray, float]:
    """One search of :func:`search_start`: ``(angles, pose, log_likelihood)``."""
    draws = importance.sample(n_draws, observation, rng)
    if draws is None:
        raise SequenceError(
            "sequence.init 'search': the first frame's silhouette is empty (check "
            "sequence.observation on that frame, or start from keypoints)"
        )
    draws[:, 3] = np.clip(draws[:, 3], -MAX_LOG_SCALE, MAX_LOG_SCALE)
    scores = lik.log_likelihood(draws, observation)
    spread = np.concatenate([importance.pose_sd, importance.art_sd])
    for r in range(rounds):
        order = np.argsort(scores)[-max(1, n_draws // 20) :]
        keep, kept_scores = draws[order], scores[order]
        moved = keep[rng.integers(0, len(keep), n_draws)]
        moved = moved + rng.standard_normal(moved.shape) * spread * 0.5 ** (r + 1)
        moved[:, 4:] = np.clip(moved[:, 4:], model.lower, model.upper)
        # the size stays within a factor 1.65 of object.hand_length: a silhouette of
        # skin-coloured clutter otherwise pays the hand to grow over it
        moved[:, 3] = np.clip(moved[:, 3], -MAX_LOG_SCALE, MAX_LOG_SCALE)
        draws = np.vstack([keep, moved])
        scores = np.concatenate([kept_scores, lik.log_likelihood(moved, observation)])
    i = int(np.argmax(scores))
    angles, pose = space.to_render(draws[i : i + 1])
    return angles[0], pose[0], float(scores[i])
