"""Joint-angle trajectories and their CSV form.

A trajectory is a ``(T, 20)`` array of joint angles in degrees, flexion positive, columns in
:data:`hand.model.joints.JOINT_NAMES` order, with either time stamps or a frame rate. The CSV form
used by the project (exported test trajectories, shipped fixtures) has one header row of the
20 joint names and one row per frame, in degrees, at a fixed frame rate.

:func:`load_csv_trajectory` also reads foreign glove CSVs: declare the column mapping, units
and sign convention in a :class:`CsvFormat`.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, field_validator

from hand.model.joints import JOINT_NAMES, N_JOINTS

__all__ = [
    "GloveDataError",
    "JointTrajectory",
    "CsvFormat",
    "load_csv_trajectory",
    "read_trajectory_csv",
    "write_trajectory_csv",
]

# Largest plausible |angle| in radians for a finger joint (a file beyond it is in degrees).
_MAX_RADIANS = 2.0 * math.pi


class GloveDataError(ValueError):
    """A glove or trajectory file is malformed or mislabelled (the message names file/column)."""


@dataclass(frozen=True)
class JointTrajectory:
    """A joint-angle trajectory in the project's conventions.

    Parameters
    ----------
    angles
        ``(T, 20)`` joint angles in degrees, flexion positive, :data:`JOINT_NAMES` order.
    times
        ``(T,)`` time stamps in seconds, strictly increasing, or ``None`` when the frames are
        uniformly spaced at ``rate_hz``.
    rate_hz
        Frame rate of a uniformly sampled trajectory, ``None`` for irregular time stamps.
    subject, obj, trial
        Provenance of a recorded trial (``None`` when unknown).
    source
        File the trajectory came from (for messages and provenance).
    """

    angles: np.ndarray
    times: np.ndarray | None = None
    rate_hz: float | None = None
    subject: int | None = None
    obj: str | None = None
    trial: int | None = None
    source: str = ""
    joint_names: tuple[str, ...] = field(default=JOINT_NAMES)

    def __post_init__(self) -> None:
        angles = np.asarray(self.angles, dtype=float)
        if angles.ndim != 2 or angles.shape[1] != N_JOINTS:
            raise ValueError(
                f"angles must have shape (T, {N_JOINTS}) in JOINT_NAMES order, got {angles.shape}"
            )
        object.__setattr__(self, "angles", angles)
        if self.times is not None:
            times = np.asarray(self.times, dtype=float)
            if times.shape != (angles.shape[0],):
                raise ValueError(
                    f"times must have shape ({angles.shape[0]},) to match angles, got {times.shape}"
                )
            object.__setattr__(self, "times", times)
        if self.times is None and self.rate_hz is None:
            raise ValueError("a trajectory needs either times or rate_hz")
        if self.rate_hz is not None and not self.rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, got {self.rate_hz}")

    @property
    def n_frames(self) -> int:
        """Number of frames ``T``."""
        return int(self.angles.shape[0])

    @property
    def frame_times(self) -> np.ndarray:
        """``(T,)`` time of each frame in seconds (from ``times`` or ``rate_hz``)."""
        if self.times is not None:
            return self.times
        return np.arange(self.n_frames) / float(self.rate_hz)

    @property
    def name(self) -> str:
        """A short identifier such as ``"s6_scissors_t1"`` (or the source file's stem)."""
        if self.subject is not None and self.obj is not None and self.trial is not None:
            return f"s{self.subject}_{self.obj}_t{self.trial}"
        return Path(self.source).stem if self.source else "trajectory"


class CsvFormat(BaseModel):
    """How a foreign CSV of joint angles maps onto the project's 20 joints.

    Parameters
    ----------
    columns
        Joint name -> CSV header. Joints left out default to a header equal to the joint name.
    units
        ``"deg"`` or ``"rad"``.
    flexion_sign
        ``+1`` when the file has flexion positive (as the project), ``-1`` when negative.
        Applies to every flexion joint and to ``thumb_cmc_rot``.
    abduction_sign
        ``+1`` when the file's abduction is positive towards the thumb side, else ``-1``.
    signs
        Per-joint sign overrides (joint name -> ``+1``/``-1``), applied instead of the above.
    time_column
        Header of a time-stamp column, or ``None`` (then ``rate_hz`` is needed).
    time_scale
        Factor turning the time column into seconds (``1e-3`` for milliseconds).
    delimiter
        Field separator.

    Examples
    --------
    >>> fmt = CsvFormat(columns={"index_mcp": "IndexMCP"}, units="rad", flexion_sign=-1)
    >>> fmt.sign_for("index_mcp"), fmt.sign_for("index_abd")
    (-1.0, 1.0)
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    columns: dict[str, str] = {}
    units: Literal["deg", "rad"] = "deg"
    flexion_sign: Literal[1, -1] = 1
    abduction_sign: Literal[1, -1] = 1
    signs: dict[str, Literal[1, -1]] = {}
    time_column: str | None = None
    time_scale: float = 1.0
    delimiter: str = ","

    @field_validator("columns", "signs")
    @classmethod
    def _known_joints(cls, value: dict) -> dict:
        unknown = [k for k in value if k not in JOINT_NAMES]
        if unknown:
            raise ValueError(
                f"unknown joint name(s) {unknown}; expected names from {', '.join(JOINT_NAMES)}"
            )
        return value

    def header_for(self, joint: str) -> str:
        """CSV header holding ``joint``."""
        return self.columns.get(joint, joint)

    def sign_for(self, joint: str) -> float:
        """Sign that turns the file's value of ``joint`` into the project's convention."""
        if joint in self.signs:
            return float(self.signs[joint])
        return float(self.abduction_sign if joint.endswith("_abd") else self.flexion_sign)


def _parse_float(text: str, path: Path, column: str, line: int) -> float:
    try:
        return float(text)
    except ValueError:
        raise GloveDataError(
            f"{path}: column {column!r}, line {line}: {text!r} is not a number"
        ) from None


def load_csv_trajectory(
    path: str | Path,
    fmt: CsvFormat | None = None,
    *,
    rate_hz: float | None = None,
) -> JointTrajectory:
    """Read a CSV of joint angles into a :class:`JointTrajectory` (degrees, flexion positive).

    Parameters
    ----------
    path
        The CSV file; its first row is the header.
    fmt
        Column mapping, units and sign convention; ``None`` means the project's own format
        (headers = joint names, degrees, flexion positive).
    rate_hz
        Frame rate when the file has no time column.

    Returns
    -------
    JointTrajectory

    Raises
    ------
    GloveDataError
        A header is missing, a value is not a number, the columns disagree in length, the time
        stamps are not increasing, or values declared as radians are too large to be radians.
        The message names the file and the column.
    """
    path = Path(path)
    fmt = fmt or CsvFormat()
    if fmt.time_column is None and rate_hz is None:
        raise ValueError(f"{path}: no time column declared, so rate_hz is required")
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh, delimiter=fmt.delimiter))
    except OSError as exc:
        raise GloveDataError(f"{path}: cannot read ({exc})") from None
    if not rows:
        raise GloveDataError(f"{path}: empty file, expected a header row of column names")
    header = [h.strip() for h in rows[0]]
    data = [r for r in rows[1:] if any(c.strip() for c in r)]
    if not data:
        raise GloveDataError(f"{path}: header but no data rows")
    position: dict[str, int] = {}
    for joint in JOINT_NAMES:
        col = fmt.header_for(joint)
        if col not in header:
            raise GloveDataError(f"{path}: column {col!r} (joint {joint!r}) not in header {header}")
        position[joint] = header.index(col)
    if fmt.time_column is not None and fmt.time_column not in header:
        raise GloveDataError(f"{path}: time column {fmt.time_column!r} not in header {header}")
    needed = max(position.values())
    angles = np.empty((len(data), N_JOINTS))
    for r, row in enumerate(data):
        line = r + 2
        if len(row) <= needed:
            missing = [fmt.header_for(j) for j in JOINT_NAMES if position[j] >= len(row)]
            raise GloveDataError(
                f"{path}: line {line} has {len(row)} fields; column {missing[0]!r} is missing"
            )
        for c, joint in enumerate(JOINT_NAMES):
            angles[r, c] = _parse_float(row[position[joint]], path, fmt.header_for(joint), line)
    for c, joint in enumerate(JOINT_NAMES):
        bad = ~np.isfinite(angles[:, c])
        if bad.any():
            raise GloveDataError(
                f"{path}: column {fmt.header_for(joint)!r} has {int(bad.sum())} non-finite values"
            )
        if fmt.units == "rad" and np.abs(angles[:, c]).max() > _MAX_RADIANS:
            raise GloveDataError(
                f"{path}: column {fmt.header_for(joint)!r} declared in radians but reaches "
                f"{np.abs(angles[:, c]).max():.1f}; is the file in degrees?"
            )
    if fmt.units == "rad":
        angles = np.degrees(angles)
    angles = angles * np.array([fmt.sign_for(j) for j in JOINT_NAMES])
    times = None
    if fmt.time_column is not None:
        ti = header.index(fmt.time_column)
        times = np.array(
            [_parse_float(row[ti], path, fmt.time_column, r + 2) for r, row in enumerate(data)]
        )
        times = times * fmt.time_scale
        if np.any(np.diff(times) <= 0):
            first = int(np.flatnonzero(np.diff(times) <= 0)[0]) + 3
            raise GloveDataError(
                f"{path}: column {fmt.time_column!r} is not strictly increasing (line {first})"
            )
    return JointTrajectory(
        angles=angles, times=times, rate_hz=rate_hz if times is None else None, source=str(path)
    )


def write_trajectory_csv(path: str | Path, angles: np.ndarray, *, decimals: int = 4) -> Path:
    """Write ``(T, 20)`` joint angles (degrees) as CSV with a header of the joint names.

    Parameters
    ----------
    path
        Output file (parent folders are created).
    angles
        ``(T, 20)`` degrees in :data:`JOINT_NAMES` order.
    decimals
        Decimal places written (4 keeps 1e-4 deg, far below glove resolution).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    angles = np.asarray(angles, dtype=float)
    if angles.ndim != 2 or angles.shape[1] != N_JOINTS:
        raise ValueError(f"angles must have shape (T, {N_JOINTS}), got {angles.shape}")
    if not np.all(np.isfinite(angles)):
        raise ValueError("angles contain non-finite values; refusing to write them")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        fh.write(",".join(JOINT_NAMES) + "\n")
        for row in np.round(angles, decimals):
            # "+ 0.0" turns -0.0 into 0.0 so equal angles always print equally.
            fh.write(",".join(f"{v + 0.0:.{decimals}f}" for v in row) + "\n")
    return path


def read_trajectory_csv(path: str | Path, *, rate_hz: float = 30.0) -> JointTrajectory:
    """Read a trajectory written by :func:`write_trajectory_csv` (the project's CSV format).

    Parameters
    ----------
    path
        CSV with a header of exactly the 20 joint names.
    rate_hz
        Frame rate of the file (the project's exports are 30 Hz).

    Returns
    -------
    JointTrajectory
    """
    return load_csv_trajectory(path, CsvFormat(), rate_hz=rate_hz)
