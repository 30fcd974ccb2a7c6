"""The joint limits as a hard constraint on tracker states, and a sum of state potentials.

A random-walk or heavy-tailed prior in joint space does not know the hand's anatomy, and
under an orthographic camera a finger bent backwards projects much like one bent forwards:
on real frames a tracker free to leave the limits settles, in some frames, with the index
PIP at -136 degrees (limits -10 to 120), its keypoints where they should be and its joint
angles meaningless. :class:`JointLimits` is the potential ``log 1[theta(x) within the
limits]`` (0 inside, ``-inf`` outside): added to the log likelihood, the filter's target
becomes the dynamics restricted to anatomical hands, ``p(x_t | x_{t-1}) 1[x_t in A]
p(z_t | x_t)``, a Feynman-Kac potential like the natural prior's, and children or MCMC
proposals outside the limits get zero weight or are rejected. The price: a proposal that
rarely lands inside (a wide random walk from a start with several joints at their limits)
can leave no particle with a positive weight, which the filter reports as a
``DegenerateWeightsError`` naming the frame. Inside a tempered update the constraint is part
of the tempered likelihood: when more than ``1 - target_ess`` of the children lie outside,
no exponent keeps the target ESS and the first stage ends at a tiny exponent, in effect a
resampling into the limits followed by the moves; that stage counts against
``max_stages``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from hand.tracking.natural_prior import joint_groups, states_joint_angles
from smc.interfaces import recenter_parts

__all__ = ["JointLimits", "PotentialSum"]


class JointLimits:
    """``0`` where a state's joint angles lie within ``[lower, upper]``, else ``-inf``.

    Parameters
    ----------
    state_space
        The tracker's :class:`hand.tracking.state_space.StateSpace` (joint or configuration
        space; states are mapped to joint angles first).
    lower, upper
        ``(J,)`` limits in degrees (e.g. ``ArticulatedModel.lower`` and ``.upper``).
    groups
        Ordered groups of joint indices for :meth:`log_density_parts`: a violated joint makes
        its group's column ``-inf`` (default: one part).

    Examples
    --------
    >>> from hand.model.joints import JOINT_LIMITS, JOINT_NAMES
    >>> from hand.tracking.state_space import StateSpace
    >>> space = StateSpace.joint_space(JOINT_NAMES)
    >>> lo, hi = (np.array([JOINT_LIMITS[j][k] for j in JOINT_NAMES]) for k in (0, 1))
    >>> limits = JointLimits(space, lo, hi)
    >>> bent_back = np.zeros((1, space.dim)); bent_back[0, 2 + 6] = -90.0  # index PIP
    >>> limits.log_density(np.vstack([np.zeros((1, space.dim)), bent_back])).tolist()
    [0.0, -inf]
    """

    def __init__(
        self,
        state_space: Any,
        lower: np.ndarray,
        upper: np.ndarray,
        groups: Sequence[Sequence[int]] | None = None,
    ) -> None:
        n_joints = state_space.n_joints
        lo, hi = (np.asarray(v, dtype=float).reshape(-1) for v in (lower, upper))
        if lo.shape != (n_joints,) or hi.shape != (n_joints,):
            raise ValueError(
                f"lower and upper must be ({n_joints},) vectors, got {lo.shape} and {hi.shape}"
            )
        if np.isnan(lo).any() or np.isnan(hi).any() or np.any(lo > hi):
            raise ValueError("lower and upper must be numbers with lower <= upper")
        self.state_space = state_space
        self.lower, self.upper = lo, hi
        self.groups = joint_groups(groups, n_joints)

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.state_space.dim

    def _outside(self, states: np.ndarray) -> np.ndarray:
        """``(N, J)`` True where a joint angle lies outside its limits."""
        theta = states_joint_angles(self.state_space, states)
        return (theta < self.lower) | (theta > self.upper)

    def log_density(self, states: np.ndarray) -> np.ndarray:
        """``(N,)``: 0 within the limits, ``-inf`` outside."""
        return np.where(self._outside(states).any(axis=1), -np.inf, 0.0)

    def log_density_parts(self, states: np.ndarray) -> np.ndarray:
        """``(N, K)``: ``-inf`` in the column of each group with a joint outside its limits
        (rows sum to :meth:`log_density` when the groups cover every joint)."""
        outside = self._outside(states)
        out = np.zeros((outside.shape[0], len(self.groups)))
        for part, group in enumerate(self.groups):
            if group.size:
                out[outside[:, group].any(axis=1), part] = -np.inf
        return out


class PotentialSum:
    """The sum of state potentials (each with ``log_density`` and ``log_density_parts``).

    Parameters
    ----------
    potentials
        At least one, e.g. a :class:`hand.tracking.natural_prior.NaturalPosePrior` and a
        :class:`JointLimits` over the same state space and groups.
    """

    def __init__(self, potentials: Sequence[Any]) -> None:
        self.potentials = list(potentials)
        if not self.potentials:
            raise ValueError("potentials must hold at least one potential")
        dims = {p.dim for p in self.potentials}
        if len(dims) != 1:
            raise ValueError(f"the potentials have different state dimensions: {sorted(dims)}")

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.potentials[0].dim

    def recenter(self, particles: Any) -> None:
        """Pass the filter's weighted set on to the potentials that adapt to the track."""
        recenter_parts(self.potentials, particles)

    def log_density(self, states: np.ndarray) -> np.ndarray:
        """``(N,)`` sum of the potentials' log densities."""
        return sum(p.log_density(states) for p in self.potentials)

    def log_density_parts(self, states: np.ndarray) -> np.ndarray:
        """``(N, K)`` sum of the potentials' parts (they must use the same groups)."""
        parts = [np.asarray(p.log_density_parts(states), dtype=float) for p in self.potentials]
        shapes = {x.shape for x in parts}
        if len(shapes) != 1:
            raise ValueError(
                f"the potentials give parts of different shapes {sorted(shapes)}: build them "
                "with the same groups"
            )
        return np.sum(parts, axis=0)
