"""An importance function from the image alone: silhouette moments and basis configurations.

ICONDENSATION (Isard & Blake, ECCV 1998) draws part of the particles from what the current
image says, so that a track lost in a fast change comes back. For the hand, without a
detector, the image says where the skin blob is, how it is oriented and how large it is:

* translation: the blob's centroid;
* rotation: its principal axis (the eigenvector of the pixel covariance with the largest
  eigenvalue), fingers up the axis, down it turning one way, and down it turning the other
  way (``theta``, ``theta + pi``, ``theta - pi``) as equal components, so that a rotation
  anywhere in ``(-3 pi / 2, 3 pi / 2)`` is within reach;
* log scale: half the log of the blob's area over the model's area at scale 1 (open hand),
  or 0 (the model's own size) where the area says little;
* articulation: one of the basis configurations of the natural-motion model (the paper's
  28), each an equal component.

``g(x | z)`` is the equal mixture over the ``3 K`` (direction, basis) components of a
Gaussian in the pose around the moments' pose and a Gaussian in the articulation around the
basis; its density is exact, so :class:`smc.ObservationDrivenProposal` keeps the filter
consistent. The moments are crude (a forearm in the blob pulls the centroid towards the
wrist and the axis along the arm); the spreads say so, and the likelihood sorts the draws.
The same function searches for the hand in a first frame (``sequence.init: search``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.special import logsumexp

from hand.model.joints import JOINT_NAMES
from hand.model.render import silhouette_area
from hand.tracking.state_space import SCALED_POSES, StateSpace
from smc.gaussian import LOG_2PI

__all__ = ["SilhouetteImportance", "silhouette_moments"]



def silhouette_moments(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """Centroid ``(u, v)``, principal-axis angle and area of a mask (``None`` if empty).

    The angle is the model's rotation that points the fingers along the axis, towards
    decreasing ``v`` when the axis is not horizontal (the other direction is ``+ pi``).
    """
    m = np.asarray(mask, dtype=bool)
    area = int(m.sum())
    if area < 10:
        return None
    v, u = np.nonzero(m)
    cu, cv = float(u.mean()), float(v.mean())
    cov = np.cov(np.stack([u - cu, v - cv]))
    w, vec = np.linalg.eigh(cov)
    du, dv = vec[:, int(np.argmax(w))]
    if dv > 0:  # the direction with the fingers up the image
        du, dv = -du, -dv
    # rotation 0 points the fingers along -v; the model turns counter-clockwise on screen
    return cu, cv, float(np.arctan2(-du, -dv)), float(area)


class SilhouetteImportance:
    """``g(x | z)`` from the silhouette's moments and the basis configurations.

    Implements :class:`smc.ImportanceFunction`.

    Parameters
    ----------
    model
        The :class:`hand.ArticulatedModel` (a cardboard hand).
    state_space
        A ``pose="similarity"`` or ``"weak_perspective"`` state space (the moments say
        nothing of a tilt: it is drawn around zero).
    basis_angles : ndarray (K, 20)
        The basis configurations as joint angles (degrees).
    sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad : float
        Spread of the pose around the moments' pose (``sigma_tilt_rad``: of roll and pitch
        around zero).
    sigma_deg : float
        Spread of each joint around its basis (pushed into configuration space for a
        configuration state space).
    scale_from_area : bool
        Centre the log scale on the blob's area (default); ``False`` centres it on 0 (the
        model's own size), for a silhouette whose area says little (skin-coloured clutter).
    """

    def __init__(
        self,
        model: Any,
        state_space: StateSpace,
        basis_angles: np.ndarray,
        *,
        sigma_translation_px: float = 15.0,
        sigma_rotation_rad: float = 0.3,
        sigma_log_scale: float = 0.15,
        sigma_tilt_rad: float = 0.2,
        sigma_deg: float = 10.0,
        scale_from_area: bool = True,
    ) -> None:
        if state_space.pose not in SCALED_POSES:
            raise ValueError(
                "SilhouetteImportance needs a state space with pose='similarity' or "
                f"'weak_perspective', got {state_space.pose!r}"
            )
        bases = np.asarray(basis_angles, dtype=float)
        if bases.ndim != 2 or bases.shape[1] != len(JOINT_NAMES) or len(bases) < 1:
            raise ValueError(f"basis_angles must be (K, {len(JOINT_NAMES)}), got {bases.shape}")
        sd = state_space.state_sigmas(
            sigma_deg, sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad
        )
        p = state_space.pose_dim
        self.pose_sd, self.art_sd = sd[:p], sd[p:]
        self.model = model
        self.state_space = state_space
        self.scale_from_area = bool(scale_from_area)
        self.articulations = state_space.joint_angles_to_articulation(bases)  # (K, A)
        self._memo: tuple[Any, np.ndarray | None] | None = None  # (observation, pose means)
        # the open hand's area at scale 1, on a canvas that holds it
        reach = float(np.abs(model.project(np.zeros(model.n_joints), [0.0, 0.0]).quads).max())
        size = int(2 * reach) + 8
        open_proj = model.project(np.zeros(model.n_joints), [size / 2, size / 2])
        self.unit_area = float(silhouette_area(open_proj, (size, size))[0])

    def pose_means(self, observation: Any) -> np.ndarray | None:
        """The three pose means ``(3, P)`` (``[tx, ty, rotation, log_scale]``, then zero
        roll and pitch for a weak-perspective state) or ``None``."""
        if self._memo is not None and self._memo[0] is observation:  # one frame, many calls
            return self._memo[1]
        moments = silhouette_moments(getattr(observation, "silhouette", np.zeros((1, 1))))
        means = None
        if moments is not None:
            cu, cv, rot, area = moments
            log_scale = 0.5 * np.log(area / self.unit_area) if self.scale_from_area else 0.0
            tilt = [0.0] * (self.pose_sd.size - 4)
            means = np.array(
                [[cu, cv, rot + turn, log_scale, *tilt] for turn in (0.0, np.pi, -np.pi)]
            )
        self._memo = (observation, means)
        return means

    def sample(self, n: int, observation: Any, rng: np.random.Generator) -> np.ndarray | None:
        """``n`` states from the mixture, or ``None`` without a silhouette."""
        means = self.pose_means(observation)
        if means is None:
            return None
        n = int(n)
        direction = rng.integers(0, len(means), n)
        basis = rng.integers(0, len(self.articulations), n)
        pose = means[direction] + rng.standard_normal((n, self.pose_sd.size)) * self.pose_sd
        art = self.articulations[basis] + rng.standard_normal((n, self.art_sd.size)) * self.art_sd
        # the state holds the pose as [tx, ty, rotation, log_scale, (roll, pitch)] (StateSpace)
        return np.concatenate([pose, art], axis=1)

    def log_density(self, states: np.ndarray, observation: Any) -> np.ndarray | None:
        """The mixture's log density ``(N,)``, or ``None`` without a silhouette."""
        means = self.pose_means(observation)
        if means is None:
            return None
        x = np.asarray(states, dtype=float)
        p = self.pose_sd.size
        pose, art = x[:, :p], x[:, p:]

        def log_normal(d: np.ndarray, sd: np.ndarray) -> np.ndarray:
            z = d / sd
            return -0.5 * (z**2).sum(axis=-1) - np.log(sd).sum() - 0.5 * sd.size * LOG_2PI

        lp = log_normal(pose[:, None, :] - means[None], self.pose_sd)  # (N, 3)
        la = log_normal(art[:, None, :] - self.articulations[None], self.art_sd)  # (N, K)
        n_comp = means.shape[0] * self.articulations.shape[0]
        return logsumexp(lp, axis=1) + logsumexp(la, axis=1) - np.log(n_comp)
