"""Tracking metrics, defined once for every experiment.

Definitions
-----------
joint-angle error (degrees)
    per frame, the RMS over the J joints (20 for the hand) of the difference between the
    estimate and the truth, the estimate being the particles' weighted mean mapped to joint
    angles (in configuration space the weighted mean of X is mapped through the PCA model,
    ``theta = theta_0 + P X``; the map is affine, so this equals the weighted mean of the
    particles' joint angles).
fingertip error (pixels)
    per frame, the mean over the fingertips (the model's end effectors: the 5 distal
    phalanges' tips for the hand) of the 2-D distance between the tip as the model projects
    the estimate and as it projects the truth.
lost
    track is lost from the first frame of the first run of at least ``run`` (10) consecutive
    frames whose fingertip error exceeds ``fraction`` (10 %) of the hand length in pixels;
    ``lost_at_frame`` is that frame's index (0-based), ``None`` when it never happens.
tracked fraction
    frames before the loss divided by the number of frames (1.0 when never lost); ``None``
    when no frame has a fingertip truth (nothing was measured, so nothing is claimed).
on-track fraction
    frames whose fingertip error is within the threshold, over the frames with truth, before
    *or after* a loss; ``recovered_frames`` counts the frames within the threshold after the
    loss (a tracker that drifts off and comes back).
degenerate frames
    frames whose ESS is below :data:`DEGENERATE_ESS` (about one particle carries all the
    weight); when that holds on most frames the filter has degenerated to a greedy search
    around one hypothesis (:func:`is_degenerate`).
ranking
    methods are ranked by the mean fingertip error over all frames with truth, lower first
    (the area under each curve of ``error_vs_frame.png``), then by the mean joint-angle
    error; the report's "best" and "worst" overlays are the first and the last of that
    ranking (:func:`rank_key`).

Frames without ground truth have NaN errors; a NaN never counts as above the threshold.

Examples
--------
>>> import numpy as np
>>> from experiments.metrics import lost_at_frame, tracked_fraction
>>> err = np.r_[np.zeros(5), np.full(12, 50.0), np.zeros(3)]
>>> lost_at_frame(err, threshold=18.0, run=10)
5
>>> tracked_fraction(5, len(err))
0.25
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = [
    "keypoint_errors_px",
    "jitter_px",
    "joint_angle_error_deg",
    "fingertip_error_px",
    "fingertips",
    "loss_threshold_px",
    "lost_at_frame",
    "tracked_fraction",
    "summarise_run",
    "aggregate_runs",
    "on_track_fraction",
    "recovered_frames",
    "ess_summary",
    "is_degenerate",
    "rank_key",
    "SUMMARY_KEYS",
    "DEGENERATE_ESS",
]

#: The keys of a run summary (:func:`summarise_run`) that reports tabulate.
SUMMARY_KEYS: tuple[str, ...] = (
    "tracked_fraction",
    "lost_at_frame",
    "mean_joint_error_deg",
    "mean_tip_error_px",
    "fps",
    "n_particles",
    "on_track_fraction",
    "recovered_frames",
    "degenerate_fraction",
    "median_ess",
)

#: A frame whose ESS is below this is *degenerate*: about one particle carries the weight.
DEGENERATE_ESS: float = 2.0
#: A run (or a method, over its runs) is flagged when this fraction of frames is degenerate.
DEGENERATE_SHARE: float = 0.5


def _as_2d(a: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"{name} must be (T, J), got shape {a.shape}")
    return a


def joint_angle_error_deg(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Per-frame RMS joint-angle error in degrees.

    Parameters
    ----------
    estimate, truth
        ``(T, J)`` joint angles in degrees.

    Returns
    -------
    numpy.ndarray
        ``(T,)``: ``sqrt(mean_j (estimate - truth)^2)``.
    """
    e, t = _as_2d(estimate, "estimate"), _as_2d(truth, "truth")
    if e.shape != t.shape:
        raise ValueError(f"estimate {e.shape} and truth {t.shape} must have the same shape")
    return np.sqrt(np.mean((e - t) ** 2, axis=1))


def fingertip_error_px(estimate_tips: np.ndarray, truth_tips: np.ndarray) -> np.ndarray:
    """Per-frame mean 2-D distance between estimated and true fingertips, pixels.

    Parameters
    ----------
    estimate_tips, truth_tips
        ``(T, F, 2)`` image positions of the F fingertips.

    Returns
    -------
    numpy.ndarray
        ``(T,)``.
    """
    e = np.asarray(estimate_tips, dtype=float)
    t = np.asarray(truth_tips, dtype=float)
    if e.ndim != 3 or e.shape[-1] != 2 or e.shape != t.shape:
        raise ValueError(
            f"tips must both be (T, F, 2) with equal shapes, got {e.shape} and {t.shape}"
        )
    return np.linalg.norm(e - t, axis=-1).mean(axis=1)


def keypoint_errors_px(
    estimate: np.ndarray, truth: np.ndarray, tips: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame mean keypoint error and mean fingertip error against 2-D keypoint truth.

    Points (and frames) the truth does not give (NaN) are left out: a frame without any
    truth is NaN in both.

    Parameters
    ----------
    estimate, truth
        ``(T, K, 2)`` keypoints (pixels).
    tips
        The indices of the fingertips among the K keypoints.

    Returns
    -------
    keypoint_error, tip_error : numpy.ndarray
        ``(T,)`` each.

    Examples
    --------
    >>> est = np.zeros((1, 3, 2)); truth = np.array([[[3.0, 4.0], [0.0, 1.0], [np.nan, 0]]])
    >>> keypoint_errors_px(est, truth, (1, 2))
    (array([3.]), array([1.]))
    """
    e = np.asarray(estimate, dtype=float)
    t = np.asarray(truth, dtype=float)
    if e.ndim != 3 or e.shape[-1] != 2 or e.shape != t.shape:
        raise ValueError(
            f"keypoints must both be (T, K, 2) with equal shapes, got {e.shape} and {t.shape}"
        )
    dist = np.linalg.norm(e - t, axis=-1)  # NaN where the truth is missing
    given = np.isfinite(dist)
    with np.errstate(invalid="ignore"):
        every = np.where(given.any(axis=1), np.nansum(dist, axis=1) / given.sum(axis=1), np.nan)
        d_tip, g_tip = dist[:, list(tips)], given[:, list(tips)]
        tip = np.where(g_tip.any(axis=1), np.nansum(d_tip, axis=1) / g_tip.sum(axis=1), np.nan)
    return every, tip


def jitter_px(keypoints: np.ndarray, truth: np.ndarray) -> float | None:
    """Mean frame-to-frame change of the keypoint error vector, pixels (``None``: too few).

    ``|(e_t - g_t) - (e_{t-1} - g_{t-1})|`` averaged over keypoints and consecutive frames
    where both are given: how much the estimate shakes about the truth, whatever its bias.
    """
    err = np.asarray(keypoints, dtype=float) - np.asarray(truth, dtype=float)
    step = np.linalg.norm(np.diff(err, axis=0), axis=-1)
    step = step[np.isfinite(step)]
    return float(step.mean()) if step.size else None


def fingertips(model: Any, joint_angles: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Image positions ``(T, F, 2)`` of ``model.end_effectors``' tips for T poses.

    Parameters
    ----------
    model
        A ``hand.ArticulatedModel`` (``project``, ``link_names``, ``end_effectors``).
    joint_angles
        ``(T, J)`` degrees.
    pose
        ``(T, 2)`` or ``(T, 4)`` global pose as ``model.project`` takes it.

    Returns
    -------
    numpy.ndarray
        ``(T, F, 2)`` image coordinates, in ``model.end_effectors`` order.
    """
    proj = model.project(np.asarray(joint_angles, dtype=float), np.asarray(pose, dtype=float))
    tips = getattr(proj, "end_effector_tips", None)
    if tips is not None:
        return np.asarray(tips() if callable(tips) else tips)
    names = list(model.link_names)
    idx = [names.index(n) for n in model.end_effectors]
    return np.asarray(proj.tip)[:, idx, :]


def loss_threshold_px(hand_length_px: float, fraction: float = 0.1) -> float:
    """The fingertip error beyond which a frame counts as off-track: ``fraction * HL``.

    Parameters
    ----------
    hand_length_px
        Hand length HL in pixels (> 0).
    fraction
        Fraction of HL (> 0; default 10 %).

    Returns
    -------
    float
        The threshold in pixels.

    Raises
    ------
    ValueError
        If either argument is not positive.
    """
    if not hand_length_px > 0 or not fraction > 0:
        raise ValueError(
            f"hand_length_px and fraction must be positive, got {hand_length_px}, {fraction}"
        )
    return float(fraction * hand_length_px)


def lost_at_frame(tip_error: np.ndarray, threshold: float, run: int = 10) -> int | None:
    """First frame of the first run of >= ``run`` consecutive frames with error > threshold.

    Parameters
    ----------
    tip_error
        ``(T,)`` fingertip errors in pixels (NaN = no truth: never above the threshold).
    threshold
        Pixels (see :func:`loss_threshold_px`).
    run
        Minimum length of the run of bad frames.

    Returns
    -------
    int or None
        The 0-based frame index, or ``None`` if track is never lost.
    """
    if run < 1:
        raise ValueError(f"run must be >= 1, got {run}")
    err = np.asarray(tip_error, dtype=float)
    if err.ndim != 1:
        raise ValueError(f"tip_error must be (T,), got shape {err.shape}")
    bad = np.nan_to_num(err, nan=-np.inf) > threshold
    if bad.size < run:
        return None
    # windows of `run` frames that are all bad, found with a cumulative sum
    c = np.concatenate([[0], np.cumsum(bad)])
    full = np.flatnonzero(c[run:] - c[:-run] == run)
    return int(full[0]) if full.size else None


def tracked_fraction(lost_at: int | None, n_frames: int) -> float:
    """Frames before the loss over all frames (1.0 when never lost).

    Parameters
    ----------
    lost_at
        The frame where track was lost (:func:`lost_at_frame`), or ``None``.
    n_frames
        Number of frames (>= 1).

    Returns
    -------
    float
        ``lost_at / n_frames``, in ``[0, 1]``.
    """
    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    return 1.0 if lost_at is None else float(lost_at) / float(n_frames)


def on_track_fraction(tip_error: np.ndarray, threshold: float) -> float | None:
    """Frames with a fingertip error within ``threshold``, over the frames with truth.

    Returns ``None`` when no frame has truth (all NaN).

    Examples
    --------
    >>> on_track_fraction(np.array([1.0, 30.0, np.nan, 2.0]), threshold=10.0)
    0.6666666666666666
    """
    err = np.asarray(tip_error, dtype=float)
    known = np.isfinite(err)
    if not known.any():
        return None
    return float(np.count_nonzero(err[known] <= threshold) / np.count_nonzero(known))


def recovered_frames(tip_error: np.ndarray, threshold: float, lost_at: int | None) -> int:
    """Frames within ``threshold`` after the loss at ``lost_at`` (0 when never lost).

    Examples
    --------
    >>> err = np.r_[np.zeros(3), np.full(10, 50.0), np.zeros(4)]
    >>> recovered_frames(err, 10.0, lost_at_frame(err, 10.0, run=10))
    4
    """
    if lost_at is None:
        return 0
    err = np.asarray(tip_error, dtype=float)[lost_at:]
    return int(np.count_nonzero(np.isfinite(err) & (err <= threshold)))


def ess_summary(ess: np.ndarray, n_particles: int) -> dict[str, Any]:
    """``median_ess`` and ``degenerate_fraction`` (frames with ESS < :data:`DEGENERATE_ESS`).

    Examples
    --------
    >>> ess_summary(np.array([1.0, 1.2, 50.0]), 100)["degenerate_fraction"]
    0.6666666666666666
    """
    e = np.asarray(ess, dtype=float)
    e = e[np.isfinite(e)]
    if e.size == 0:
        return {"median_ess": None, "degenerate_fraction": None}
    return {
        "median_ess": float(np.median(e)),
        "degenerate_fraction": float(np.count_nonzero(e < DEGENERATE_ESS) / e.size),
    }


def is_degenerate(summary: Mapping[str, Any]) -> bool:
    """Whether a run (or aggregate) summary has degenerate weights on most frames.

    True when ``degenerate_fraction`` exceeds :data:`DEGENERATE_SHARE` and the run had
    more than a handful of particles (with N <= 3 an ESS below 2 says nothing).
    """
    frac = summary.get("degenerate_fraction")
    n = summary.get("n_particles") or 0
    return frac is not None and frac > DEGENERATE_SHARE and n > 3


def rank_key(summary: Mapping[str, Any] | None) -> tuple[float, float]:
    """Sort key of the ranking (lower is better): mean tip error, then mean joint error.

    A summary without either error sorts last.
    """
    s = summary or {}
    tip, joint = s.get("mean_tip_error_px"), s.get("mean_joint_error_deg")
    return (
        math.inf if tip is None else float(tip),
        math.inf if joint is None else float(joint),
    )


def nanmean_or_none(a: np.ndarray) -> float | None:
    """The mean over the entries that are not NaN, ``None`` when none is finite."""
    a = np.asarray(a, dtype=float)
    if a.size == 0 or not np.isfinite(a).any():
        return None
    return float(np.nanmean(a))


def summarise_run(
    joint_error: np.ndarray,
    tip_error: np.ndarray,
    seconds: float,
    n_particles: int,
    hand_length_px: float,
    fraction: float = 0.1,
    run: int = 10,
    ess: np.ndarray | None = None,
) -> dict[str, Any]:
    """The summary of one run (one method, one seed): the :data:`SUMMARY_KEYS`.

    ``mean_*`` are means over all frames (NaN frames skipped; ``None`` if there is no truth);
    ``fps`` is frames per second of filtering (observation processing excluded). Without any
    fingertip truth, ``tracked_fraction``, ``lost_at_frame`` and ``on_track_fraction`` are
    ``None``: nothing was measured.

    Parameters
    ----------
    joint_error, tip_error
        ``(T,)`` per-frame errors (:func:`joint_angle_error_deg`, :func:`fingertip_error_px`).
    seconds
        Wall-clock seconds of filtering.
    n_particles
        Number of particles of the run.
    hand_length_px, fraction, run
        The loss rule: ``run`` consecutive frames with a tip error above ``fraction`` of
        the hand length in pixels.
    ess
        ``(T,)`` effective sample sizes (for ``median_ess`` and ``degenerate_fraction``;
        ``None`` leaves them ``None``).

    Returns
    -------
    dict
        The :data:`SUMMARY_KEYS` and ``n_frames``.
    """
    tip = np.asarray(tip_error, dtype=float)
    n = int(tip.shape[0])
    threshold = loss_threshold_px(hand_length_px, fraction)
    measured = bool(np.isfinite(tip).any())
    lost = lost_at_frame(tip, threshold, run) if measured else None
    out = {
        "tracked_fraction": tracked_fraction(lost, n) if measured else None,
        "lost_at_frame": lost,
        "mean_joint_error_deg": nanmean_or_none(joint_error),
        "mean_tip_error_px": nanmean_or_none(tip),
        "fps": float(n / seconds) if seconds > 0 else None,
        "n_particles": int(n_particles),
        "on_track_fraction": on_track_fraction(tip, threshold),
        "recovered_frames": recovered_frames(tip, threshold, lost) if measured else None,
        "n_frames": n,
    }
    ess_keys = {"median_ess": None, "degenerate_fraction": None}
    out.update(ess_summary(ess, n_particles) if ess is not None else ess_keys)
    return out


_AGGREGATED = (
    "evals_per_frame",
    "tracked_fraction",
    "mean_joint_error_deg",
    "mean_tip_error_px",
    "fps",
    "on_track_fraction",
    "recovered_frames",
    "degenerate_fraction",
    "median_ess",
    "smoothed_mean_joint_error_deg",  # only in runs of a method with a smoother
    "smoothed_mean_tip_error_px",
)


def aggregate_runs(
    per_seed: Mapping[Any, Mapping[str, Any]] | Sequence[Mapping[str, Any]],
) -> dict[str, Any]:
    """Aggregate per-seed summaries of one method.

    Means (and standard deviations, ``*_std``) over seeds of ``tracked_fraction``, the mean
    errors, ``fps``, ``on_track_fraction``, ``recovered_frames``, ``degenerate_fraction`` and
    ``median_ess``; ``lost_at_frame`` is the mean over the seeds that lost track (``None``
    when none did), ``n_lost`` counts them and ``lost_frames`` lists them per run.

    Parameters
    ----------
    per_seed
        :func:`summarise_run` dicts, as a mapping ``seed -> summary`` or a sequence.

    Returns
    -------
    dict
        ``n_seeds``, the means and ``*_std`` above, ``lost_at_frame``, ``n_lost``,
        ``n_particles`` and ``n_frames``.

    Raises
    ------
    ValueError
        If there is no run.
    """
    rows = list(per_seed.values()) if isinstance(per_seed, Mapping) else list(per_seed)
    if not rows:
        raise ValueError("aggregate_runs needs at least one run")
    out: dict[str, Any] = {"n_seeds": len(rows)}
    for key in _AGGREGATED:
        vals = [r[key] for r in rows if r.get(key) is not None and math.isfinite(r[key])]
        out[key] = float(np.mean(vals)) if vals else None
        out[f"{key}_std"] = float(np.std(vals)) if vals else None
    lost = [r["lost_at_frame"] for r in rows if r.get("lost_at_frame") is not None]
    out["lost_at_frame"] = float(np.mean(lost)) if lost else None
    out["n_lost"] = len(lost)
    out["lost_frames"] = [r.get("lost_at_frame") for r in rows]
    out["measured"] = any(r.get("tracked_fraction") is not None for r in rows)
    out["n_particles"] = rows[0]["n_particles"]
    out["n_frames"] = rows[0].get("n_frames")
    return out
