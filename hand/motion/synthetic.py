"""Synthetic natural motion, for examples and unit tests (the benchmarks use real recordings).

The hand walks the manifold graph: from a basis configuration it moves to a neighbouring one
along the segment between them with minimum-jerk timing
(``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``, smooth start and stop), rests there a moment,
and moves on. Joint angles get a small, temporally smooth noise (first-order
autoregressive), every DIP follows its PIP (``DIP = 2/3 PIP``, the usual coupling), and the
angles are clipped to the joint limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from hand.model.joints import FINGERS, JOINT_NAMES, clip_to_limits
from hand.motion.natural_motion import NaturalMotionModel
from hand.motion.trajectory import JointTrajectory

__all__ = ["SyntheticMotion", "minimum_jerk", "generate_natural_motion"]

_PIP = np.array([JOINT_NAMES.index(f"{f}_pip") for f in FINGERS[1:]])
_DIP = np.array([JOINT_NAMES.index(f"{f}_dip") for f in FINGERS[1:]])


@dataclass(frozen=True)
class SyntheticMotion:
    """A generated motion.

    Attributes
    ----------
    angles
        ``(T, 20)`` joint angles in degrees (noise, DIP coupling and limits applied).
    configurations
        ``(T, k)`` the noise-free path in the configuration space.
    path
        Basis indices visited, in order (consecutive ones are graph neighbours).
    rate_hz
        Frame rate.
    """

    angles: np.ndarray
    configurations: np.ndarray
    path: tuple[int, ...]
    rate_hz: float

    def to_trajectory(self) -> JointTrajectory:
        """The angles as a :class:`JointTrajectory`."""
        return JointTrajectory(angles=self.angles, rate_hz=self.rate_hz, source="synthetic")


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress ``10 tau^3 - 15 tau^4 + 6 tau^5`` for ``tau`` in [0, 1]."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def generate_natural_motion(
    model: NaturalMotionModel,
    n_frames: int,
    rng: np.random.Generator,
    *,
    rate_hz: float = 30.0,
    speed_deg_s: float = 90.0,
    dwell_s: tuple[float, float] = (0.1, 0.5),
    noise_deg: float = 0.5,
    noise_time_s: float = 0.2,
    dip_ratio: float = 2.0 / 3.0,
    start: int | None = None,
) -> SyntheticMotion:
    """Generate motion that moves between basis configurations along the graph's edges.

    Parameters
    ----------
    model
        Supplies the bases, the graph and the map back to joint angles.
    n_frames
        Frames to generate.
    rng
        Random generator (same seed -> identical motion).
    rate_hz
        Frame rate.
    speed_deg_s
        Mean speed along a segment (configuration-space distance per second); each move's
        duration is jittered by a factor in [0.8, 1.25] and lasts at least 0.3 s.
    dwell_s
        Range of the rest at each basis (uniform).
    noise_deg
        Standard deviation of the joint-angle noise.
    noise_time_s
        Time constant of the noise (its smoothness).
    dip_ratio
        DIP = ``dip_ratio`` * PIP for the four fingers.
    start
        First basis (random by default).

    Returns
    -------
    SyntheticMotion
    """
    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    if not rate_hz > 0 or not speed_deg_s > 0 or noise_deg < 0 or not noise_time_s > 0:
        raise ValueError("rate_hz, speed_deg_s and noise_time_s must be > 0, noise_deg >= 0")
    lo_dwell, hi_dwell = dwell_s
    if not 0 <= lo_dwell <= hi_dwell:
        raise ValueError(f"dwell_s must be (low, high) with 0 <= low <= high, got {dwell_s}")
    bases, graph = model.bases, model.graph
    current = int(rng.integers(model.n_bases)) if start is None else int(start)
    if not 0 <= current < model.n_bases:
        raise ValueError(f"start must be a basis index in 0..{model.n_bases - 1}, got {start}")
    total = n_frames / rate_hz
    # Piecewise path: knots (time, from, to); a rest is a segment from a basis to itself.
    seg_t0, seg_t1, seg_a, seg_b = [], [], [], []
    path = [current]
    t = 0.0
    while t < total:
        rest = float(rng.uniform(lo_dwell, hi_dwell))
        seg_t0.append(t), seg_t1.append(t + rest), seg_a.append(current), seg_b.append(current)
        t += rest
        neighbours = sorted(graph.neighbors(current))
        nxt = int(neighbours[int(rng.integers(len(neighbours)))])
        dist = float(np.linalg.norm(bases[nxt] - bases[current]))
        move = max(0.3, dist / speed_deg_s * float(rng.uniform(0.8, 1.25)))
        seg_t0.append(t), seg_t1.append(t + move), seg_a.append(current), seg_b.append(nxt)
        t += move
        current = nxt
        path.append(current)
    t0, t1 = np.array(seg_t0), np.array(seg_t1)
    a, b = np.array(seg_a), np.array(seg_b)
    times = np.arange(n_frames) / rate_hz
    seg = np.clip(np.searchsorted(t1, times, side="right"), 0, t0.shape[0] - 1)
    prog = minimum_jerk((times - t0[seg]) / (t1[seg] - t0[seg]))[:, None]
    x = bases[a[seg]] + prog * (bases[b[seg]] - bases[a[seg]])
    angles = model.to_joint_angles(x)
    if noise_deg > 0:
        phi = float(np.exp(-1.0 / (rate_hz * noise_time_s)))
        white = rng.normal(0.0, noise_deg * np.sqrt(1.0 - phi**2), size=angles.shape)
        angles = angles + scipy.signal.lfilter([1.0], [1.0, -phi], white, axis=0)
    angles = clip_to_limits(angles)
    # PIP limits [-10, 120] keep 2/3 PIP inside the DIP limits [-10, 90]: no re-clipping.
    angles[:, _DIP] = dip_ratio * angles[:, _PIP]
    angles = clip_to_limits(angles)
    # Segments alternate rest (even) and move (odd): the bases reached by the last frame.
    last = int(seg[-1])
    used = last // 2 + 1 + last % 2
    return SyntheticMotion(
        angles=angles, configurations=x, path=tuple(path[:used]), rate_hz=float(rate_hz)
    )
