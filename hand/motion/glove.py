"""Loaders for the West & Hogan CyberGlove recordings and the project's standard split.

The recordings (A. M. West Jr. & N. Hogan, "Kinematic Hand Synergies Differ Between
Reach-and-Grasp and Functional Object Manipulation") are MATLAB files of 23 columns in
radians with flexion negative. Columns 0-19 are the finger joints::

    0 T_Rot  1 T_MCP  2 T_IP   3 T_ABD   4 I_MCP  5 I_PIP  6 I_DIP  7 I_ABD
    8 M_MCP  9 M_PIP 10 M_DIP 11 M_ABD  12 R_MCP 13 R_PIP 14 R_DIP 15 R_ABD
   16 L_MCP 17 L_PIP 18 L_DIP 19 L_ABD  20 palm arch 21 wrist pitch 22 wrist yaw

Conversion to :data:`hand.model.joints.JOINT_NAMES` (degrees, flexion positive):

* MCP, PIP, DIP, thumb MCP and IP: negated (the glove's flexion is negative).
* Thumb rotation ``T_Rot``: negated, then calibrated (:data:`GLOVE_CALIBRATION`). The
  glove's value falls as the thumb rotates across the palm together with finger flexion
  (correlation with the finger MCPs is positive in the glove's signs), so after negation it
  is positive towards opposition. Negated but uncalibrated it reads 8.5 deg (median) with
  the hand at rest, 84 deg at the peak of a grasp and -9..131 deg (1st-99th percentile of the
  training frames): taken as the cardboard thumb's CMC rotation, whose 0 is the open hand's
  thumb and which reaches the ulnar border of the palm at about 68 deg, that puts the
  thumb tip past the little finger in 68 % of the training frames and below the wrist in 8 %.
  The calibration ``thumb_cmc_rot = 0.55 * (-T_Rot - 8.5 deg)`` maps the rest reading to the
  model's rest (0) and the 99th percentile to the ulnar border (67.5 deg, with the thumb's
  median MCP and IP); derivation and before / after numbers: docs/hand_model.md.
* Abduction (``*_ABD``): sign kept. The glove's abduction shares one axis for all digits: in
  the data, opening the hand (MCP extension) raises ``I_ABD`` and lowers ``R_ABD`` and
  ``L_ABD`` (correlations +0.64, -0.64, -0.57), i.e. the fingers spread with the index moving
  towards the thumb while ring and little move away from it. So the glove's positive
  abduction already points towards the thumb (radial) side, the project's convention. For
  the thumb the same axis is assumed: positive ``thumb_cmc_abd`` moves the thumb radially,
  away from the index (the data cannot check this one as directly).

Raw reach-to-grasp cells hold several repetitions of a trial back to back; a time stamp that
jumps backwards starts the next repetition, and the loader splits there.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.io

from hand.model.joints import JOINT_NAMES
from hand.motion.glove_cleaning import CleaningReport, LimitPolicy, clean_trajectory
from hand.motion.trajectory import GloveDataError, JointTrajectory, write_trajectory_csv

__all__ = [
    "GLOVE_COLUMNS",
    "GLOVE_TO_JOINT",
    "GLOVE_CALIBRATION",
    "R2G_OBJECTS",
    "TRAIN_SUBJECTS",
    "TEST_SUBJECTS",
    "RAW_R2G_ANGLES",
    "RAW_R2G_TIMES",
    "RawGloveTrial",
    "glove_to_joint_angles",
    "resolve_glove_dir",
    "load_r2g_raw",
    "load_preprocessed",
    "load_r2g",
    "load_split",
    "export_test_trajectories",
]

#: Names of the 23 CyberGlove columns of the West & Hogan files, in file order.
GLOVE_COLUMNS: tuple[str, ...] = (
    "T_Rot", "T_MCP", "T_IP", "T_ABD",
    "I_MCP", "I_PIP", "I_DIP", "I_ABD",
    "M_MCP", "M_PIP", "M_DIP", "M_ABD",
    "R_MCP", "R_PIP", "R_DIP", "R_ABD",
    "L_MCP", "L_PIP", "L_DIP", "L_ABD",
    "Palm_arch", "Wrist_pitch", "Wrist_yaw",
)  # fmt: skip

#: Project joint -> (glove column, sign applied to the glove value).
GLOVE_TO_JOINT: dict[str, tuple[str, float]] = {
    "thumb_cmc_rot": ("T_Rot", -1.0),
    "thumb_cmc_abd": ("T_ABD", 1.0),
    "thumb_mcp": ("T_MCP", -1.0),
    "thumb_ip": ("T_IP", -1.0),
    **{
        f"{finger}_{joint}": (f"{tag}_{joint.upper()}", 1.0 if joint == "abd" else -1.0)
        for finger, tag in (("index", "I"), ("middle", "M"), ("ring", "R"), ("little", "L"))
        for joint in ("mcp", "abd", "pip", "dip")
    },
}

#: Joint -> (offset, gain) of the affine calibration applied after the sign and the conversion
#: to degrees: ``joint = gain * (sign * degrees(glove) - offset)``; joints not listed are
#: uncalibrated (offset 0, gain 1). The thumb's CMC rotation: offset = the median reading of
#: the first frame of the 100 training trials (hand at rest before the reach) -> the model's
#: rest 0; gain = 67.5 / (131.3 - 8.5), mapping the training frames' 99th percentile onto the
#: CMC rotation at which the model's thumb tip (median MCP and IP) reaches the ulnar border of
#: the palm.
GLOVE_CALIBRATION: dict[str, tuple[float, float]] = {
    "thumb_cmc_rot": (8.5, 0.55),
}

#: Objects of the reach-to-grasp recordings, in the files' column order.
R2G_OBJECTS: tuple[str, ...] = (
    "scissors", "zip_tie", "screwdriver", "harness_tied", "harness_untied",
)  # fmt: skip

#: Subjects of the standard training split.
TRAIN_SUBJECTS: tuple[int, ...] = (1, 2, 3, 4, 5)
#: Subjects of the standard test split.
TEST_SUBJECTS: tuple[int, ...] = (6, 7)

#: File name of the raw (unresampled) reach-to-grasp joint angles.
RAW_R2G_ANGLES = "X_R2G_SUBJECTbyOBJECT_raw.mat"
#: File name of the timestamps of the raw reach-to-grasp recordings.
RAW_R2G_TIMES = "t_R2G_SUBJECTbyOBJECT_raw.mat"
_SUBDIR = "west_hogan_cyberglove"

_GLOVE_IDX = np.array([GLOVE_COLUMNS.index(GLOVE_TO_JOINT[n][0]) for n in JOINT_NAMES])
_GLOVE_SIGN = np.array([GLOVE_TO_JOINT[n][1] for n in JOINT_NAMES])
_GLOVE_OFFSET = np.array([GLOVE_CALIBRATION.get(n, (0.0, 1.0))[0] for n in JOINT_NAMES])
_GLOVE_GAIN = np.array([GLOVE_CALIBRATION.get(n, (0.0, 1.0))[1] for n in JOINT_NAMES])


@dataclass(frozen=True)
class RawGloveTrial:
    """One raw repetition as recorded: glove units, no cleaning.

    Attributes
    ----------
    times
        ``(n,)`` time stamps in seconds (increasing within a repetition).
    glove
        ``(n, 23)`` glove values in radians, flexion negative.
    subject, obj, trial
        Subject (1-7), object name (:data:`R2G_OBJECTS`), repetition (1-based).
    source
        The angles file.
    """

    times: np.ndarray
    glove: np.ndarray
    subject: int
    obj: str
    trial: int
    source: str

    def to_trajectory(self) -> JointTrajectory:
        """The same samples in the project's joints (degrees, flexion positive)."""
        return JointTrajectory(
            angles=glove_to_joint_angles(self.glove, source=self.source),
            times=self.times,
            subject=self.subject,
            obj=self.obj,
            trial=self.trial,
            source=self.source,
        )


def _check_glove_values(values: np.ndarray, source: str) -> None:
    if values.ndim != 2:
        raise GloveDataError(f"{source}: expected a 2-D array of glove rows, got {values.shape}")
    if values.shape[1] < len(JOINT_NAMES):
        missing = GLOVE_COLUMNS[values.shape[1]]
        raise GloveDataError(
            f"{source}: {values.shape[1]} columns; column {values.shape[1]} ({missing}) "
            f"is missing (expected 23 CyberGlove columns, 0-19 the finger joints)"
        )
    for c in range(len(JOINT_NAMES)):
        col = values[:, c]
        bad = ~np.isfinite(col)
        if bad.any():
            raise GloveDataError(
                f"{source}: column {c} ({GLOVE_COLUMNS[c]}) has {int(bad.sum())} non-finite values"
            )
        peak = float(np.abs(col).max()) if col.size else 0.0
        if peak > 2.0 * math.pi:
            raise GloveDataError(
                f"{source}: column {c} ({GLOVE_COLUMNS[c]}) reaches {peak:.1f}, too large for "
                f"radians; is the file in degrees or mislabelled?"
            )


def glove_to_joint_angles(
    glove: np.ndarray, *, source: str = "glove data", calibrate: bool = True
) -> np.ndarray:
    """Convert CyberGlove rows (radians, flexion negative) to the project's 20 joints.

    Parameters
    ----------
    glove
        ``(n, >=20)`` glove values in radians (columns 0-19 used).
    source
        Name used in error messages (the file).
    calibrate
        Apply :data:`GLOVE_CALIBRATION` (default). ``False`` gives the sign-and-units
        conversion alone, the mapping used before the thumb was calibrated.

    Returns
    -------
    numpy.ndarray
        ``(n, 20)`` degrees, flexion positive, abduction positive towards the thumb side,
        columns in :data:`JOINT_NAMES` order.

    Examples
    --------
    >>> row = np.zeros((1, 23)); row[0, 4] = -np.pi / 2     # I_MCP flexed 90 deg
    >>> float(glove_to_joint_angles(row)[0, JOINT_NAMES.index("index_mcp")])
    90.0
    >>> row[0, 0] = -np.radians(108.5)                       # T_Rot, well across the palm
    >>> round(float(glove_to_joint_angles(row)[0, JOINT_NAMES.index("thumb_cmc_rot")]), 6)
    55.0
    """
    glove = np.asarray(glove, dtype=float)
    _check_glove_values(glove, source)
    angles = np.degrees(glove[:, _GLOVE_IDX]) * _GLOVE_SIGN
    if calibrate:
        angles = _GLOVE_GAIN * (angles - _GLOVE_OFFSET)
    return angles


def resolve_glove_dir(path: str | Path | None = None) -> Path:
    """Folder holding the West & Hogan ``.mat`` files.

    Parameters
    ----------
    path
        The ``west_hogan_cyberglove`` folder or its parent (``shared/data/real_glove``).
        ``None`` uses the environment variable ``HANDSMC_SHARED_DATA`` (the ``real_glove``
        folder); the package never reads shared data on its own.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        When no such folder with the raw reach-to-grasp file exists.
    """
    if path is None:
        env = os.environ.get("HANDSMC_SHARED_DATA")
        if not env:
            raise FileNotFoundError("no glove data folder given and HANDSMC_SHARED_DATA is not set")
        path = env
    path = Path(path)
    for cand in (path, path / _SUBDIR):
        if (cand / RAW_R2G_ANGLES).is_file():
            return cand
    raise FileNotFoundError(f"{path}: no {RAW_R2G_ANGLES} here or in {path / _SUBDIR}")


def _load_variable(path: Path, expected: str) -> np.ndarray:
    try:
        content = scipy.io.loadmat(path)
    except FileNotFoundError:
        raise
    except Exception as exc:  # scipy raises several types for a corrupt file
        raise GloveDataError(f"{path}: not a readable MATLAB file ({exc})") from None
    names = [k for k in content if not k.startswith("__")]
    if expected not in names:
        raise GloveDataError(
            f"{path}: expected a variable named {expected!r}, found {names}; "
            f"is this the right file?"
        )
    return content[expected]


def _split_repetitions(times: np.ndarray) -> list[slice]:
    """Slices of the back-to-back repetitions (a backwards jump in time starts the next)."""
    starts = np.flatnonzero(np.diff(times) < 0) + 1
    bounds = [0, *starts.tolist(), times.shape[0]]
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]


def load_r2g_raw(
    folder: str | Path | None = None,
    subjects: Iterable[int] | None = None,
    objects: Iterable[str] | None = None,
) -> list[RawGloveTrial]:
    """Read the raw reach-to-grasp recordings with their time stamps.

    Parameters
    ----------
    folder
        See :func:`resolve_glove_dir`.
    subjects
        Subjects to read (1-based); all by default.
    objects
        Object names from :data:`R2G_OBJECTS`; all by default.

    Returns
    -------
    list of RawGloveTrial
        One per repetition, ordered by subject, object, repetition.

    Raises
    ------
    GloveDataError
        Wrong variable, cell layout, column count, non-finite or non-radian values, or time
        stamps that do not match the angle rows; the message names the file, the cell and the
        column.
    """
    folder = resolve_glove_dir(folder)
    xpath, tpath = folder / RAW_R2G_ANGLES, folder / RAW_R2G_TIMES
    cells_x = _load_variable(xpath, "X_R2G_SUBJECTbyOBJECT")
    cells_t = _load_variable(tpath, "t_R2G_SUBJECTbyOBJECT")
    if cells_x.dtype != object or cells_x.ndim != 2:
        raise GloveDataError(
            f"{xpath}: expected a subject x object cell array, got {cells_x.shape}"
        )
    if cells_t.shape != cells_x.shape:
        raise GloveDataError(
            f"{tpath}: cell array {cells_t.shape} does not match {xpath.name} {cells_x.shape}"
        )
    n_sub, n_obj = cells_x.shape
    subjects = list(range(1, n_sub + 1)) if subjects is None else list(subjects)
    objects = list(R2G_OBJECTS[:n_obj]) if objects is None else list(objects)
    for s in subjects:
        if not 1 <= s <= n_sub:
            raise ValueError(f"subjects: {s} not in 1..{n_sub} ({xpath.name})")
    for o in objects:
        if o not in R2G_OBJECTS[:n_obj]:
            raise ValueError(f"objects: {o!r} not one of {R2G_OBJECTS[:n_obj]}")
    trials = []
    for s in subjects:
        for o in objects:
            j = R2G_OBJECTS.index(o)
            where = f"{xpath} cell (subject {s}, object {o})"
            x = np.asarray(cells_x[s - 1, j], dtype=float)
            _check_glove_values(x, where)
            t = np.asarray(cells_t[s - 1, j], dtype=float).reshape(-1)
            if t.shape[0] != x.shape[0]:
                raise GloveDataError(
                    f"{tpath} cell (subject {s}, object {o}): {t.shape[0]} time stamps for "
                    f"{x.shape[0]} rows in {xpath.name}"
                )
            if not np.all(np.isfinite(t)):
                raise GloveDataError(f"{tpath} cell (subject {s}, object {o}): non-finite times")
            for r, sl in enumerate(_split_repetitions(t), start=1):
                trials.append(
                    RawGloveTrial(
                        times=t[sl], glove=x[sl], subject=s, obj=o, trial=r, source=str(xpath)
                    )
                )
    return trials


def load_preprocessed(path: str | Path) -> dict[tuple[int, str | None], np.ndarray]:
    """Read one of the authors' preprocessed files (no time stamps) in the project's joints.

    Handles ``X_R2G_SUBJECTbyOBJECT.mat`` (subject x object cells), ``X_R2G_bySubject.mat``
    and ``X_Manipulation_bySubject.mat`` (rows x 23 x subjects).

    Parameters
    ----------
    path
        The ``.mat`` file.

    Returns
    -------
    dict
        ``(subject, object or None) -> (n, 20)`` degrees, flexion positive.
    """
    path = Path(path)
    stem = path.stem
    if stem.endswith("_raw"):
        raise GloveDataError(f"{path}: a raw file; use load_r2g_raw for it")
    arr = _load_variable(path, stem)
    out: dict[tuple[int, str | None], np.ndarray] = {}
    if arr.dtype == object:
        for s in range(arr.shape[0]):
            for j in range(arr.shape[1]):
                where = f"{path} cell (subject {s + 1}, object {R2G_OBJECTS[j]})"
                out[(s + 1, R2G_OBJECTS[j])] = glove_to_joint_angles(arr[s, j], source=where)
    elif arr.ndim == 3:
        for s in range(arr.shape[2]):
            out[(s + 1, None)] = glove_to_joint_angles(
                arr[:, :, s], source=f"{path} (subject {s + 1})"
            )
    else:
        raise GloveDataError(f"{path}: unexpected layout {arr.shape} of variable {stem!r}")
    return out


def load_r2g(
    folder: str | Path | None = None,
    subjects: Sequence[int] = TRAIN_SUBJECTS,
    objects: Iterable[str] | None = None,
    *,
    rate_hz: float | None = 30.0,
    limits: LimitPolicy = "clip",
) -> tuple[list[JointTrajectory], CleaningReport]:
    """Raw reach-to-grasp repetitions, cleaned (see :mod:`hand.motion.glove_cleaning`).

    Parameters
    ----------
    folder
        See :func:`resolve_glove_dir`.
    subjects
        Subjects to read; the training split by default.
    objects
        Object names; all by default.
    rate_hz
        Output frame rate (``None`` keeps the de-duplicated samples).
    limits
        Limit policy: ``"clip"``, ``"drop"`` or ``"keep"``.

    Returns
    -------
    trajectories
        One cleaned :class:`JointTrajectory` per repetition.
    report
        The combined :class:`CleaningReport`.
    """
    out, reports = [], []
    for raw in load_r2g_raw(folder, subjects, objects):
        # A repeat is the whole 23-value glove packet repeated, not only the finger columns.
        traj, rep = clean_trajectory(
            raw.to_trajectory(), rate_hz=rate_hz, limits=limits, compare=raw.glove
        )
        out.append(traj)
        reports.append(rep)
    return out, CleaningReport.combine(reports)


def load_split(
    folder: str | Path | None = None, *, rate_hz: float | None = 30.0, limits: LimitPolicy = "clip"
) -> dict[str, tuple[list[JointTrajectory], CleaningReport]]:
    """The standard split: ``{"train": subjects 1-5, "test": subjects 6-7}``, cleaned.

    Parameters
    ----------
    folder
        See :func:`resolve_glove_dir`.
    rate_hz, limits
        As in :func:`load_r2g`.

    Returns
    -------
    dict
        ``"train"`` and ``"test"`` -> (trajectories, report).
    """
    return {
        "train": load_r2g(folder, TRAIN_SUBJECTS, rate_hz=rate_hz, limits=limits),
        "test": load_r2g(folder, TEST_SUBJECTS, rate_hz=rate_hz, limits=limits),
    }


def export_test_trajectories(
    out_dir: str | Path,
    folder: str | Path | None = None,
    *,
    rate_hz: float = 30.0,
    subjects: Sequence[int] = TEST_SUBJECTS,
    limits: LimitPolicy = "clip",
) -> list[Path]:
    """Write the test subjects' cleaned repetitions as CSV ground-truth motion.

    Each file ``s{subject}_{object}_t{trial}.csv`` has a header of the 20 joint names and one
    row per frame at ``rate_hz`` (degrees, flexion positive). A ``cleaning_report.json``
    beside them records what cleaning did.

    Parameters
    ----------
    out_dir
        Output folder (created).
    folder
        See :func:`resolve_glove_dir`.
    rate_hz
        Frame rate of the exported files.
    subjects
        Subjects exported; the test split by default.
    limits
        Limit policy.

    Returns
    -------
    list of pathlib.Path
        The CSV files written, in subject, object, repetition order.
    """
    out_dir = Path(out_dir)
    trajectories, report = load_r2g(folder, subjects, rate_hz=rate_hz, limits=limits)
    paths = [write_trajectory_csv(out_dir / f"{t.name}.csv", t.angles) for t in trajectories]
    (out_dir / "cleaning_report.json").write_text(report.model_dump_json(indent=2) + "\n")
    return paths
