"""Fit the cardboard hand to 2-D keypoints: proportions, similarity pose and joint angles.

The usual manual start of a tracker: someone (or a detector) marks the 21 keypoints of
:data:`hand.model.keypoints.KEYPOINT_NAMES` in the first frame, and the model is fitted to
them. The fit is a bounded nonlinear least-squares problem (``scipy.optimize.least_squares``,
trust-region reflective) over the similarity pose ``[tx, ty, rotation, log_scale]`` and the
20 joint angles within their limits, with a weak pull of the angles towards a rest posture
(``prior_sigma_deg``) that settles what 2-D points leave open (a finger flexed towards the
camera and one bent back project alike; the joint limits and the pull choose the natural
one). The hand length is the fitted scale times the model's nominal length; the breadth ratio
HB/HL, which a similarity cannot absorb, is chosen from a grid of anthropometric values
(Buchholz et al. 1992 give 0.455 for an average adult) by the residual, and so is the
length of the fingers' distal segments relative to the table (``distal_ratio``: datasets
mark the fingertip at the end of the skin, beyond the table's joint-centre segment).

Examples
--------
>>> from hand.model.cardboard import cardboard_hand, named_pose
>>> from hand.model.kinematics import ArticulatedModel
>>> from hand.model.keypoints import model_keypoints
>>> truth = ArticulatedModel(cardboard_hand(hand_length=180, handedness="left"))
>>> kp = model_keypoints(truth.project(named_pose("open"), [128, 130, 0.2, 1.0]))[0]
>>> fit = fit_to_keypoints(kp)  # handedness="auto": tries both
>>> round(fit.hand_length), fit.handedness, fit.rms_px < 1.0
(180, 'left', True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from hand._checks import is_positive_number, positive_number
from hand.model.cardboard import (
    BREADTH_RATIO,
    DEFAULT_HAND_LENGTH,
    HAND_POSES,
    cardboard_hand,
)
from hand.model.joints import JOINT_NAMES
from hand.model.keypoints import KEYPOINT_NAMES, model_keypoints
from hand.model.kinematics import ArticulatedModel
from hand.model.spec import ArticulatedSpec

__all__ = [
    "KeypointFit", "fit_to_keypoints", "fit_state_to_keypoints", "BREADTH_RATIOS",
    "DISTAL_RATIOS", "TILT_SIGMA_RAD", "MAX_TILT_RAD", "fit_covariance",
]  # fmt: skip

#: Breadth ratios HB/HL tried by :func:`fit_to_keypoints` (adult hands span about 0.40-0.55).
BREADTH_RATIOS: tuple[float, ...] = (0.40, 0.43, BREADTH_RATIO, 0.48, 0.51, 0.54)
#: Finger distal-segment ratios tried by :func:`fit_to_keypoints` (``distal_ratio`` of
#: :func:`hand.model.cardboard.cardboard_hand`; 1 is the joint-centre table, datasets' skin
#: tips lie up to about 1.4 times as far out). None below 1: a shorter tip has no anatomical
#: reading, and a curled hand of the table's proportions would otherwise fit one (a fist
#: picked 0.85, the ratio absorbing the pose's residual).
DISTAL_RATIOS: tuple[float, ...] = (1.0, 1.15, 1.3, 1.45)


@dataclass(frozen=True)
class KeypointFit:
    """The cardboard hand fitted to one frame's keypoints.

    Attributes
    ----------
    hand_length, hand_breadth : float
        HL and HB in pixels (pose scale 1).
    handedness : str
    pose : ndarray (4,)
        ``[tx, ty, rotation_rad, scale]`` with scale 1 (the size is in ``hand_length``).
    joint_angles : ndarray (20,)
        Degrees, :data:`hand.model.joints.JOINT_NAMES` order.
    residuals_px : ndarray (21,)
        Distance of each fitted model keypoint to its target (NaN where the target was
        missing).
    distal_ratio : float
        The fingers' distal-segment ratio (``cardboard_hand``'s ``distal_ratio``).
    """

    hand_length: float
    hand_breadth: float
    handedness: str
    pose: np.ndarray
    joint_angles: np.ndarray
    residuals_px: np.ndarray
    distal_ratio: float = 1.0

    @property
    def rms_px(self) -> float:
        """Root-mean-square keypoint residual over the keypoints given (pixels)."""
        r = self.residuals_px[np.isfinite(self.residuals_px)]
        return float(np.sqrt(np.mean(r**2)))

    def spec(self) -> ArticulatedSpec:
        """The fitted hand's :class:`~hand.model.spec.ArticulatedSpec`."""
        return cardboard_hand(
            self.hand_length, self.hand_breadth, handedness=self.handedness,
            distal_ratio=self.distal_ratio,
        )  # fmt: skip


def _check_keypoints(keypoints: np.ndarray) -> np.ndarray:
    kp = np.asarray(keypoints, dtype=float)
    if kp.shape != (len(KEYPOINT_NAMES), 2):
        raise ValueError(
            f"keypoints must have shape ({len(KEYPOINT_NAMES)}, 2) (u, v of {KEYPOINT_NAMES[0]}, "
            f"{KEYPOINT_NAMES[1]}, ...), got {kp.shape}"
        )
    given = np.isfinite(kp).all(axis=1)
    if given.sum() < 6:
        raise ValueError(f"need at least 6 keypoints with finite u, v to fit, got {given.sum()}")
    return kp


def _initial_similarity(kp: np.ndarray, given: np.ndarray) -> tuple[float, float, float, float]:
    """Translation, rotation and hand length from the wrist-to-middle-MCP axis."""
    wrist, mcp = kp[0], kp[KEYPOINT_NAMES.index("middle_mcp")]
    if given[0] and given[KEYPOINT_NAMES.index("middle_mcp")]:
        axis = mcp - wrist
        length = float(np.hypot(*axis)) / 0.446  # the middle MCP sits 0.446 HL from the wrist
        rotation = float(np.arctan2(-axis[0], -axis[1]))  # fingers up in the image = 0
        centre = wrist + axis / 0.446 * 0.5  # the model origin, half a hand length out
    else:
        pts = kp[given]
        centre = pts.mean(axis=0)
        length = float(np.ptp(pts, axis=0).max())
        rotation = 0.0
    return float(centre[0]), float(centre[1]), rotation, max(length, 1.0)


def fit_to_keypoints(
    keypoints: np.ndarray,
    *,
    handedness: str = "auto",
    breadth_ratios: tuple[float, ...] = BREADTH_RATIOS,
    rest_angles: np.ndarray | None = None,
    prior_sigma_deg: float = 40.0,
    distal_ratios: tuple[float, ...] = DISTAL_RATIOS,
) -> KeypointFit:
    """Fit hand proportions, similarity pose and joint angles to 21 2-D keypoints.

    Parameters
    ----------
    keypoints : ndarray (21, 2)
        ``(u, v)`` in pixels, :data:`hand.model.keypoints.KEYPOINT_NAMES` order; NaN rows
        are missing points (at least 6 must be given).
    handedness : {"auto", "right", "left"}
        A right hand seen palm-on has its thumb on the image right; ``"auto"`` fits both
        and keeps the better.
    breadth_ratios : tuple of float
        HB/HL values tried; the one with the smallest residual is kept.
    rest_angles : ndarray (20,), optional
        The posture the angles are pulled towards (default all zero: the open hand).
    prior_sigma_deg : float
        Strength of that pull: one ``prior_sigma_deg`` off costs as much as one pixel of
        keypoint error per keypoint (weak: it only settles what the points leave open).
    distal_ratios : tuple of float
        Lengths of the fingers' distal segments, relative to the anthropometric table, tried
        after the breadth (``cardboard_hand``'s ``distal_ratio``): the one with the smallest
        residual is kept. ``(1.0,)`` keeps the table.

    Returns
    -------
    KeypointFit
    """
    if handedness == "auto":
        fits = [
            fit_to_keypoints(
                keypoints, handedness=side, breadth_ratios=breadth_ratios,
                rest_angles=rest_angles, prior_sigma_deg=prior_sigma_deg,
                distal_ratios=distal_ratios,
            )  # fmt: skip
            for side in ("right", "left")
        ]
        return min(fits, key=lambda f: f.rms_px)
    if handedness not in ("right", "left"):
        raise ValueError(f"handedness must be 'auto', 'right' or 'left', got {handedness!r}")
    kp = _check_keypoints(keypoints)
    given = np.isfinite(kp).all(axis=1)
    if not breadth_ratios:
        raise ValueError("breadth_ratios must name at least one HB/HL ratio")
    distal_ratios = tuple(distal_ratios)
    if not distal_ratios or not all(is_positive_number(r) for r in distal_ratios):
        raise ValueError(
            f"distal_ratios must name at least one positive ratio, got {distal_ratios!r}"
        )
    if prior_sigma_deg <= 0:
        raise ValueError(f"prior_sigma_deg must be positive, got {prior_sigma_deg}")
    rest = np.zeros(len(JOINT_NAMES)) if rest_angles is None else np.asarray(rest_angles, float)
    if rest.shape != (len(JOINT_NAMES),):
        raise ValueError(f"rest_angles must have shape ({len(JOINT_NAMES)},), got {rest.shape}")
    tx, ty, rot, length = _initial_similarity(kp, given)
    target = kp[given]

    def solve(ratio: float, distal: float, x0: np.ndarray) -> tuple[float, np.ndarray]:
        model = ArticulatedModel(
            cardboard_hand(DEFAULT_HAND_LENGTH, ratio * DEFAULT_HAND_LENGTH,
                           handedness=handedness, distal_ratio=distal)  # fmt: skip
        )
        return _solve(model, target, given, x0, rest, prior_sigma_deg)

    # Several starting postures (the named poses span open to fist), the best one then
    # refined at every breadth ratio, then at every distal ratio: from the open hand alone a
    # fist falls into a local minimum with the fingers folded back.
    similarity = [tx, ty, rot, np.log(length / DEFAULT_HAND_LENGTH)]
    starts = [np.concatenate([similarity, angles]) for angles in start_poses(rest)]
    best_distal = 1.0 if 1.0 in distal_ratios else distal_ratios[0]
    cost, x = min((solve(BREADTH_RATIO, best_distal, x0) for x0 in starts), key=lambda cx: cx[0])
    best_ratio = BREADTH_RATIO
    for ratio in breadth_ratios:
        if ratio != BREADTH_RATIO:
            c, xr = solve(ratio, best_distal, x)
            if c < cost:
                cost, x, best_ratio = c, xr, ratio
    for distal in distal_ratios:
        if distal != best_distal:
            c, xr = solve(best_ratio, distal, x)
            if c < cost:
                cost, x, best_distal = c, xr, distal
    scale = float(np.exp(x[3]))
    fit_model = ArticulatedModel(
        cardboard_hand(
            DEFAULT_HAND_LENGTH * scale, best_ratio * DEFAULT_HAND_LENGTH * scale,
            handedness=handedness, distal_ratio=best_distal,
        )
    )
    pose = np.array([x[0], x[1], x[2], 1.0])
    pts = model_keypoints(fit_model.project(x[4:], pose))[0]
    res = np.full(len(KEYPOINT_NAMES), np.nan)
    res[given] = np.hypot(*(pts[given] - target).T)
    return KeypointFit(
        hand_length=DEFAULT_HAND_LENGTH * scale,
        hand_breadth=best_ratio * DEFAULT_HAND_LENGTH * scale,
        handedness=handedness,
        pose=pose,
        joint_angles=np.asarray(x[4:], float),
        residuals_px=res,
        distal_ratio=best_distal,
    )


#: Spread of the weak pull of ``roll`` and ``pitch`` towards zero in the fits (radians): a
#: planar palm tilted either way projects alike, the fingers' 3-D bends tell the sides apart,
#: and where they do not, the pull keeps the hand facing the camera.
TILT_SIGMA_RAD = 0.5
#: Largest tilt a fit may reach (radians; beyond about 75 degrees the palm is edge-on).
MAX_TILT_RAD = 1.3


def _n_pose(x_len: int, n_joints: int) -> int:
    """4 (similarity) or 6 (weak perspective) pose parameters in a fit vector."""
    n_pose = x_len - n_joints
    if n_pose not in (4, 6):
        raise ValueError(
            f"a fit vector holds 4 + {n_joints} ([tx, ty, rotation, log_scale, angles]) or "
            f"6 + {n_joints} (with roll, pitch after log_scale) values, got {x_len}"
        )
    return n_pose


def _render_pose(x: np.ndarray, n_pose: int) -> np.ndarray:
    """Fit vectors ``(M, n_pose + J)`` -> the poses ``ArticulatedModel.project`` takes."""
    return np.column_stack([x[:, :3], np.exp(x[:, 3]), x[:, 4:n_pose]])


def _anchor_rows(
    anchor: tuple[np.ndarray, np.ndarray], size: int, sigma_px: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(mean, scale)`` residual rows ``(x - mean) * sigma_px / sigmas`` of an anchor."""
    mean, sigmas = (np.asarray(a, dtype=float) for a in anchor)
    if mean.shape != (size,) or sigmas.shape != (size,):
        raise ValueError(
            f"anchor must be (mean, sigmas) of shape ({size},) each, got {mean.shape} and "
            f"{sigmas.shape}"
        )
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(sigmas)) and np.all(sigmas > 0)):
        raise ValueError("anchor: the mean must be finite and the sigmas positive")
    return mean, positive_number(sigma_px, "sigma_px") / sigmas


def _stacked_residuals(
    model: ArticulatedModel,
    x: np.ndarray,
    target: np.ndarray,
    given: np.ndarray,
    rest: np.ndarray,
    prior_sigma_deg: float,
    anchor: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Residuals of M parameter vectors at once: ``(M, P + J) -> (M, 2 G + J + P - 4)``,
    then ``P + J`` more with an ``anchor`` ``(mean, scale)``: ``(x - mean) * scale``."""
    n_pose = x.shape[1] - model.n_joints
    pts = model_keypoints(model.project(x[:, n_pose:], _render_pose(x, n_pose)))[:, given]
    weight = np.sqrt(given.sum())
    prior = weight * (x[:, n_pose:] - rest) / prior_sigma_deg
    tilt = weight * x[:, 4:n_pose] / TILT_SIGMA_RAD
    rows = [(pts - target).reshape(len(x), -1), prior, tilt]
    if anchor is not None:
        rows.append((x - anchor[0]) * anchor[1])
    return np.concatenate(rows, axis=1)


def _bounds(model: ArticulatedModel, n_pose: int) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of a fit vector: free similarity, bounded tilt, joint limits."""
    tilt = [MAX_TILT_RAD] * (n_pose - 4)
    lower = np.concatenate([[-np.inf] * 4, np.negative(tilt), model.lower])
    upper = np.concatenate([[np.inf] * 4, tilt, model.upper])
    return lower, upper


def _jacobian(
    model: ArticulatedModel,
    x: np.ndarray,
    upper: np.ndarray,
    residuals: Any,
) -> np.ndarray:
    """Forward-difference Jacobian of ``residuals((M, P + J)) -> (M, R)`` at ``x``, all
    columns projected in one call (the model is vectorised over poses)."""
    n_pose = x.shape[0] - model.n_joints
    step = np.concatenate(
        [[1e-3, 1e-3, 1e-5, 1e-5], [1e-5] * (n_pose - 4), np.full(model.n_joints, 1e-3)]
    )
    # step away from an upper bound so every probe stays feasible
    h = np.where(x + step > upper, -step, step)
    r = residuals(np.vstack([x, x + np.diag(h)]))
    return ((r[1:] - r[0]) / h[:, None]).T


def _solve(
    model: ArticulatedModel,
    target: np.ndarray,
    given: np.ndarray,
    x0: np.ndarray,
    rest: np.ndarray,
    prior_sigma_deg: float,
    max_nfev: int = 300,
    anchor: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[float, np.ndarray]:
    """Bounded least squares from ``x0``, the Jacobian by :func:`_jacobian`."""
    n_pose = _n_pose(len(x0), model.n_joints)
    rest = np.clip(rest, model.lower, model.upper)
    lower, upper = _bounds(model, n_pose)

    def residuals(x: np.ndarray) -> np.ndarray:
        return _stacked_residuals(model, x, target, given, rest, prior_sigma_deg, anchor)

    # strictly inside the bounds (least_squares needs a feasible start)
    inner = 1e-9 * (n_pose > 4)
    x0 = np.concatenate([
        x0[:4],
        np.clip(x0[4:n_pose], -MAX_TILT_RAD + inner, MAX_TILT_RAD - inner),
        np.clip(x0[n_pose:], model.lower, model.upper),
    ])  # fmt: skip
    sol = least_squares(
        lambda x: residuals(x[None])[0],
        x0,
        jac=lambda x: _jacobian(model, x, upper, residuals),
        bounds=(lower, upper),
        x_scale="jac",
        max_nfev=max_nfev,
    )
    return float(sol.cost), sol.x


def fit_state_to_keypoints(
    model: ArticulatedModel,
    keypoints: np.ndarray,
    start: np.ndarray,
    *,
    rest_angles: np.ndarray | None = None,
    prior_sigma_deg: float = 40.0,
    max_nfev: int = 60,
    anchor: tuple[np.ndarray, np.ndarray] | None = None,
    sigma_px: float = 1.0,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Refit pose and joint angles of a model of known proportions.

    The per-frame fit of detected keypoints (the proportions come from the first frame's
    :func:`fit_to_keypoints`; ``start`` is the previous frame's fit). The solver runs from
    ``start`` and from each of :func:`start_poses` at ``start``'s similarity, and the best
    solution is kept. With a weak-perspective start (``roll, pitch`` after the log scale)
    the hand may also turn out of the image plane (within :data:`MAX_TILT_RAD`, pulled
    weakly towards facing the camera, :data:`TILT_SIGMA_RAD`); the solver then also starts
    from the four tilts of +-0.4 rad, since a planar palm tilted either way projects alike.

    Parameters
    ----------
    model : ArticulatedModel
        The cardboard hand with the fitted proportions.
    keypoints : ndarray (21, 2)
        Targets (NaN rows missing).
    start : ndarray (24,) or (26,)
        ``[tx, ty, rotation, log_scale, 20 joint angles]``, or with ``roll, pitch``
        (radians) after ``log_scale``.
    rest_angles, prior_sigma_deg
        As in :func:`fit_to_keypoints`.
    max_nfev : int
        Most residual evaluations.
    anchor : (mean, sigmas), optional
        A Gaussian belief about the vector before this frame (for a tracker, the
        dynamics' prediction), laid out as ``start``: the fit then maximises keypoints
        times this Gaussian, the keypoint error being ``sigma_px`` per coordinate. What the
        keypoints leave open (a finger bent towards the camera, the sign of a tilt, scale
        against tilt) then stays where the belief has it, instead of wandering.
    sigma_px : float
        The keypoint error the anchor is weighed against (used only with ``anchor``).

    Returns
    -------
    x : ndarray (24,) or (26,)
        The fitted vector, laid out as ``start``.
    residuals_px : ndarray (21,)
        Per keypoint (NaN where missing).
    rms_px : float
    """
    kp = _check_keypoints(keypoints)
    given = np.isfinite(kp).all(axis=1)
    rest = np.zeros(model.n_joints) if rest_angles is None else np.asarray(rest_angles, float)
    start = np.asarray(start, dtype=float)
    if start.ndim != 1:
        raise ValueError(f"start must be one fit vector, got shape {start.shape}")
    n_pose = _n_pose(start.shape[0], model.n_joints)
    # the previous frame's fit, and the named poses at its pose: a warm start alone
    # stays folded back when the hand closes into a fist within a few frames
    starts = [start] + [np.concatenate([start[:n_pose], a]) for a in start_poses(rest)]
    if n_pose == 6:
        starts += [
            np.concatenate([start[:4], [roll, pitch], start[6:]])
            for roll in (-0.4, 0.4)
            for pitch in (-0.4, 0.4)
        ]
    pull = None if anchor is None else _anchor_rows(anchor, start.shape[0], sigma_px)
    _, x = min(
        (
            _solve(model, kp[given], given, s, rest, prior_sigma_deg, max_nfev, pull)
            for s in starts
        ),
        key=lambda cx: cx[0],
    )
    pts = model_keypoints(model.project(x[n_pose:], _render_pose(x[None], n_pose)))[0]
    res = np.full(len(KEYPOINT_NAMES), np.nan)
    res[given] = np.hypot(*(pts[given] - kp[given]).T)
    return x, res, float(np.sqrt(np.nanmean(res**2)))


def fit_covariance(
    model: ArticulatedModel,
    keypoints: np.ndarray,
    x: np.ndarray,
    sigma_px: float,
    *,
    rest_angles: np.ndarray | None = None,
    prior_sigma_deg: float = 40.0,
    anchor: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """The Laplace approximation of the fit's posterior: ``sigma_px^2 (J^T J)^{-1}``.

    ``J`` is the Jacobian of the fit's residuals (keypoints, and the weak pulls of the angles
    and the tilt, all in pixels) at ``x``, by the forward differences of the fit itself: the
    covariance of a Gaussian keypoint error of ``sigma_px`` per coordinate, linearised at the
    fit (Doucet, Godsill and Andrieu 2000 propose from such a local linearisation of the
    optimal importance distribution).

    Parameters
    ----------
    model, keypoints, rest_angles, prior_sigma_deg, anchor
        As in :func:`fit_state_to_keypoints` (with an anchor, its Gaussian is part of the
        posterior approximated).
    x : ndarray (4 + J,) or (6 + J,)
        The fitted vector (:func:`fit_state_to_keypoints`' first result).
    sigma_px : float
        Keypoint error per coordinate, pixels.

    Returns
    -------
    ndarray (len(x), len(x))
        Symmetric positive definite (the pulls make it so).
    """
    sigma_px = positive_number(sigma_px, "sigma_px")
    kp = _check_keypoints(keypoints)
    given = np.isfinite(kp).all(axis=1)
    rest = np.zeros(model.n_joints) if rest_angles is None else np.asarray(rest_angles, float)
    x = np.asarray(x, dtype=float)
    n_pose = _n_pose(x.shape[0], model.n_joints)
    rest = np.clip(rest, model.lower, model.upper)
    pull = None if anchor is None else _anchor_rows(anchor, x.shape[0], sigma_px)
    jac = _jacobian(
        model,
        x,
        _bounds(model, n_pose)[1],
        lambda probes: _stacked_residuals(
            model, probes, kp[given], given, rest, prior_sigma_deg, pull
        ),
    )
    cov = float(sigma_px) ** 2 * np.linalg.inv(jac.T @ jac)
    return 0.5 * (cov + cov.T)


def start_poses(rest: np.ndarray) -> list[np.ndarray]:
    """Starting postures of the fit: the rest posture and the named poses."""
    return [np.asarray(rest, float)] + [HAND_POSES[name] for name in sorted(HAND_POSES)]
