"""Detected keypoints in the filter: a likelihood term and an importance function.

A keypoint detector (for example MediaPipe Hands, :mod:`hand.detectors`) puts 21 points into
each :class:`~hand.model.observation.Observation` (``observation.keypoints``). Two plug-ins
use them, fused with the edge and silhouette terms by the same :mod:`smc` machinery:

* :class:`KeypointLikelihood`: a robust (Student-t) term in the distance between each
  hypothesis's model keypoints (:func:`hand.model.keypoints.model_keypoints`) and the
  detected ones. Heavy tails, because a detector is sometimes wrong by a whole finger.
* :class:`KeypointImportance`: the importance function ``g(x | z)`` of
  :class:`smc.ObservationDrivenProposal` (ICONDENSATION): the state fitted to the detected
  keypoints (:func:`hand.tracking.keypoint_fit.fit_state_to_keypoints`, warm-started from
  the previous frame's fit), with a Gaussian spread around it.

Both do nothing on a frame without keypoints (the term is 0; the importance function
declines, so the proposal is the dynamics).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hand._checks import positive_number
from hand.model.keypoints import KEYPOINT_NAMES, model_keypoints
from hand.tracking.keypoint_fit import fit_covariance, fit_state_to_keypoints
from hand.tracking.state_space import SCALED_POSES, StateSpace
from smc.gaussian import LOG_2PI, GaussianKernel

__all__ = ["KeypointLikelihood", "KeypointImportance"]

_N_KP = len(KEYPOINT_NAMES)


def _detected(observation: Any) -> np.ndarray | None:
    kp = getattr(observation, "keypoints", None)
    if kp is None:
        return None
    kp = np.asarray(kp, dtype=float)
    if kp.shape != (_N_KP, 2):
        raise ValueError(f"observation.keypoints must have shape ({_N_KP}, 2), got {kp.shape}")
    return kp if np.isfinite(kp).all(axis=1).any() else None


class KeypointLikelihood:
    """``log p(keypoints | x)``: independent 2-D Student-t errors per keypoint.

    Implements :class:`smc.Likelihood`.

    Parameters
    ----------
    model
        The :class:`hand.ArticulatedModel` (a cardboard hand).
    state_space
        How states map to joint angles and pose.
    sigma_px : float
        Scale of a keypoint's error (detector error and model mismatch together).
    dof : float
        Degrees of freedom of the t distribution (small: heavy tails, robust to a detector's
        occasional wrong finger).
    weight : float
        Multiplies the log likelihood (a tempering of this term alone).
    """

    def __init__(
        self,
        model: Any,
        state_space: StateSpace,
        *,
        sigma_px: float = 8.0,
        dof: float = 4.0,
        weight: float = 1.0,
    ) -> None:
        for name, value in (("sigma_px", sigma_px), ("dof", dof), ("weight", weight)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value}")
        self.model = model
        self.state_space = state_space
        self.sigma_px = float(sigma_px)
        self.dof = float(dof)
        self.weight = float(weight)

    def log_likelihood(self, states: np.ndarray, observation: Any) -> np.ndarray:
        """``(N, D) -> (N,)``; zeros on a frame without keypoints."""
        states = np.asarray(states, dtype=float)
        kp = _detected(observation)
        if kp is None:
            return np.zeros(len(states))
        given = np.isfinite(kp).all(axis=1)
        angles, pose = self.state_space.to_render(states)
        pts = model_keypoints(self.model.project(angles, pose))[:, given]
        d2 = ((pts - kp[given]) ** 2).sum(axis=2) / self.sigma_px**2
        # 2-D t density, up to a constant: -(dof + 2) / 2 * log(1 + d^2 / dof)
        return -self.weight * 0.5 * (self.dof + 2.0) * np.log1p(d2 / self.dof).sum(axis=1)


class KeypointImportance:
    """``g(x | z)``: a Gaussian around the state fitted to the frame's detected keypoints.

    Implements :class:`smc.ImportanceFunction` (for :class:`smc.ObservationDrivenProposal`).

    Parameters
    ----------
    model
        The :class:`hand.ArticulatedModel` with the hand's fitted proportions.
    state_space
        A ``pose="similarity"`` or ``"weak_perspective"`` state space (the fit then turns
        the hand out of the image plane too).
    start : ndarray (D,)
        A state to start the first fit from (the initial state); later fits start from the
        previous frame's.
    sigma_deg : float
        Spread per joint (degrees; pushed into configuration space for a configuration
        state space).
    sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad : float
        Spread of the global pose (``sigma_tilt_rad``: of roll and pitch).
    max_rms_px : float
        A fit whose RMS keypoint residual exceeds this is not trusted (the frame is declined).
    laplace_sigma_px : float, optional
        Shape the spread by the fit: the covariance is the fit's Laplace approximation for
        a keypoint error of this many pixels per coordinate
        (:func:`hand.tracking.keypoint_fit.fit_covariance`: tight where the keypoints pin
        the state down, wide where they leave it open), plus the diagonal of the sigmas
        above (then a floor for what the linearisation misses). ``None`` (default): the
        diagonal alone.
    anchored : bool
        Fit the keypoints *and* the filter's belief before the frame (the Gaussian
        linearisation of the optimal importance function, Doucet, Godsill & Andrieu 2000):
        before every frame :meth:`recenter` receives the weighted set, and the fit
        maximises the keypoint term (``laplace_sigma_px``, required) times a Gaussian
        around the set's mean with the set's spread plus the sigmas above (the dynamics'
        step, so set them to the prior's). The draws are the Laplace approximation of that
        product, no floor added: where the keypoints say nothing they follow the dynamics
        instead of the fit's wandering. Joint-space states only.

    Notes
    -----
    One instance serves one run: each fit starts from the previous frame's (the filter's
    plug-ins are built per run by :mod:`experiments`; build a new one for another run).
    A frame with fewer than 6 detected keypoints is declined.
    """

    def __init__(
        self,
        model: Any,
        state_space: StateSpace,
        start: np.ndarray,
        *,
        sigma_deg: float = 6.0,
        sigma_translation_px: float = 4.0,
        sigma_rotation_rad: float = 0.05,
        sigma_log_scale: float = 0.03,
        sigma_tilt_rad: float = 0.05,
        max_rms_px: float = 25.0,
        laplace_sigma_px: float | None = None,
        anchored: bool = False,
    ) -> None:
        if state_space.pose not in SCALED_POSES:
            raise ValueError(
                "KeypointImportance needs a state space with pose='similarity' or "
                f"'weak_perspective', got {state_space.pose!r}"
            )
        positive_number(max_rms_px, "max_rms_px")
        if laplace_sigma_px is not None:
            positive_number(laplace_sigma_px, "laplace_sigma_px")
        self.sd = state_space.state_sigmas(
            sigma_deg, sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad
        )
        start = np.asarray(start, dtype=float)
        if start.shape != (state_space.dim,):
            raise ValueError(f"start must have shape ({state_space.dim},), got {start.shape}")
        self.model = model
        self.state_space = state_space
        self._n_pose = state_space.pose_dim
        self._last = self._vector(start)
        self.max_rms_px = float(max_rms_px)
        self.laplace_sigma_px = None if laplace_sigma_px is None else float(laplace_sigma_px)
        self.anchored = bool(anchored)
        if self.anchored and (self.laplace_sigma_px is None or state_space.kind != "joint"):
            raise ValueError(
                "anchored needs laplace_sigma_px (the keypoint error the belief is weighed "
                "against) and a joint-space state (state_space: joint)"
            )
        self._anchor: tuple[np.ndarray, np.ndarray] | None = None
        # fit vector -> state is affine: the pose columns as they are, the angles through the
        # state space's articulation map (the identity in joint space)
        p, art = self._n_pose, state_space.joint_angles_to_articulation
        zero = art(np.zeros((1, model.n_joints)))
        self._to_state = np.zeros((p + model.n_joints, state_space.dim))
        self._to_state[:p, :p] = np.eye(p)
        self._to_state[p:, p:] = art(np.eye(model.n_joints)) - zero
        # (observation, (state, kernel: None for the fixed diagonal) or None)
        self._memo: tuple[Any, tuple[np.ndarray, GaussianKernel | None] | None] | None = None

    def recenter(self, particles: Any) -> None:
        """Take the filter's weighted set before the frame (:class:`smc.Recentred`; only an
        ``anchored`` importance function uses it)."""
        if not self.anchored or particles is None:
            return
        mean = particles.mean
        spread = np.sqrt(np.diag(particles.cov) + self.sd**2)
        # joint space: the fit vector is the state, column for column (spreads included)
        self._anchor = (self._vector(mean), spread)

    def _vector(self, state: np.ndarray) -> np.ndarray:
        """State -> fit vector ``[tx, ty, rotation, log_scale, (roll, pitch), angles]``."""
        angles, pose = self.state_space.to_render(np.asarray(state, dtype=float)[None])
        return np.concatenate([pose[0, :3], [np.log(pose[0, 3])], pose[0, 4:], angles[0]])

    def _state(self, x: np.ndarray) -> np.ndarray:
        """Fit vector -> state (the inverse of :meth:`_vector`)."""
        p = self._n_pose
        pose = np.concatenate([x[:3], [np.exp(x[3])], x[4:p]])[None]
        return self.state_space.from_render(x[None, p:], pose)[0]

    def _fit(self, observation: Any) -> tuple[np.ndarray, GaussianKernel | None] | None:
        # memoised per frame, so that sample and log_density see the same fit (a fit moves
        # the next frame's start)
        if self._memo is not None and self._memo[0] is observation:
            return self._memo[1]
        kp = _detected(observation)
        found = None
        if kp is not None and np.isfinite(kp).all(axis=1).sum() >= 6:
            anchor = self._anchor if self.anchored else None
            start = self._last if anchor is None else anchor[0]
            x, _, rms = fit_state_to_keypoints(
                self.model, kp, start, anchor=anchor, sigma_px=self.laplace_sigma_px or 1.0
            )
            if rms <= self.max_rms_px:
                self._last = x
                state = self._state(x)
                kernel = None
                if self.laplace_sigma_px is not None:
                    fit_cov = fit_covariance(self.model, kp, x, self.laplace_sigma_px,
                                             anchor=anchor)  # fmt: skip
                    cov = self._to_state.T @ fit_cov @ self._to_state
                    if anchor is None:  # the sigmas are a floor
                        cov = cov + np.diag(self.sd**2)
                    kernel = GaussianKernel(cov, "keypoint importance covariance")
                found = (state, kernel)
        self._memo = (observation, found)
        return found

    def fitted_state(self, observation: Any) -> np.ndarray | None:
        """The state fitted to the observation's keypoints (memoised per frame)."""
        found = self._fit(observation)
        return None if found is None else found[0]

    def sample(self, n: int, observation: Any, rng: np.random.Generator) -> np.ndarray | None:
        """``n`` states around the fitted state, or ``None`` without a trusted fit."""
        found = self._fit(observation)
        if found is None:
            return None
        mean, kernel = found
        if kernel is None:  # the diagonal, drawn as it always was
            return mean + rng.standard_normal((int(n), mean.shape[0])) * self.sd
        return mean + kernel.noise(int(n), rng)

    def log_density(self, states: np.ndarray, observation: Any) -> np.ndarray | None:
        """Gaussian log density ``(N,)``, or ``None`` without a trusted fit."""
        found = self._fit(observation)
        if found is None:
            return None
        mean, kernel = found
        x = np.asarray(states, dtype=float)
        if kernel is None:  # the diagonal, evaluated as it always was
            z = (x - mean) / self.sd
            norm = np.log(self.sd).sum() + 0.5 * len(mean) * LOG_2PI
            return -0.5 * (z**2).sum(axis=1) - norm
        return kernel.log_density_paired(x, mean)
