"""Tracker state spaces: global pose followed by the articulation.

A tracker state is one row ``[pose | articulation]``:

- the global pose: nothing (``pose="none"``, for toy models that render nothing),
  ``[tx, ty]`` in pixels (``pose="translation"``), or ``[tx, ty, rotation_rad, log_scale]``
  (``pose="similarity"``; the scale is stored as its logarithm so a Gaussian diffusion keeps
  it positive), or that followed by ``[roll_rad, pitch_rad]`` (``pose="weak_perspective"``:
  the hand turned rigidly out of the image plane, then projected orthographically and
  scaled, the weak-perspective camera of a hand far from it compared with its depth);
- the articulation, either joint angles in degrees (J columns, any articulated model's
  joints) or coordinates in a learned linear configuration space (k columns).

Both articulations are affine images of the joint angles, ``theta = offset + a @ basis``, with
``basis`` the identity in joint space and the principal axes ``(k, J)`` in configuration
space, so one small object maps any state to what the renderer needs
(:meth:`StateSpace.to_render`) and back (:meth:`StateSpace.from_render`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from hand._checks import positive_number

__all__ = ["StateSpace", "POSE_LABELS", "SCALED_POSES"]

#: Column names of each global-pose layout (the ``pose`` argument of :class:`StateSpace`).
POSE_LABELS: dict[str, tuple[str, ...]] = {
    "none": (),
    "translation": ("tx", "ty"),
    "similarity": ("tx", "ty", "rotation", "log_scale"),
    "weak_perspective": ("tx", "ty", "rotation", "log_scale", "roll", "pitch"),
}
#: The pose layouts with a rotation and a scale (what image-driven initialisation and
#: proposals need).
SCALED_POSES: tuple[str, ...] = ("similarity", "weak_perspective")


class StateSpace:
    """An explicit map between tracker states and (joint angles, global pose).

    Parameters
    ----------
    joint_names
        Names of the articulated model's joints, in the column order the model expects.
    pose
        ``"translation"`` ([tx, ty]), ``"similarity"`` ([tx, ty, rotation_rad, log_scale]),
        ``"weak_perspective"`` (the similarity's columns, then ``roll_rad, pitch_rad``: the
        hand turned out of the image plane about its finger axis, then about the image's
        horizontal axis) or ``"none"`` (no global pose; such states cannot be rendered).
    basis
        ``None`` for joint-angle space; otherwise a ``(k, J)`` matrix whose rows span the
        configuration space: ``theta = offset + a @ basis``.
    offset
        ``(J,)`` joint angles of the configuration-space origin (default zeros).
    articulation_labels
        Names of the articulation columns (default: the joint names, or ``c0..c{k-1}``).

    Examples
    --------
    >>> space = StateSpace.joint_space(("a", "b"))
    >>> space.dim, space.labels
    (4, ('tx', 'ty', 'a', 'b'))
    >>> theta, pose = space.to_render(np.array([[10.0, 20.0, 30.0, 40.0]]))
    >>> theta.tolist(), pose.tolist()
    ([[30.0, 40.0]], [[10.0, 20.0]])
    """

    def __init__(
        self,
        joint_names: Sequence[str],
        pose: str = "translation",
        basis: np.ndarray | None = None,
        offset: np.ndarray | None = None,
        articulation_labels: Sequence[str] | None = None,
    ) -> None:
        self.joint_names: tuple[str, ...] = tuple(str(n) for n in joint_names)
        n_joints = len(self.joint_names)
        if n_joints == 0:
            raise ValueError("joint_names must name at least one joint")
        if len(set(self.joint_names)) != n_joints:
            raise ValueError(f"joint_names must be unique, got {self.joint_names}")
        if pose not in POSE_LABELS:
            raise ValueError(f"pose must be one of {sorted(POSE_LABELS)}, got {pose!r}")
        self.pose: str = pose
        if basis is None:
            self.basis = np.eye(n_joints)
            self.kind = "joint"
        else:
            b = np.asarray(basis, dtype=float)
            if b.ndim != 2 or b.shape[1] != n_joints or b.shape[0] == 0:
                raise ValueError(
                    f"basis must be (k, {n_joints}) (one row per configuration axis), "
                    f"got shape {b.shape}"
                )
            if not np.all(np.isfinite(b)):
                raise ValueError("basis must be finite")
            if np.linalg.matrix_rank(b) < b.shape[0]:
                raise ValueError("basis rows must be linearly independent")
            self.basis = b
            self.kind = "configuration"
        self.offset = np.zeros(n_joints) if offset is None else np.asarray(offset, dtype=float)
        if self.offset.shape != (n_joints,):
            raise ValueError(f"offset must have shape ({n_joints},), got {self.offset.shape}")
        # theta -> articulation: least squares, exact for orthonormal PCA rows (pinv = B^T).
        self._inverse = np.linalg.pinv(self.basis)  # (J, k)
        k = self.basis.shape[0]
        if articulation_labels is None:
            labels = self.joint_names if self.kind == "joint" else tuple(f"c{i}" for i in range(k))
        else:
            labels = tuple(str(n) for n in articulation_labels)
            if len(labels) != k:
                raise ValueError(f"articulation_labels must have {k} names, got {len(labels)}")
        self.articulation_labels: tuple[str, ...] = labels

    # ------------------------------------------------------------------ constructors
    @classmethod
    def joint_space(cls, joint_names: Sequence[str], pose: str = "translation") -> StateSpace:
        """State = pose followed by all joint angles (degrees) of a model."""
        return cls(joint_names, pose=pose)

    @classmethod
    def configuration_space(
        cls,
        joint_names: Sequence[str],
        mean: np.ndarray,
        components: np.ndarray,
        pose: str = "translation",
    ) -> StateSpace:
        """State = pose followed by k configuration coordinates.

        ``theta = mean + X @ components`` with ``components (k, J)`` (e.g. PCA axes).
        """
        return cls(joint_names, pose=pose, basis=components, offset=mean)

    @classmethod
    def from_motion_model(cls, model: Any, pose: str = "translation") -> StateSpace:
        """Configuration space of a :class:`hand.NaturalMotionModel` (its mean and axes)."""
        for attr in ("joint_names", "mean", "components"):
            if not hasattr(model, attr):
                raise TypeError(f"model must have a {attr!r} attribute (a NaturalMotionModel)")
        return cls.configuration_space(model.joint_names, model.mean, model.components, pose)

    # ------------------------------------------------------------------ dimensions
    @property
    def pose_dim(self) -> int:
        """Number of global-pose columns (0, 2, 4 or 6)."""
        return len(POSE_LABELS[self.pose])

    @property
    def articulation_dim(self) -> int:
        """Number of articulation columns (J in joint space, k in configuration space)."""
        return int(self.basis.shape[0])

    @property
    def n_joints(self) -> int:
        """Number of joints of the articulated model (J)."""
        return len(self.joint_names)

    @property
    def dim(self) -> int:
        """Total state dimension D = pose_dim + articulation_dim."""
        return self.pose_dim + self.articulation_dim

    @property
    def labels(self) -> tuple[str, ...]:
        """One name per state column."""
        return POSE_LABELS[self.pose] + self.articulation_labels

    def __repr__(self) -> str:
        return (
            f"StateSpace(kind={self.kind!r}, pose={self.pose!r}, "
            f"articulation_dim={self.articulation_dim}, n_joints={self.n_joints})"
        )

    # ------------------------------------------------------------------ split / join
    def _check_states(self, states: np.ndarray, name: str = "states") -> np.ndarray:
        s = np.asarray(states, dtype=float)
        if s.ndim != 2 or s.shape[1] != self.dim:
            raise ValueError(f"{name} must be (N, {self.dim}) for {self!r}, got {s.shape}")
        return s

    def split(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(N, D) -> (pose (N, pose_dim), articulation (N, articulation_dim))`` (views)."""
        s = self._check_states(states)
        return s[:, : self.pose_dim], s[:, self.pose_dim :]

    def join(self, pose: np.ndarray, articulation: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`split`: stack pose and articulation columns into states."""
        a = np.asarray(articulation, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.articulation_dim:
            raise ValueError(f"articulation must be (N, {self.articulation_dim}), got {a.shape}")
        p = np.asarray(pose, dtype=float)
        if p.shape != (a.shape[0], self.pose_dim):
            raise ValueError(f"pose must be ({a.shape[0]}, {self.pose_dim}), got {p.shape}")
        return np.concatenate([p, a], axis=1)

    # ------------------------------------------------------------------ articulation maps
    def articulation_to_joint_angles(self, articulation: np.ndarray) -> np.ndarray:
        """``(N, articulation_dim) -> (N, J)`` joint angles in degrees."""
        a = np.asarray(articulation, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.articulation_dim:
            raise ValueError(f"articulation must be (N, {self.articulation_dim}), got {a.shape}")
        if self.kind == "joint":
            return a + self.offset
        return self.offset + a @ self.basis

    def joint_angles_to_articulation(self, joint_angles: np.ndarray) -> np.ndarray:
        """``(N, J)`` joint angles -> articulation (least-squares projection in config space)."""
        t = np.asarray(joint_angles, dtype=float)
        if t.ndim != 2 or t.shape[1] != self.n_joints:
            raise ValueError(f"joint_angles must be (N, {self.n_joints}), got {t.shape}")
        if self.kind == "joint":
            return t - self.offset
        return (t - self.offset) @ self._inverse

    def joint_covariance_to_articulation(self, joint_cov: np.ndarray) -> np.ndarray:
        """Push a ``(J, J)`` joint-angle covariance into articulation coordinates.

        With ``a = (theta - offset) @ pinv(basis)`` the covariance is ``P^T C P``,
        ``P = pinv(basis)``; for orthonormal PCA axes and ``C = 25 I`` this is ``25 I_k``.
        """
        c = np.asarray(joint_cov, dtype=float)
        if c.shape != (self.n_joints, self.n_joints):
            raise ValueError(f"joint_cov must be ({self.n_joints}, {self.n_joints}), got {c.shape}")
        if self.kind == "joint":
            return c.copy()
        return self._inverse.T @ c @ self._inverse

    def state_sigmas(
        self,
        sigma_deg: float,
        sigma_translation_px: float = 2.0,
        sigma_rotation_rad: float = 0.02,
        sigma_log_scale: float = 0.01,
        sigma_tilt_rad: float = 0.05,
    ) -> np.ndarray:
        """Per-column spreads ``(D,)``: the pose's, then ``sigma_deg`` per joint pushed
        into articulation coordinates (the square root of the covariance's diagonal).

        ``sigma_tilt_rad`` is the spread of ``roll`` and ``pitch`` (a weak-perspective pose
        only).

        Raises
        ------
        ValueError
            Naming the spread that is not a positive number.
        """
        given = {
            "sigma_deg": sigma_deg,
            "sigma_translation_px": sigma_translation_px,
            "sigma_rotation_rad": sigma_rotation_rad,
            "sigma_log_scale": sigma_log_scale,
            "sigma_tilt_rad": sigma_tilt_rad,
        }
        for name, value in given.items():
            positive_number(value, name)
        translation = [sigma_translation_px] * 2
        similarity = translation + [sigma_rotation_rad, sigma_log_scale]
        pose = {"none": [], "translation": translation, "similarity": similarity,
                "weak_perspective": similarity + [sigma_tilt_rad] * 2}  # fmt: skip
        joint = np.eye(self.n_joints) * float(sigma_deg) ** 2
        articulation = np.sqrt(np.diag(self.joint_covariance_to_articulation(joint)))
        return np.concatenate([np.asarray(pose[self.pose], dtype=float), articulation])

    # ------------------------------------------------------------------ render maps
    def to_render(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States -> ``(joint_angles (N, J) degrees, pose (N, 2), (N, 4) or (N, 6))``.

        The similarity pose is returned as ``[tx, ty, rotation_rad, scale]`` (scale =
        exp(log_scale)), the weak-perspective one with ``roll_rad, pitch_rad`` after it: the
        forms ``ArticulatedModel.project`` takes.
        """
        if self.pose == "none":
            raise ValueError("a StateSpace with pose='none' has no global pose to render")
        pose, art = self.split(states)
        theta = self.articulation_to_joint_angles(art)
        if self.pose in SCALED_POSES:
            pose = np.concatenate([pose[:, :3], np.exp(pose[:, 3:4]), pose[:, 4:]], axis=1)
        else:
            pose = pose.copy()
        return theta, pose

    def from_render(self, joint_angles: np.ndarray, pose: np.ndarray | None = None) -> np.ndarray:
        """Joint angles ``(N, J)`` and pose (as :meth:`to_render` returns it) -> states.

        ``pose`` may be ``(N, 2)``, ``(N, 4)`` ``[tx, ty, rotation_rad, scale]`` or ``(N, 6)``
        (then ``roll_rad, pitch_rad``); a space rejects what it cannot hold (a translation
        space a rotation/scale other than (0, 1), a similarity space a tilt other than
        zero) and fills what is missing with (0, 1) and zero tilt. ``pose=None`` is only
        valid for ``pose="none"``.
        """
        art = self.joint_angles_to_articulation(joint_angles)
        n = art.shape[0]
        if self.pose == "none":
            if pose is not None and np.asarray(pose).size:
                raise ValueError("pose must be None for a StateSpace with pose='none'")
            return art
        if pose is None:
            raise ValueError(f"pose is required for pose={self.pose!r}")
        p = np.asarray(pose, dtype=float)
        if p.ndim != 2 or p.shape[0] != n or p.shape[1] not in (2, 4, 6):
            raise ValueError(f"pose must be ({n}, 2), ({n}, 4) or ({n}, 6), got {p.shape}")
        if p.shape[1] == 6 and self.pose != "weak_perspective" and not np.allclose(p[:, 4:], 0):
            raise ValueError(
                f"a {self.pose} StateSpace cannot hold roll/pitch; use pose='weak_perspective'"
            )
        if self.pose == "translation":
            if p.shape[1] > 2 and not (np.allclose(p[:, 2], 0.0) and np.allclose(p[:, 3], 1.0)):
                raise ValueError(
                    "a translation StateSpace cannot hold rotation/scale; use pose='similarity'"
                )
            return self.join(p[:, :2], art)
        if p.shape[1] == 2:
            p = np.concatenate([p, np.zeros((n, 1)), np.ones((n, 1))], axis=1)
        if np.any(p[:, 3] <= 0):
            raise ValueError("pose scale (column 3) must be positive")
        tilt = p[:, 4:6] if p.shape[1] == 6 else np.zeros((n, 2))
        similarity = np.concatenate([p[:, :3], np.log(p[:, 3:4])], axis=1)
        if self.pose == "similarity":
            return self.join(similarity, art)
        return self.join(np.concatenate([similarity, tilt], axis=1), art)
