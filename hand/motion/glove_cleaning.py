"""Cleaning of recorded glove trajectories, reported rather than hidden.

Three steps, each counted in a :class:`CleaningReport`:

1. **Repeated rows.** A glove that updates slower than its logger leaves runs of identical
   rows (the whole glove packet repeated); only the first row of each run is a real sample
   (its time stamp is when the new reading arrived). The last row of a trial is kept even
   when it repeats, so the trial keeps its duration. Rows whose time stamp does not increase
   are dropped as well (counted apart).
2. **Anatomical limits** (:data:`hand.model.joints.JOINT_LIMITS`). Values outside are either
   clipped to the limit or their whole row is dropped; counted per joint and direction.
3. **Resampling** to a uniform frame rate by linear interpolation between the real samples.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict

from hand.model.joints import JOINT_NAMES, N_JOINTS, limits_array
from hand.motion.trajectory import JointTrajectory

__all__ = [
    "CleaningReport",
    "LimitPolicy",
    "drop_repeated_rows",
    "apply_limits",
    "resample",
    "clean_trajectory",
]

#: What cleaning does with values outside the joint limits: clip them, drop the rows, or keep them.
LimitPolicy = Literal["clip", "drop", "keep"]


def _zeros() -> dict[str, int]:
    return {n: 0 for n in JOINT_NAMES}


class CleaningReport(BaseModel):
    """Counts of what cleaning did to one or more trajectories.

    Attributes
    ----------
    n_trajectories
        Trajectories (trials) cleaned.
    n_rows_in
        Rows read.
    n_repeated_rows
        Rows dropped as exact repeats of the previous row (glove slower than the logger).
    n_nonincreasing_times
        Rows dropped because their time stamp did not increase.
    n_rows_out_of_limits
        Distinct rows (after de-duplication) with at least one value outside the limits.
    below_limit, above_limit
        Per joint: values below the lower / above the upper limit (after de-duplication).
    limit_policy
        ``"clip"``, ``"drop"`` (rows dropped) or ``"keep"`` (counted only).
    n_rows_dropped_out_of_limits
        Rows dropped by the ``"drop"`` policy.
    rate_hz
        Output frame rate, ``None`` when not resampled.
    n_frames_out
        Frames in the cleaned output.
    duration_s
        Total duration of the output.
    """

    model_config = ConfigDict(extra="forbid")

    n_trajectories: int = 0
    n_rows_in: int = 0
    n_repeated_rows: int = 0
    n_nonincreasing_times: int = 0
    n_rows_out_of_limits: int = 0
    below_limit: dict[str, int] = {}
    above_limit: dict[str, int] = {}
    limit_policy: LimitPolicy = "clip"
    n_rows_dropped_out_of_limits: int = 0
    rate_hz: float | None = None
    n_frames_out: int = 0
    duration_s: float = 0.0

    @classmethod
    def combine(cls, reports: Iterable[CleaningReport]) -> CleaningReport:
        """Sum the counts of several reports (same policy and rate expected)."""
        reports = list(reports)
        if not reports:
            return cls(below_limit=_zeros(), above_limit=_zeros())
        policies = {r.limit_policy for r in reports}
        rates = {r.rate_hz for r in reports}
        if len(policies) > 1 or len(rates) > 1:
            raise ValueError(
                f"cannot combine reports with different limit_policy {policies} or rate {rates}"
            )
        out = cls(limit_policy=reports[0].limit_policy, rate_hz=reports[0].rate_hz)
        for name in (
            "n_trajectories", "n_rows_in", "n_repeated_rows", "n_nonincreasing_times",
            "n_rows_out_of_limits", "n_rows_dropped_out_of_limits", "n_frames_out",
        ):  # fmt: skip
            setattr(out, name, sum(getattr(r, name) for r in reports))
        out.duration_s = float(sum(r.duration_s for r in reports))
        out.below_limit = {n: sum(r.below_limit.get(n, 0) for r in reports) for n in JOINT_NAMES}
        out.above_limit = {n: sum(r.above_limit.get(n, 0) for r in reports) for n in JOINT_NAMES}
        return out

    def summary(self) -> str:
        """A few human-readable lines (used by the rebuild command and the benchmark)."""
        out_lim = {
            n: (self.below_limit.get(n, 0), self.above_limit.get(n, 0))
            for n in JOINT_NAMES
            if self.below_limit.get(n, 0) or self.above_limit.get(n, 0)
        }
        lines = [
            f"{self.n_trajectories} trajectories, {self.n_rows_in} rows in",
            f"repeated rows dropped: {self.n_repeated_rows}"
            f" ({100.0 * self.n_repeated_rows / max(self.n_rows_in, 1):.1f} %),"
            f" non-increasing time stamps dropped: {self.n_nonincreasing_times}",
            f"rows with a value outside the joint limits: {self.n_rows_out_of_limits}"
            f" (policy {self.limit_policy}, rows dropped {self.n_rows_dropped_out_of_limits})",
        ]
        lines += [f"  {n}: {lo} below, {hi} above" for n, (lo, hi) in out_lim.items()]
        rate = "not resampled" if self.rate_hz is None else f"resampled at {self.rate_hz:g} Hz"
        lines.append(f"{self.n_frames_out} frames out ({rate}, {self.duration_s:.1f} s)")
        return "\n".join(lines)


def drop_repeated_rows(
    times: np.ndarray, angles: np.ndarray, compare: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Keep the first row of each run of identical rows, and increasing time stamps only.

    Parameters
    ----------
    times
        ``(n,)`` time stamps in seconds.
    angles
        ``(n, D)`` values.
    compare
        ``(n, C)`` values that decide what a repeat is (default ``angles``). For a glove, pass
        its full rows: a row is a repeat only when the whole glove packet repeats.

    Returns
    -------
    times, angles
        The kept rows.
    n_repeated
        Rows dropped as exact repeats of the previous row. The last row is always kept so the
        trial keeps its end time.
    n_nonincreasing
        Further rows dropped because their time stamp was not after the previous kept one.

    Examples
    --------
    >>> t = np.array([0.0, 0.1, 0.2, 0.3])
    >>> a = np.array([[1.0], [1.0], [2.0], [2.0]])
    >>> drop_repeated_rows(t, a)[2]
    1
    """
    times = np.asarray(times, dtype=float)
    angles = np.asarray(angles, dtype=float)
    if times.ndim != 1 or angles.ndim != 2 or angles.shape[0] != times.shape[0]:
        raise ValueError(
            f"times (n,) and angles (n, D) must agree, got {times.shape} and {angles.shape}"
        )
    compare = angles if compare is None else np.asarray(compare)
    n = times.shape[0]
    if compare.shape[0] != n:
        raise ValueError(f"compare must have {n} rows like times, got {compare.shape}")
    if n == 0:
        return times, angles, 0, 0
    keep = np.ones(n, dtype=bool)
    keep[1:] = np.any(compare[1:] != compare[:-1], axis=1)
    keep[-1] = True
    n_repeated = int(n - keep.sum())
    t, a = times[keep], angles[keep]
    # A time stamp must exceed the running maximum of the kept ones (handles jitter/resets).
    ok = np.ones(t.shape[0], dtype=bool)
    ok[1:] = t[1:] > np.maximum.accumulate(t)[:-1]
    return t[ok], a[ok], n_repeated, int((~ok).sum())


def apply_limits(
    angles: np.ndarray, policy: LimitPolicy = "clip"
) -> tuple[np.ndarray, np.ndarray, dict[str, int], dict[str, int]]:
    """Count and treat values outside :data:`hand.model.joints.JOINT_LIMITS`.

    Parameters
    ----------
    angles
        ``(n, 20)`` joint angles in degrees.
    policy
        ``"clip"`` to the limits, ``"drop"`` rows with any value outside, or ``"keep"``.

    Returns
    -------
    angles
        Treated angles (fewer rows under ``"drop"``).
    kept
        ``(n,)`` bool, rows kept.
    below, above
        Per joint name, the number of values below / above the limits.
    """
    angles = np.asarray(angles, dtype=float)
    if angles.ndim != 2 or angles.shape[1] != N_JOINTS:
        raise ValueError(f"angles must have shape (n, {N_JOINTS}), got {angles.shape}")
    if policy not in ("clip", "drop", "keep"):
        raise ValueError(f"policy must be 'clip', 'drop' or 'keep', got {policy!r}")
    lo, hi = limits_array()
    low, high = angles < lo, angles > hi
    below = {n: int(c) for n, c in zip(JOINT_NAMES, low.sum(0), strict=True)}
    above = {n: int(c) for n, c in zip(JOINT_NAMES, high.sum(0), strict=True)}
    kept = np.ones(angles.shape[0], dtype=bool)
    if policy == "clip":
        angles = np.clip(angles, lo, hi)
    elif policy == "drop":
        kept = ~np.any(low | high, axis=1)
        angles = angles[kept]
    return angles, kept, below, above


def resample(times: np.ndarray, angles: np.ndarray, rate_hz: float) -> np.ndarray:
    """Linearly interpolate samples at irregular ``times`` onto a uniform grid.

    The grid starts at ``times[0]`` and steps ``1 / rate_hz`` up to ``times[-1]``.

    Parameters
    ----------
    times
        ``(n,)`` strictly increasing time stamps in seconds.
    angles
        ``(n, D)`` values.
    rate_hz
        Output frame rate.

    Returns
    -------
    numpy.ndarray
        ``(T, D)`` resampled values, ``T = floor((t_last - t_first) * rate_hz) + 1``.
    """
    times = np.asarray(times, dtype=float)
    angles = np.asarray(angles, dtype=float)
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    if times.shape[0] == 0:
        return np.empty((0, angles.shape[1]))
    if np.any(np.diff(times) <= 0):
        raise ValueError("times must be strictly increasing (drop repeated rows first)")
    # The small epsilon keeps a grid point that lands on t_last despite rounding.
    n_out = int(np.floor((times[-1] - times[0]) * rate_hz + 1e-9)) + 1
    grid = times[0] + np.arange(n_out) / rate_hz
    return np.stack([np.interp(grid, times, angles[:, d]) for d in range(angles.shape[1])], 1)


def clean_trajectory(
    trajectory: JointTrajectory,
    *,
    rate_hz: float | None = 30.0,
    limits: LimitPolicy = "clip",
    compare: np.ndarray | None = None,
) -> tuple[JointTrajectory, CleaningReport]:
    """De-duplicate, apply the joint limits and resample one trajectory.

    Parameters
    ----------
    trajectory
        Input with time stamps (or a frame rate, then the frames are taken as time stamped).
    rate_hz
        Output frame rate, or ``None`` to keep the de-duplicated samples and their times.
    limits
        Limit policy, see :func:`apply_limits`.
    compare
        Values deciding what a repeated row is, see :func:`drop_repeated_rows`.

    Returns
    -------
    JointTrajectory
        The cleaned trajectory (uniform at ``rate_hz`` unless ``rate_hz`` is ``None``).
    CleaningReport
        What was done, with counts.
    """
    t0 = trajectory.frame_times
    t, a, n_rep, n_nonmono = drop_repeated_rows(t0, trajectory.angles, compare)
    lo, hi = limits_array()
    n_out_rows = int(np.any((a < lo) | (a > hi), axis=1).sum())
    a, kept, below, above = apply_limits(a, limits)
    t = t[kept]
    timing: dict[str, Any]
    if rate_hz is not None and t.shape[0] >= 1:
        a = resample(t, a, rate_hz)
        timing = {"rate_hz": rate_hz}
        duration = (a.shape[0] - 1) / rate_hz if a.shape[0] else 0.0
    else:
        timing = {"times": t}
        duration = float(t[-1] - t[0]) if t.shape[0] else 0.0
    out = JointTrajectory(
        angles=a,
        subject=trajectory.subject,
        obj=trajectory.obj,
        trial=trajectory.trial,
        source=trajectory.source,
        **timing,
    )
    report = CleaningReport(
        n_trajectories=1,
        n_rows_in=trajectory.n_frames,
        n_repeated_rows=n_rep,
        n_nonincreasing_times=n_nonmono,
        n_rows_out_of_limits=n_out_rows,
        below_limit=below,
        above_limit=above,
        limit_policy=limits,
        n_rows_dropped_out_of_limits=int((~kept).sum()),
        rate_hz=rate_hz,
        n_frames_out=out.n_frames,
        duration_s=float(duration),
    )
    return out, report
