"""Run results as typed records: what a run returns, what a worker pickles back, what reports read.

A finished run is a :class:`RunRecord`: the identifiers (method, seed, the sweep's key and grid
point), the method's settings, the sequence's description, the summary numbers
(:class:`RunSummary`) and the per-frame arrays (:class:`RunFrames`). A run that raised is a
:class:`RunFailure`. Both are frozen dataclasses of plain values and numpy arrays, so worker
processes (a process pool, Dask) return them as they are.

No record holds CSV text: the writers (:mod:`experiments.experiment`, :mod:`experiments.sweep`)
format :meth:`RunFrames.frames_columns` and :meth:`RunFrames.trajectory_columns` with
:func:`experiments.io.format_csv` where the files are written, and
:meth:`RunFrames.from_columns` reads ``frames.csv`` back (floats are written exactly, so a
record read back writes the same bytes).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypeAlias

import numpy as np

from experiments.smoothing import SmoothedEstimate
from hand.model.keypoints import KEYPOINT_NAMES

__all__ = [
    "RunSummary",
    "RunFrames",
    "RunRecord",
    "RunFailure",
    "RunOutcome",
    "POSE_LABELS",
]

#: The global pose's columns, in the order the model projects them (a prefix of these).
POSE_LABELS: tuple[str, ...] = ("tx", "ty", "rotation", "scale", "roll", "pitch")

# summary keys written only by runs of a method with a smoother
_SMOOTHER_KEYS = ("smoothed_mean_joint_error_deg", "smoothed_mean_tip_error_px", "smoother")


@dataclass(frozen=True)
class RunSummary:
    """The summary numbers of one run (:func:`experiments.metrics.summarise_run` and more).

    The fields are in the order ``summary.json`` lists them; ``None`` where nothing was
    measured (no truth, no fingertip truth).

    Attributes
    ----------
    tracked_fraction
        Frames before the loss over all frames.
    lost_at_frame
        The first frame of the loss (``None``: never lost).
    mean_joint_error_deg, mean_tip_error_px
        Mean errors over the frames with truth.
    fps
        Frames per second of filtering (timing: differs between runs of one config).
    n_particles
        The method's N.
    on_track_fraction
        Frames within the loss threshold, over the frames with truth.
    recovered_frames
        Frames back within the threshold after the loss.
    n_frames
        Frames of the run.
    median_ess, degenerate_fraction
        The effective sample size's median, and the fraction of frames where it is below
        :data:`experiments.metrics.DEGENERATE_ESS`.
    evals_per_frame
        Likelihood evaluations per frame (frame 0 excluded).
    smoothed_mean_joint_error_deg, smoothed_mean_tip_error_px, smoother
        The smoothed estimate's mean errors and the smoother's description (a method with a
        ``smoother`` only; ``smoother`` is ``None`` otherwise).
    extra
        Summary keys not listed above (written after them, in their order).
    """

    n_particles: int
    n_frames: int
    tracked_fraction: float | None = None
    lost_at_frame: int | None = None
    mean_joint_error_deg: float | None = None
    mean_tip_error_px: float | None = None
    fps: float | None = None
    on_track_fraction: float | None = None
    recovered_frames: int | None = None
    median_ess: float | None = None
    degenerate_fraction: float | None = None
    evals_per_frame: float | None = None
    smoothed_mean_joint_error_deg: float | None = None
    smoothed_mean_tip_error_px: float | None = None
    smoother: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    #: The order of the keys in ``summary.json`` (``extra`` follows).
    KEY_ORDER = (
        "tracked_fraction",
        "lost_at_frame",
        "mean_joint_error_deg",
        "mean_tip_error_px",
        "fps",
        "n_particles",
        "on_track_fraction",
        "recovered_frames",
        "n_frames",
        "median_ess",
        "degenerate_fraction",
        "evals_per_frame",
        *_SMOOTHER_KEYS,
    )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSummary:
        """The summary of a ``summary.json`` entry or a :func:`summarise_run` dict.

        Raises
        ------
        KeyError
            Without ``n_particles`` or ``n_frames``.
        """
        missing = [k for k in ("n_particles", "n_frames") if k not in data]
        if missing:
            raise KeyError(f"a run's summary needs {' and '.join(missing)}")
        known = {k: data[k] for k in cls.KEY_ORDER if k in data}
        extra = {k: v for k, v in data.items() if k not in known}
        return cls(**known, extra=extra)

    def to_dict(self) -> dict[str, Any]:
        """The summary as ``summary.json`` writes it (the smoother's keys only with one)."""
        keys = self.KEY_ORDER if self.smoother is not None else self.KEY_ORDER[:-3]
        return {**{k: getattr(self, k) for k in keys}, **self.extra}


@dataclass(frozen=True, eq=False)
class RunFrames:
    """The per-frame outputs of one run (``T`` frames, ``J`` joints, ``P`` pose values).

    Attributes
    ----------
    joint_names
        The model's joints (the columns of ``estimate_angles``).
    pose_labels
        The global pose's values (the columns of ``estimate_pose``), a prefix of
        :data:`POSE_LABELS`.
    estimate_angles
        ``(T, J)`` the weighted mean's joint angles, degrees.
    estimate_pose
        ``(T, P)`` its global pose, as the model projects it.
    joint_error
        ``(T,)`` RMS joint-angle error, degrees (NaN without truth).
    tip_error
        ``(T,)`` mean fingertip error, pixels (NaN without fingertip truth).
    ess
        ``(T,)`` effective sample size.
    ess_fraction
        ``(T,)`` ``ess / N``.
    resampled
        ``(T,)`` bool, whether the frame resampled.
    log_evidence_increments
        ``(T,)`` the log marginal likelihood's increments.
    estimate_std
        ``(T, J)`` the posterior's weighted standard deviation of each joint angle, degrees.
    smoothed
        The smoothed estimate, for a method with a ``smoother``.
    keypoints
        ``(T, 21, 2)`` the estimate's keypoints (:data:`hand.model.keypoints.KEYPOINT_NAMES`)
        for the cardboard hand, else ``None``.
    frame_numbers
        ``(T,)`` the frames' numbers (``keypoints_2d.csv``'s ``frame``, numbered as the input
        keypoint file numbers them).
    keypoint_error
        ``(T,)`` mean keypoint error against 2-D keypoint truth (``None`` without it).
    """

    joint_names: tuple[str, ...]
    pose_labels: tuple[str, ...]
    estimate_angles: np.ndarray
    estimate_pose: np.ndarray
    joint_error: np.ndarray
    tip_error: np.ndarray
    ess: np.ndarray
    ess_fraction: np.ndarray
    resampled: np.ndarray
    log_evidence_increments: np.ndarray
    estimate_std: np.ndarray | None = None
    smoothed: SmoothedEstimate | None = None
    keypoints: np.ndarray | None = None
    frame_numbers: np.ndarray | None = None
    keypoint_error: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        """``T``."""
        return int(self.tip_error.shape[0])

    @property
    def log_evidence(self) -> float:
        """The log marginal likelihood of the whole sequence."""
        return float(np.sum(self.log_evidence_increments))

    def trajectory_columns(self) -> dict[str, np.ndarray]:
        """The estimated joint angles as a trajectory CSV's columns (joint names, degrees).

        The file reads back as ``sequence.source: trajectory`` and with ``handsmc render``.
        """
        return {name: self.estimate_angles[:, i] for i, name in enumerate(self.joint_names)}

    def smoothed_trajectory_columns(self) -> dict[str, np.ndarray] | None:
        """The smoothed joint angles as a trajectory CSV's columns (``None`` without)."""
        if self.smoothed is None:
            return None
        return {name: self.smoothed.angles[:, i] for i, name in enumerate(self.joint_names)}

    def frames_columns(self) -> dict[str, np.ndarray]:
        """The columns of ``frames.csv``, in order."""
        cols: dict[str, np.ndarray] = {
            "frame": (
                np.arange(self.n_frames) if self.frame_numbers is None
                else np.asarray(self.frame_numbers, dtype=int)
            ),  # fmt: skip
            "joint_error_deg": self.joint_error,
            "tip_error_px": self.tip_error,
            **({} if self.keypoint_error is None else {"keypoint_error_px": self.keypoint_error}),
            "ess": self.ess,
            "ess_fraction": self.ess_fraction,
            "resampled": self.resampled,
            "log_evidence_increment": self.log_evidence_increments,
        }
        for i, lab in enumerate(self.pose_labels):
            cols[f"est_{lab}"] = self.estimate_pose[:, i]
        for i, name in enumerate(self.joint_names):
            cols[f"est_{name}"] = self.estimate_angles[:, i]
        if self.estimate_std is not None:
            for i, name in enumerate(self.joint_names):
                cols[f"std_{name}"] = self.estimate_std[:, i]
        if self.smoothed is not None:
            sm = self.smoothed
            cols["smoothed_joint_error_deg"] = sm.joint_error
            cols["smoothed_tip_error_px"] = sm.tip_error
            for i, lab in enumerate(self.pose_labels):
                cols[f"smoothed_{lab}"] = sm.pose[:, i]
            for i, name in enumerate(self.joint_names):
                cols[f"smoothed_{name}"] = sm.angles[:, i]
        return cols

    @classmethod
    def from_columns(
        cls, columns: Mapping[str, np.ndarray], smoother: str | None = None
    ) -> RunFrames:
        """The inverse of :meth:`frames_columns` (e.g. ``frames.csv`` read back by
        :func:`experiments.io.parse_csv`).

        Parameters
        ----------
        columns
            The columns of one run (a stacked file's ``seed`` column is ignored).
        smoother
            The smoother's description (its summary's ``smoother``); the smoothed estimate
            is read back when the ``smoothed_*`` columns are there. Its ``seconds`` are not
            in the file (NaN).

        Raises
        ------
        KeyError
            When a column :meth:`frames_columns` always writes is missing.
        """
        names = [n for n in columns if n not in ("seed", "frame")]
        poses = tuple(lab for lab in POSE_LABELS if f"est_{lab}" in columns)
        joints = tuple(n[4:] for n in names if n.startswith("est_") and n[4:] not in poses)

        def stack(prefix: str, labels: tuple[str, ...]) -> np.ndarray:
            n = len(columns["tip_error_px"])
            if not labels:
                return np.empty((n, 0))
            return np.stack([np.asarray(columns[prefix + lab], dtype=float) for lab in labels], 1)

        smoothed = None
        if "smoothed_tip_error_px" in columns:
            smoothed = SmoothedEstimate(
                angles=stack("smoothed_", joints),
                pose=stack("smoothed_", poses),
                joint_error=np.asarray(columns["smoothed_joint_error_deg"], dtype=float),
                tip_error=np.asarray(columns["smoothed_tip_error_px"], dtype=float),
                seconds=float("nan"),
                description=smoother or "",
            )
        has_std = bool(joints) and all(f"std_{j}" in columns for j in joints)
        return cls(
            joint_names=joints,
            pose_labels=poses,
            estimate_angles=stack("est_", joints),
            estimate_pose=stack("est_", poses),
            joint_error=np.asarray(columns["joint_error_deg"], dtype=float),
            tip_error=np.asarray(columns["tip_error_px"], dtype=float),
            ess=np.asarray(columns["ess"], dtype=float),
            ess_fraction=np.asarray(columns["ess_fraction"], dtype=float),
            resampled=np.asarray(columns["resampled"]).astype(bool),
            log_evidence_increments=np.asarray(columns["log_evidence_increment"], dtype=float),
            estimate_std=stack("std_", joints) if has_std else None,
            smoothed=smoothed,
            keypoint_error=(
                np.asarray(columns["keypoint_error_px"], dtype=float)
                if "keypoint_error_px" in columns
                else None
            ),
        )

    def keypoints_columns(self, seed: int) -> dict[str, np.ndarray] | None:
        """The columns of ``keypoints_2d.csv`` for one seed (``None`` without keypoints):
        ``seed, frame`` and ``<name>_u, <name>_v`` of the 21 keypoints."""
        if self.keypoints is None:
            return None
        frames = np.arange(self.n_frames) if self.frame_numbers is None else self.frame_numbers
        cols: dict[str, np.ndarray] = {
            "seed": np.full(self.n_frames, seed, dtype=int),
            "frame": np.asarray(frames, dtype=int),
        }
        for k, name in enumerate(KEYPOINT_NAMES):
            cols[f"{name}_u"] = self.keypoints[:, k, 0]
            cols[f"{name}_v"] = self.keypoints[:, k, 1]
        return cols


@dataclass(frozen=True, eq=False)
class RunRecord:
    """A finished run: identifiers, settings, the sequence, the summary and the frames.

    Attributes
    ----------
    method, seed
        The method's name and the seed number.
    state_space, weighting, n_particles
        The method's settings.
    sequence
        The sequence's description (:meth:`experiments.scene.Scene.sequence_info`).
    summary
        The summary numbers.
    frames
        The per-frame outputs (``None`` for a sweep's run read back from its
        ``result.json``).
    log_evidence
        The log marginal likelihood of the sequence (``None`` when not known).
    timing
        Seconds: ``sequence_s``, ``filter_s``, ``wall_s`` (and ``smoother_s``); empty for a
        run read back from ``frames.csv``.
    key, point
        The sweep's run key (the resolved config's hash) and grid values (``""`` and ``{}``
        outside sweeps).
    """

    method: str
    seed: int
    state_space: str | None
    weighting: str | None
    n_particles: int
    sequence: dict[str, Any]
    summary: RunSummary
    frames: RunFrames | None = None
    log_evidence: float | None = None
    timing: dict[str, float] = field(default_factory=dict)
    key: str = ""
    point: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """``True``: the run finished."""
        return True

    @property
    def status(self) -> str:
        """``"ok"``."""
        return "ok"

    def replace(self, **changes: Any) -> RunRecord:
        """A copy with ``changes`` (:func:`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class RunFailure:
    """A run that raised: its identifiers, the error and the traceback.

    Attributes
    ----------
    method, seed
        The method's name and the seed number.
    error
        ``"ExceptionType: message"``.
    traceback
        The formatted traceback.
    timing
        ``wall_s``: seconds until it raised.
    key, point
        As in :class:`RunRecord`.
    """

    method: str
    seed: int
    error: str
    traceback: str
    timing: dict[str, float] = field(default_factory=dict)
    key: str = ""
    point: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """``False``: the run raised."""
        return False

    @property
    def status(self) -> str:
        """``"failed"``."""
        return "failed"

    @property
    def sequence(self) -> None:
        """Not known for a failed run."""
        return None

    def replace(self, **changes: Any) -> RunFailure:
        """A copy with ``changes`` (:func:`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)


#: What a run gives: a finished run or a failure.
RunOutcome: TypeAlias = RunRecord | RunFailure
