"""Basis configurations b_1..b_M in the configuration space.

Two ways, comparable on the same data:

* :func:`kmeans_bases` - k-means (:func:`scipy.cluster.vq.kmeans2`: k-means++ seeding,
  Lloyd to convergence) of the training configurations, several seeded restarts, the lowest
  distortion kept.
* :func:`finger_state_bases` - the paper's finger-state rule: each finger is extended or
  flexed (``levels=2``: 32 combinations; ``levels=3`` adds "half flexed": 243), the ``M``
  combinations the data visits most are kept, and each basis is the mean configuration of
  the frames in that state.

Both order the bases by the number of training frames they stand for, most first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.cluster.vq import kmeans2

from hand.model.joints import FINGERS, JOINT_NAMES, N_JOINTS

__all__ = [
    "BasisMethod",
    "BasisSet",
    "FINGER_FLEXION_JOINTS",
    "finger_scores",
    "kmeans_bases",
    "finger_state_bases",
    "make_bases",
]

#: How basis configurations are found: k-means in X, or the finger-state rule.
BasisMethod = Literal["kmeans", "finger_state"]

#: Joints whose flexion says whether a finger is extended or flexed. The thumb's rotation
#: across the palm is part of "thumb flexed" (it dominates the thumb's grasping motion).
FINGER_FLEXION_JOINTS: dict[str, tuple[str, ...]] = {
    "thumb": ("thumb_cmc_rot", "thumb_mcp", "thumb_ip"),
    **{f: (f"{f}_mcp", f"{f}_pip", f"{f}_dip") for f in FINGERS[1:]},
}


@dataclass(frozen=True)
class BasisSet:
    """Basis configurations and how they were found.

    Attributes
    ----------
    bases
        ``(M, k)`` basis configurations.
    counts
        ``(M,)`` training frames each basis stands for (cluster size / state visits).
    method
        ``"kmeans"`` or ``"finger_state"``.
    states
        ``(M, 5)`` finger levels (0 = extended .. levels-1 = flexed, :data:`FINGERS` order)
        for the finger-state rule, ``None`` for k-means.
    """

    bases: np.ndarray
    counts: np.ndarray
    method: str
    states: np.ndarray | None = None


def _check_x(x: np.ndarray, n_bases: int) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"configurations must be a non-empty (N, k) array, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("configurations contain non-finite values")
    if not 2 <= n_bases <= x.shape[0]:
        raise ValueError(f"n_bases must be in 2..{x.shape[0]} (number of frames), got {n_bases}")
    return x


def _kmeans(
    x: np.ndarray, m: int, rng: np.random.Generator, n_iter: int
) -> tuple[np.ndarray, np.ndarray, float]:
    """One k-means run: ``scipy.cluster.vq.kmeans2`` (k-means++ seeding, Lloyd), one
    iteration per call so that it stops once the assignment repeats (``kmeans2`` alone
    always runs ``n_iter`` iterations; from a fixed point further ones change nothing)."""
    centres, labels = kmeans2(x, m, iter=1, minit="++", seed=rng)
    for _ in range(n_iter - 1):
        new_centres, new_labels = kmeans2(x, centres, iter=1, minit="matrix")
        if np.array_equal(new_labels, labels):
            break
        centres, labels = new_centres, new_labels
    sse = float(np.mean(np.sum((x - centres[labels]) ** 2, axis=1)))
    return centres, labels, sse


def kmeans_bases(
    configurations: np.ndarray,
    n_bases: int,
    rng: np.random.Generator,
    *,
    n_init: int = 8,
    n_iter: int = 300,
) -> BasisSet:
    """Bases as k-means centroids of the training configurations.

    ``scipy.cluster.vq.kmeans2`` with k-means++ seeding (``minit="++"``), Lloyd iterations
    until the assignment stops changing. This reproduces the shipped model exactly: the
    earlier hand-written k-means++ and Lloyd gave, on the shipped training data (33087
    frames, 8 dimensions, 28 bases, 8 restarts), the same centres to the last bit in every
    restart (best within-cluster cost 950.2742756741823 both ways). An empty cluster keeps
    its previous centre (``kmeans2``'s rule, with its warning).

    Parameters
    ----------
    configurations
        ``(N, k)`` training configurations.
    n_bases
        Number of bases ``M``.
    rng
        Random generator for the seeding (same seed -> same bases).
    n_init
        Seeded restarts; the one with the smallest mean squared distance is kept.
    n_iter
        Most Lloyd iterations per restart.

    Returns
    -------
    BasisSet
        Centroids ordered by cluster size, largest first.
    """
    x = _check_x(configurations, n_bases)
    if n_init < 1 or n_iter < 1:
        raise ValueError(f"n_init and n_iter must be >= 1, got {n_init}, {n_iter}")
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for _ in range(n_init):
        centres, labels, sse = _kmeans(x, n_bases, rng, n_iter)
        if best is None or sse < best[0]:
            best = (sse, centres, np.bincount(labels, minlength=n_bases))
    assert best is not None
    _, centroids, counts = best
    order = np.lexsort((np.arange(n_bases), -counts))
    return BasisSet(bases=centroids[order].copy(), counts=counts[order].copy(), method="kmeans")


def finger_scores(theta: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """Per-finger flexion score, 0 at the extended end of the data, 1 at the flexed end.

    Each joint of :data:`FINGER_FLEXION_JOINTS` is rescaled by the 5th and 95th percentiles
    of ``reference`` (the training data; default ``theta`` itself), which removes the glove's
    per-joint calibration offsets; the score is the mean of a finger's rescaled joints.

    Parameters
    ----------
    theta
        ``(N, 20)`` joint angles in degrees.
    reference
        ``(R, 20)`` joint angles setting the scale.

    Returns
    -------
    numpy.ndarray
        ``(N, 5)`` scores in :data:`FINGERS` order (may fall outside [0, 1]).
    """
    theta = np.asarray(theta, dtype=float)
    ref = theta if reference is None else np.asarray(reference, dtype=float)
    for name, a in (("theta", theta), ("reference", ref)):
        if a.ndim != 2 or a.shape[1] != N_JOINTS:
            raise ValueError(f"{name} must have shape (N, {N_JOINTS}), got {a.shape}")
    lo, hi = np.percentile(ref, [5.0, 95.0], axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    scaled = (theta - lo) / span
    cols = [[JOINT_NAMES.index(j) for j in FINGER_FLEXION_JOINTS[f]] for f in FINGERS]
    return np.stack([scaled[:, c].mean(axis=1) for c in cols], axis=1)


def finger_state_bases(
    theta: np.ndarray,
    configurations: np.ndarray,
    n_bases: int,
    *,
    levels: int = 2,
) -> BasisSet:
    """Bases from the finger-state rule.

    Parameters
    ----------
    theta
        ``(N, 20)`` training joint angles (degrees) deciding each frame's finger states.
    configurations
        ``(N, k)`` the same frames in the configuration space (the bases are their means).
    n_bases
        Number of bases ``M``; at most the number of states the data visits.
    levels
        Levels per finger: 2 (extended/flexed, 32 states) or 3 (243 states).

    Returns
    -------
    BasisSet
        The ``M`` most visited states (ties: lower state code first), with their finger levels.

    Raises
    ------
    ValueError
        When the data visit fewer than ``n_bases`` states.
    """
    x = _check_x(configurations, n_bases)
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (x.shape[0], N_JOINTS):
        raise ValueError(
            f"theta must have shape ({x.shape[0]}, {N_JOINTS}) to match configurations, "
            f"got {theta.shape}"
        )
    if levels not in (2, 3):
        raise ValueError(f"levels must be 2 or 3, got {levels}")
    score = finger_scores(theta)
    level = np.clip(np.floor(score * levels), 0, levels - 1).astype(np.intp)  # (N, 5)
    code = level @ (levels ** np.arange(len(FINGERS)))
    n_states = levels ** len(FINGERS)
    visits = np.bincount(code, minlength=n_states)
    visited = int(np.count_nonzero(visits))
    if visited < n_bases:
        raise ValueError(
            f"n_bases={n_bases} but the data visit only {visited} of the {n_states} "
            f"finger states (levels={levels})"
        )
    order = np.lexsort((np.arange(n_states), -visits))[:n_bases]
    sums = np.zeros((n_states, x.shape[1]))
    np.add.at(sums, code, x)
    bases = sums[order] / visits[order][:, None]
    states = (order[:, None] // (levels ** np.arange(len(FINGERS)))[None, :]) % levels
    return BasisSet(bases=bases, counts=visits[order].copy(), method="finger_state", states=states)


def make_bases(
    method: BasisMethod,
    theta: np.ndarray,
    configurations: np.ndarray,
    n_bases: int,
    rng: np.random.Generator,
    **options: int,
) -> BasisSet:
    """Dispatch to :func:`kmeans_bases` or :func:`finger_state_bases` by name.

    Parameters
    ----------
    method
        ``"kmeans"`` or ``"finger_state"``.
    theta
        ``(N, 20)`` training joint angles (used by the finger-state rule).
    configurations
        ``(N, k)`` the same frames in the configuration space.
    n_bases
        Number of bases.
    rng
        Random generator (used by k-means).
    **options
        Passed on (``n_init``/``n_iter`` or ``levels``).

    Returns
    -------
    BasisSet
    """
    if method == "kmeans":
        return kmeans_bases(configurations, n_bases, rng, **options)
    if method == "finger_state":
        return finger_state_bases(theta, configurations, n_bases, **options)
    raise ValueError(f"method must be 'kmeans' or 'finger_state', got {method!r}")
