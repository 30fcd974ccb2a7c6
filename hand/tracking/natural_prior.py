"""The natural-motion model as a soft prior over hand configurations.

The configuration space confines a tracker to the learned PCA subspace, and real hands lie
a median 4.6 degrees RMS off it (more for other people and gloves). As a *soft* prior the
same model guides the search without confining it: probabilistic PCA (Tipping & Bishop
1999) turns the learned mean, the ``k`` retained axes and their variances, and the mean
variance of the discarded axes into a full Gaussian over the 20 joint angles,

    C = P^T diag(lambda_1..k) P + sigma_r^2 (I - P^T P),

which is wide along natural synergies and narrow (``sigma_r``) off them, but nowhere zero.
:class:`NaturalPosePrior` scores states by ``w log N(theta; mu, C)``: added to the image
log likelihood it makes the filter's target ``prod_t p(x_t | x_{t-1}) pi(x_t)^w p(z_t |
x_t)``, the random-walk dynamics reweighted towards natural hands at every frame (a
Feynman-Kac potential). It resolves the cardboard model's ambiguities (a finger folded back
past 90 degrees projects much like a slightly bent one) in favour of the natural reading.

For partitioned sampling the quadratic form splits exactly into ordered parts: part ``j``
is the conditional term of group ``j`` given the groups before it,
``-w/2 (u_j^T L_jj u_j + 2 sum_{i<j} u_j^T L_ji u_i)`` with ``u = theta - mu`` and
``L = C^-1``; the parts sum to the full log density.

With ``dof = nu`` the Gaussian becomes a multivariate Student-t of the same curvature at
the mean, ``log pi = const - (nu + J)/2 log(1 + m^2 / (nu + J))`` with ``m^2 = u^T L u``
(the t density of scale ``C (nu + J) / nu``; Kotz & Nadarajah 2004). Near the mean it is the
Gaussian; far from it the penalty grows like ``log m^2`` instead of ``m^2 / 2``, so a hand
in an unusual posture pays a price that grows slowly with how unusual it is, rather than
one that soon outweighs the image. The t does not split into ordered parts, so it has one
part.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from hand._checks import positive_number
from smc.gaussian import LOG_2PI, check_covariance

__all__ = ["NaturalPosePrior", "ppca_covariance", "joint_groups", "states_joint_angles"]


def ppca_covariance(model: Any) -> tuple[np.ndarray, np.ndarray]:
    """Mean ``(J,)`` and probabilistic-PCA covariance ``(J, J)`` of a natural-motion model.

    Parameters
    ----------
    model
        A :class:`hand.NaturalMotionModel` (its ``mean``, ``components (k, J)``,
        ``component_variances (k,)`` and ``all_variances (J,)``).

    Examples
    --------
    >>> from hand import NaturalMotionModel
    >>> mean, cov = ppca_covariance(NaturalMotionModel.default())
    >>> mean.shape, cov.shape, bool(np.all(np.linalg.eigvalsh(cov) > 0))
    ((20,), (20, 20), True)
    """
    p = np.asarray(model.components, dtype=float)
    lam = np.asarray(model.component_variances, dtype=float)
    rest = np.asarray(model.all_variances, dtype=float)[p.shape[0] :]
    j = p.shape[1]
    resid = float(rest.mean()) if rest.size else float(lam.min()) * 1e-2
    cov = p.T @ np.diag(lam) @ p + resid * (np.eye(j) - p.T @ p)
    return np.asarray(model.mean, dtype=float).copy(), 0.5 * (cov + cov.T)


def joint_groups(groups: Sequence[Sequence[int]] | None, n_joints: int) -> list[np.ndarray]:
    """Ordered groups of joint indices for a potential's parts, checked (``None``: one part
    with every joint).

    Raises
    ------
    ValueError
        An index outside ``[0, n_joints)`` or a joint in two groups.
    """
    groups = [list(range(n_joints))] if groups is None else groups
    out = [np.asarray(list(group), dtype=np.int64) for group in groups]
    seen = np.concatenate(out) if out else np.zeros(0, dtype=np.int64)
    if seen.size and (seen.min() < 0 or seen.max() >= n_joints):
        raise ValueError(f"groups must hold joint indices in [0, {n_joints})")
    if np.unique(seen).size != seen.size:
        raise ValueError("groups must not share joints")
    return out


def states_joint_angles(state_space: Any, states: np.ndarray) -> np.ndarray:
    """``(N, J)`` joint angles (degrees) of ``(N, D)`` tracker states, shape checked."""
    states = np.asarray(states, dtype=float)
    if states.ndim != 2 or states.shape[1] != state_space.dim:
        raise ValueError(f"states must be (N, {state_space.dim}), got shape {states.shape}")
    if state_space.pose == "none":
        return state_space.articulation_to_joint_angles(states)
    return state_space.to_render(states)[0]


class NaturalPosePrior:
    """``w log N(theta; mu, C)`` over the joint angles of tracker states, with ordered parts.

    Parameters
    ----------
    state_space
        The tracker's :class:`hand.tracking.state_space.StateSpace` (joint or configuration space;
        states are mapped to joint angles first).
    mean, cov
        ``(J,)`` and ``(J, J)``: the Gaussian over the joint angles (e.g.
        :func:`ppca_covariance`).
    weight
        ``w >= 0``, the prior's weight in log space (0 switches it off).
    groups
        Ordered groups of joint indices for :meth:`log_density_parts` (default: one part).
    dof
        ``nu > 0``: a Student-t of the same curvature at the mean instead of the Gaussian
        (heavy tails; see the module notes). ``None`` (default): the Gaussian. With it,
        :meth:`log_density_parts` needs at most one non-empty group.

    Examples
    --------
    >>> from hand import NaturalMotionModel
    >>> from hand.tracking.state_space import StateSpace
    >>> mm = NaturalMotionModel.default()
    >>> prior = NaturalPosePrior(StateSpace.joint_space(mm.joint_names), *ppca_covariance(mm))
    >>> natural = np.concatenate([[0.0, 0.0], mm.mean])
    >>> folded = natural.copy(); folded[6] = 120.0  # index MCP folded back
    >>> bool(prior.log_density(natural[None])[0] > prior.log_density(folded[None])[0])
    True
    """

    def __init__(
        self,
        state_space: Any,
        mean: np.ndarray,
        cov: np.ndarray,
        weight: float = 1.0,
        groups: Sequence[Sequence[int]] | None = None,
        dof: float | None = None,
    ) -> None:
        n_joints = state_space.n_joints
        mean = np.asarray(mean, dtype=float).reshape(-1)
        if mean.shape != (n_joints,) or not np.all(np.isfinite(mean)):
            raise ValueError(f"mean must be a finite ({n_joints},) vector, got shape {mean.shape}")
        cov = check_covariance(cov, "cov", n_joints)
        chol = np.linalg.cholesky(cov)
        if not (np.isfinite(weight) and weight >= 0):
            raise ValueError(f"weight must be a finite number >= 0, got {weight}")
        self.state_space = state_space
        self.mean = mean
        self.cov = cov
        self.weight = float(weight)
        self.precision = np.linalg.inv(cov)
        self._log_norm = -0.5 * n_joints * LOG_2PI - float(np.log(np.diag(chol)).sum())
        self.groups = joint_groups(groups, n_joints)
        self.dof = None if dof is None else positive_number(dof, "dof")
        # the t's normaliser minus the Gaussian's, for a scale of C (nu + J) / nu
        self._t_offset = 0.0
        if self.dof is not None:
            r = self.dof + n_joints
            self._t_offset = (
                math.lgamma(r / 2) - math.lgamma(self.dof / 2) - 0.5 * n_joints * math.log(r / 2)
            )

    @property
    def dim(self) -> int:
        """State dimension D."""
        return self.state_space.dim

    def _deviation(self, states: np.ndarray) -> np.ndarray:
        """Joint angles of ``states`` minus the mean, ``(N, J)``."""
        return states_joint_angles(self.state_space, states) - self.mean

    def log_density(self, states: np.ndarray) -> np.ndarray:
        """``w log N(theta(x); mu, C)`` (the t with ``dof``) for every state, ``(N,)``."""
        deviation = self._deviation(states)
        quad = np.einsum("ni,ij,nj->n", deviation, self.precision, deviation)
        if self.dof is None:
            return self.weight * (self._log_norm - 0.5 * quad)
        r = self.dof + self.mean.size
        return self.weight * (self._log_norm + self._t_offset - 0.5 * r * np.log1p(quad / r))

    def log_density_parts(self, states: np.ndarray) -> np.ndarray:
        """``(N, K)`` ordered conditional parts (the normaliser in part 0); rows sum to
        :meth:`log_density` when the groups cover every joint."""
        if self.dof is not None:
            filled = [part for part, group in enumerate(self.groups) if group.size]
            if len(filled) > 1:
                raise ValueError(
                    "a Student-t natural prior (dof) does not split into ordered parts: "
                    f"give it one group, not {len(filled)} (e.g. a tempered, not a "
                    "partitioned, update)"
                )
            out = np.zeros((np.asarray(states).shape[0], len(self.groups)))
            out[:, filled[0] if filled else 0] = self.log_density(states)
            return out
        deviation = self._deviation(states)
        out = np.zeros((deviation.shape[0], len(self.groups)))
        done = np.zeros(0, dtype=np.int64)
        for part, group in enumerate(self.groups):
            if group.size:
                in_group = deviation[:, group]
                quad = np.einsum(
                    "ni,ij,nj->n", in_group, self.precision[np.ix_(group, group)], in_group
                )
                if done.size:
                    quad += 2.0 * np.einsum(
                        "ni,ij,nj->n",
                        in_group,
                        self.precision[np.ix_(group, done)],
                        deviation[:, done],
                    )
                out[:, part] = -0.5 * self.weight * quad
                done = np.concatenate([done, group])
        if out.shape[1]:
            out[:, 0] += self.weight * self._log_norm
        return out
