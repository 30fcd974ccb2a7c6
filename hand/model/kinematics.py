"""Forward kinematics and orthographic projection of an articulated cardboard model.

:class:`ArticulatedModel` compiles an :class:`~hand.model.spec.ArticulatedSpec` into arrays and
projects N poses at once (a loop over links and joints, never over poses). The camera looks
along the model frame's ``-w`` axis (orthographic): a link of length ``L`` whose cumulative
flexion towards the camera is ``phi`` projects to length ``L cos(phi)``, shows its back face
when ``cos(phi) < 0`` and its tip is ``L sin(phi)`` nearer the camera than its base.

Global pose per sample: ``[tx, ty]`` (pixels; where the model origin lands in the image) or
``[tx, ty, rotation, scale]`` (rotation in radians, counter-clockwise as seen in the image;
scale multiplies every length and the depth).

Examples
--------
>>> from hand.model.spec import ArticulatedSpec, JointSpec, LinkSpec
>>> spec = ArticulatedSpec(name="stick", links=[LinkSpec(
...     name="a", length=40, width_base=10,
...     joints=[JointSpec(name="flex", axis=(0, -1, 0), limits=(0, 180))])])
>>> model = ArticulatedModel(spec)
>>> proj = model.project(np.array([[0.0], [60.0]]), np.array([100.0, 100.0]))
>>> np.round(proj.base[:, 0, 1] - proj.tip[:, 0, 1], 6).tolist()  # projected lengths
[40.0, 20.0]
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from hand.model.spec import ArticulatedSpec
from hand.tracking._kernels import project_kernel

__all__ = ["ArticulatedModel", "Projection"]


@dataclass(frozen=True)
class Projection:
    """The projected model for N poses (image coordinates: x right, y down, pixels).

    Attributes
    ----------
    quads : ndarray, shape (N, L, 4, 2)
        Corners of every link's patch, ordered base-left, base-right, tip-right, tip-left
        ("left" = the link's ``+v`` side); edges 0-3 and 1-2 are the two laterals.
    front : ndarray of bool, shape (N, L)
        True where the patch's front face (its ``+w`` side) faces the camera.
    depth : ndarray, shape (N, L)
        Depth of each patch's centre; LARGER = NEARER the camera. The nearer patch owns a
        pixel; ties go to the later link in ``link_names`` (children over parents).
    base, tip : ndarray, shape (N, L, 2)
        Image points of each link's axis ends (``base`` is where its joints sit).
    facing : ndarray, shape (N, L), optional
        Cosine between the patch normal and the viewing direction (negative: back face);
        defaults to +1 / -1 from ``front``.
    link_names : tuple of str, optional
        The L link names, in the order of the link axis (default ``link0 .. link{L-1}``).
    end_effectors : tuple of str
        Link names whose tips are the end effectors (e.g. fingertips).
    """

    quads: np.ndarray
    front: np.ndarray
    depth: np.ndarray
    base: np.ndarray
    tip: np.ndarray
    facing: np.ndarray | None = None
    link_names: tuple[str, ...] = ()
    end_effectors: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        q = np.asarray(self.quads)
        if q.ndim != 4 or q.shape[2:] != (4, 2):
            raise ValueError(f"Projection.quads must have shape (N, L, 4, 2), got {q.shape}")
        n, L = q.shape[:2]
        for name, tail in (("front", ()), ("depth", ()), ("base", (2,)), ("tip", (2,))):
            shape = np.shape(getattr(self, name))
            if shape != (n, L, *tail):
                raise ValueError(f"Projection.{name} must have shape {(n, L, *tail)}, got {shape}")
        if self.facing is None:
            object.__setattr__(self, "facing", np.where(self.front, 1.0, -1.0))
        elif np.shape(self.facing) != (n, L):
            raise ValueError(
                f"Projection.facing must have shape {(n, L)}, got {np.shape(self.facing)}"
            )
        if not self.link_names:
            object.__setattr__(self, "link_names", tuple(f"link{i}" for i in range(L)))
        elif len(self.link_names) != L:
            raise ValueError(
                f"Projection.link_names must name {L} links, got {len(self.link_names)}"
            )

    @property
    def n_poses(self) -> int:
        """Number of poses N."""
        return self.quads.shape[0]

    def link_index(self, name: str) -> int:
        """Position of link ``name`` on the link axis; ``KeyError`` if unknown."""
        try:
            return self.link_names.index(name)
        except ValueError:
            raise KeyError(f"unknown link {name!r}; links: {', '.join(self.link_names)}") from None

    @property
    def end_effector_tips(self) -> np.ndarray:
        """Tips of the end-effector links, shape (N, E, 2), in ``end_effectors`` order."""
        idx = [self.link_index(n) for n in self.end_effectors]
        return self.tip[:, idx]

    def take(self, indices: np.ndarray | slice) -> Projection:
        """The projection restricted to some poses (an index array or a slice)."""
        return Projection(
            quads=self.quads[indices],
            front=self.front[indices],
            depth=self.depth[indices],
            base=self.base[indices],
            tip=self.tip[indices],
            facing=self.facing[indices],
            link_names=self.link_names,
            end_effectors=self.end_effectors,
        )


@dataclass(frozen=True)
class _Joint:
    column: int
    axis: np.ndarray  # unit (3,)
    K: np.ndarray  # cross-product matrix of axis
    K2: np.ndarray  # K @ K


@dataclass(frozen=True)
class _Link:
    name: str
    parent: int  # index into the compiled link list, -1 for a root
    offset: np.ndarray  # (3,) base position in the parent frame
    rest: np.ndarray  # (3, 3) in-plane rest rotation
    rest_angle: float  # degrees (for hand.testing.project_reference)
    length: float
    half_base: float
    half_tip: float
    joints: tuple[_Joint, ...]


def _cross_matrix(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _rot_w(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class ArticulatedModel:
    """An articulated cardboard model compiled from a spec, projecting N poses at once.

    Parameters
    ----------
    spec : ArticulatedSpec
        The object. Nothing in this class depends on what the object is.

    Attributes
    ----------
    spec : ArticulatedSpec
    joint_names : tuple of str
        Column order of joint-angle arrays (J columns).
    link_names : tuple of str
        Link order of every per-link output (L links, parents before children).
    end_effectors : tuple of str
        End-effector link names.
    lower, upper : ndarray, shape (J,)
        Joint limits in degrees.
    parents : ndarray of int, shape (L,)
        Index of each link's parent in ``link_names`` (-1 for roots).
    """

    def __init__(self, spec: ArticulatedSpec) -> None:
        if not isinstance(spec, ArticulatedSpec):
            raise TypeError(f"spec must be an ArticulatedSpec, got {type(spec).__name__}")
        self.spec = spec
        self.joint_names: tuple[str, ...] = spec.joint_names
        self.link_names: tuple[str, ...] = spec.link_names
        self.end_effectors: tuple[str, ...] = tuple(spec.end_effectors)
        limits = spec.joint_limits()
        self.lower = np.array([limits[j][0] for j in self.joint_names], dtype=float)
        self.upper = np.array([limits[j][1] for j in self.joint_names], dtype=float)
        col = {j: i for i, j in enumerate(self.joint_names)}
        index = {n: i for i, n in enumerate(self.link_names)}
        links = []
        for name in self.link_names:
            ls = spec.link(name)
            if ls.offset is not None:
                off = np.array([ls.offset[0], ls.offset[1], 0.0])
            elif ls.parent is not None:
                off = np.array([spec.link(ls.parent).length, 0.0, 0.0])
            else:
                off = np.zeros(3)
            joints = []
            for js in ls.joints:
                a = np.asarray(js.axis, dtype=float)
                a = a / np.linalg.norm(a)
                K = _cross_matrix(a)
                joints.append(_Joint(col[js.name], a, K, K @ K))
            links.append(
                _Link(
                    name=name,
                    parent=-1 if ls.parent is None else index[ls.parent],
                    offset=off,
                    rest=_rot_w(ls.rest_angle),
                    rest_angle=ls.rest_angle,
                    length=float(ls.length),
                    half_base=0.5 * float(ls.width_base),
                    half_tip=0.5 * float(ls.tip_width),
                    joints=tuple(joints),
                )
            )
        self._links: tuple[_Link, ...] = tuple(links)
        self.parents = np.array([lk.parent for lk in links], dtype=int)
        # the compiled links, as arrays for hand.tracking._kernels.project_kernel
        joints = [jt for lk in links for jt in lk.joints]
        self._arrays = (
            self.parents.astype(np.int64),
            np.array([lk.offset for lk in links], dtype=float).reshape(-1, 3),
            np.array([lk.rest for lk in links], dtype=float).reshape(-1, 3, 3),
            np.cumsum([0] + [len(lk.joints) for lk in links]).astype(np.int64),
            np.array([jt.column for jt in joints], dtype=np.int64),
            np.array([jt.K for jt in joints], dtype=float).reshape(-1, 3, 3),
            np.array([jt.K2 for jt in joints], dtype=float).reshape(-1, 3, 3),
            np.array([lk.length for lk in links], dtype=float),
            np.array([lk.half_base for lk in links], dtype=float),
            np.array([lk.half_tip for lk in links], dtype=float),
        )

    # ------------------------------------------------------------------ properties
    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return len(self.joint_names)

    @property
    def n_links(self) -> int:
        """Number of links L."""
        return len(self.link_names)

    @property
    def graph(self) -> nx.DiGraph:
        """The kinematic tree as a ``networkx.DiGraph`` (see :attr:`ArticulatedSpec.graph`)."""
        return self.spec.graph

    def __repr__(self) -> str:
        return f"ArticulatedModel({self.spec.name!r}, links={self.n_links}, joints={self.n_joints})"

    # ------------------------------------------------------------------ limits
    def _angles(self, joint_angles: np.ndarray) -> np.ndarray:
        q = np.asarray(joint_angles, dtype=float)
        if q.ndim == 1:
            q = q[None, :]
        if q.ndim != 2 or q.shape[1] != self.n_joints:
            raise ValueError(
                f"joint_angles must have shape (N, {self.n_joints}) (columns {self.joint_names}),"
                f" got {np.shape(joint_angles)}"
            )
        if not np.all(np.isfinite(q)):
            raise ValueError("joint_angles contains NaN or infinite values")
        return q

    def clip(self, joint_angles: np.ndarray) -> np.ndarray:
        """Joint angles clipped to the limits, shape (N, J)."""
        return np.clip(self._angles(joint_angles), self.lower, self.upper)

    def within_limits(self, joint_angles: np.ndarray) -> np.ndarray:
        """Boolean (N,): True where every joint angle lies inside its limits."""
        q = self._angles(joint_angles)
        return np.all((q >= self.lower) & (q <= self.upper), axis=1)

    def validate_limits(self, joint_angles: np.ndarray) -> None:
        """Raise ``ValueError`` naming the first pose and joint outside the limits."""
        q = self._angles(joint_angles)
        bad = (q < self.lower) | (q > self.upper)
        if bad.any():
            n, j = np.argwhere(bad)[0]
            raise ValueError(
                f"joint_angles[{n}]: joint {self.joint_names[j]!r} = {q[n, j]:g} deg is outside "
                f"its limits [{self.lower[j]:g}, {self.upper[j]:g}] ({int(bad.sum())} violations)"
            )

    # ------------------------------------------------------------------ projection
    @staticmethod
    def _pose(pose: np.ndarray, n: int) -> tuple[np.ndarray, ...]:
        p = np.asarray(pose, dtype=float)
        if p.ndim == 1:
            p = np.broadcast_to(p, (n, p.shape[0]))
        if p.ndim != 2 or p.shape[1] not in (2, 4, 6) or p.shape[0] != n:
            raise ValueError(
                f"pose must have shape (N, 2) [tx, ty], (N, 4) [tx, ty, rotation_rad, scale] "
                f"or (N, 6) [tx, ty, rotation_rad, scale, roll_rad, pitch_rad] with N = {n} "
                f"(or one row for all), got {np.shape(pose)}"
            )
        if not np.all(np.isfinite(p)):
            raise ValueError("pose contains NaN or infinite values")
        zeros = np.zeros(n)
        if p.shape[1] == 2:
            return p[:, 0], p[:, 1], zeros, np.ones(n), zeros, zeros
        if np.any(p[:, 3] <= 0):
            raise ValueError("pose column 3 (scale) must be > 0")
        if p.shape[1] == 4:
            return p[:, 0], p[:, 1], p[:, 2], p[:, 3], zeros, zeros
        return p[:, 0], p[:, 1], p[:, 2], p[:, 3], p[:, 4], p[:, 5]

    def project(
        self, joint_angles: np.ndarray, pose: np.ndarray, *, clip: bool = False
    ) -> Projection:
        """Project N poses.

        Parameters
        ----------
        joint_angles : ndarray, shape (N, J)
            Degrees, columns in :attr:`joint_names` order (a single ``(J,)`` row is N = 1).
        pose : ndarray, shape (N, 2), (N, 4) or (N, 6)
            ``[tx, ty]``, ``[tx, ty, rotation_rad, scale]`` or ``[tx, ty, rotation_rad,
            scale, roll_rad, pitch_rad]`` (the last two turn the hand out of the image
            plane before it is projected: weak perspective); one row is used for all N.
        clip : bool
            Clip the joint angles to the limits first (otherwise they are used as given).

        Returns
        -------
        Projection
        """
        q = self.clip(joint_angles) if clip else self._angles(joint_angles)
        n = q.shape[0]
        tx, ty, rot, scale, roll, pitch = (np.ascontiguousarray(v) for v in self._pose(pose, n))
        th = np.radians(q)
        # one compiled loop over poses (hand.tracking._kernels): Rodrigues per joint, the camera map
        quads, base, tip, depth, facing = project_kernel(
            np.sin(th), np.cos(th), tx, ty, rot, scale, roll, pitch, *self._arrays
        )
        return Projection(
            quads=quads,
            front=facing > 0,
            depth=depth,
            base=base,
            tip=tip,
            facing=facing,
            link_names=self.link_names,
            end_effectors=self.end_effectors,
        )
