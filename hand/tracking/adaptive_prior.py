"""The natural-motion prior adapted online to the hand being tracked (a hierarchical prior).

The soft prior of :mod:`hand.tracking.natural_prior` is one Gaussian ``N(mu, C)`` learned
from the training subjects. Other people's hands, doing other tasks, sit far from its mean
and stay there: each test recording's mean posture lies a squared Mahalanobis distance of
10-36 (median 22) from ``mu``, while its frames lie a median 0.1-15 from their own mean
(``docs/results.md``). Weighted 4 times, the prior then pulls the estimate 20-30 nats away
from the truth at every frame, and a tracker of subject 7 was lost for that reason alone.

:class:`SubjectAdaptivePrior` makes the prior hierarchical, the conjugate Gaussian model of
MAP adaptation (Gauvain & Lee, "Maximum a posteriori estimation for multivariate Gaussian
mixture observations of Markov chains", IEEE Trans. Speech Audio Proc. 1994): a hand's
postures are ``theta = mu + delta + eps`` with a per-hand offset ``delta ~ N(0, b C)`` and
``eps ~ N(0, w C)``, ``b`` the variance *between* hands and ``w`` the variance *within*
one hand's motion, both as multiples of the shared covariance ``C``. Before any frame the
prior is ``N(mu, (b + w) C)``: the shared prior exactly when ``b + w = 1`` (the default,
``w = 1 - b``, reads ``C`` as the total spread and splits it). Each frame's posterior mean
of the joint angles is evidence about ``delta``; frames are strongly correlated, so
``tau`` of them count as one independent observation. After ``m`` frames with mean
estimate ``bar theta``, ``n = m / tau`` and the posterior predictive, the prior of the next
frame, is

    N(mu + s (bar theta - mu), c C),
    s = n b / (w + n b),
    c = w (1 + b / (w + n b)),

which moves from ``N(mu, (b + w) C)`` (``s = 0``) to the hand's own mean with the
within-hand spread (``s -> 1``, ``c -> w``). The filter hands over each frame's weighted
set through :meth:`SubjectAdaptivePrior.recenter` (:class:`smc.interfaces.Recentred`), so
the prior of frame ``t`` depends on the estimates of frames before ``t``: an
empirical-Bayes choice of the potential, made before the frame is seen, which leaves each
frame's update exact for the potential it uses.

With ``w < 1`` the adapted prior ends up sharper than the shared one around the hand's
first postures, and resists a later change of posture; with ``w >= 1`` it only moves.
The recommended tracker uses ``b = 0.5, w = 1`` (measured in ``docs/results.md``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from hand._checks import is_positive_number, positive_number
from hand.tracking.natural_prior import NaturalPosePrior, states_joint_angles

__all__ = ["SubjectAdaptivePrior", "adaptation_factors"]


def adaptation_factors(
    between: float, n: float, within: float | None = None
) -> tuple[float, float]:
    """``(s, c)``: the shrinkage of the mean towards the hand's and the scale of the
    covariance after ``n`` independent observations, for between-hand and within-hand
    variances ``b`` and ``w`` (multiples of ``C``; ``w = 1 - b`` by default).

    Examples
    --------
    >>> adaptation_factors(0.5, 0.0)
    (0.0, 1.0)
    >>> s, c = adaptation_factors(0.5, 1.0); round(s, 3), round(c, 3)
    (0.5, 0.75)
    >>> adaptation_factors(1.0, 0.0, within=1.0)  # C is the within-hand spread
    (0.0, 2.0)
    """
    w = 1.0 - between if within is None else within
    denominator = w + n * between
    return n * between / denominator, w * (1.0 + between / denominator)


class SubjectAdaptivePrior(NaturalPosePrior):
    """A :class:`NaturalPosePrior` whose mean and spread adapt to the tracked hand.

    Parameters
    ----------
    state_space, mean, cov, weight, groups
        As in :class:`NaturalPosePrior`: the shared prior ``N(mu, C)`` and its weight.
    between
        ``b > 0``: the variance between hands (subjects and tasks), a multiple of ``C``.
    within
        ``w > 0``: the variance within one hand's motion, a multiple of ``C``. Default
        ``1 - b`` (then ``b < 1``): ``C`` is the total spread, and the prior before the first
        frame is the shared one.
    frames_per_observation
        ``tau >= 1``: how many consecutive frames count as one independent observation of
        the hand's offset (they are correlated; 30 frames, a second of video, by default).
    dof
        As in :class:`NaturalPosePrior`: a Student-t of the predictive's mean and curvature
        instead of the Gaussian (``None``, the default).

    Examples
    --------
    >>> import numpy as np, smc
    >>> from hand import NaturalMotionModel
    >>> from hand.tracking.natural_prior import ppca_covariance
    >>> from hand.tracking.state_space import StateSpace
    >>> mm = NaturalMotionModel.default()
    >>> space = StateSpace.joint_space(mm.joint_names)
    >>> prior = SubjectAdaptivePrior(space, *ppca_covariance(mm), between=0.5,
    ...                              frames_per_observation=1)
    >>> hand = np.concatenate([[0.0, 0.0], mm.mean + 10.0])[None]
    >>> prior.recenter(smc.ParticleSet(hand, np.zeros(1)))
    >>> np.allclose(prior.mean, mm.mean + 5.0), prior.covariance_scale
    (True, 0.75)
    """

    def __init__(
        self,
        state_space: Any,
        mean: np.ndarray,
        cov: np.ndarray,
        weight: float = 1.0,
        groups: Sequence[Sequence[int]] | None = None,
        *,
        between: float,
        within: float | None = None,
        frames_per_observation: float = 30.0,
        dof: float | None = None,
    ) -> None:
        super().__init__(state_space, mean, cov, weight, groups, dof)
        if not is_positive_number(between) or (within is None and not between < 1):
            raise ValueError(f"between must be a number > 0 (< 1 without within), got {between!r}")
        if not (is_positive_number(frames_per_observation) and frames_per_observation >= 1):
            raise ValueError(
                f"frames_per_observation must be a finite number >= 1, got "
                f"{frames_per_observation!r}"
            )
        self.between = float(between)
        self.within = 1.0 - self.between if within is None else positive_number(within, "within")
        # exactly the shared prior before the first frame when C is split (b + w = 1)
        self._initial_scale = 1.0 if within is None else self.within + self.between
        self.frames_per_observation = float(frames_per_observation)
        self._shared = (self.mean.copy(), self.cov.copy(), self.precision.copy(), self._log_norm)
        self._sum = np.zeros_like(self.mean)
        self.reset()

    @property
    def frames_seen(self) -> int:
        """Frames whose estimate the prior has taken in since the last reset."""
        return self._frames

    def reset(self) -> None:
        """Forget the tracked hand: back to the prior before any frame, ``N(mu, (b + w) C)``."""
        self._sum[:] = 0.0
        self._frames = 0
        self._set(0.0, self._initial_scale)

    def recenter(self, particles: Any) -> None:
        """Take in the previous frame's weighted set (``None``: a new run, so reset).

        The set's weighted mean of the joint angles is one frame's estimate of the hand;
        the prior becomes the posterior predictive of the hierarchical model given every
        estimate since the reset.
        """
        if particles is None:
            self.reset()
            return
        angles = states_joint_angles(self.state_space, particles.states)
        self._sum += particles.weights @ angles
        self._frames += 1
        n = self._frames / self.frames_per_observation
        self._set(*adaptation_factors(self.between, n, self.within))

    def _set(self, s: float, c: float) -> None:
        """Mean ``mu + s (bar theta - mu)`` and covariance ``c C``."""
        mu, cov, precision, log_norm = self._shared
        self.mean = mu + s * (self._sum / max(self._frames, 1) - mu)
        self.cov = c * cov
        self.precision = precision / c
        self._log_norm = log_norm - 0.5 * mu.size * math.log(c)
        self.covariance_scale = c
