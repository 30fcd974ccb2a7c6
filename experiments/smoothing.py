"""Smoothed estimates of a run (``methods[i].smoother``), beside the filtered ones.

The runner feeds the filter's weighted set of every frame to a :class:`RunSmoother`; at the
end it returns the smoothed joint angles and their errors (:class:`SmoothedEstimate`). With
``lag: null`` that is forward filtering-backward simulation over the whole sequence
(:func:`smc.backward_simulation`), with ``lag: L`` the fixed-lag variant
(:class:`smc.FixedLagSmoother`). The smoother's generator is derived from the run's seed and
method name, apart from the filter's, so the filtered results are the same with or without
it.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from experiments.errors import ExperimentError
from experiments.metrics import fingertip_error_px, fingertips, joint_angle_error_deg

__all__ = ["SmoothedEstimate", "RunSmoother", "smoother_seed", "make_smoother"]


def smoother_seed(seed: int, method_name: str) -> np.random.SeedSequence:
    """The smoother's seed for ``seed`` and ``method_name`` (never the filter's)."""
    return np.random.SeedSequence(
        [int(seed), zlib.crc32(method_name.encode("utf-8")), zlib.crc32(b"smoother")]
    )


@dataclass
class SmoothedEstimate:
    """The smoothed estimate of one run.

    Attributes
    ----------
    angles
        ``(T, J)`` smoothed joint angles, degrees.
    pose
        ``(T, P)`` smoothed global pose as the model projects it.
    joint_error, tip_error
        ``(T,)`` errors against the truth (NaN without it).
    seconds
        Wall-clock seconds of the backward passes.
    description
        E.g. ``"backward simulation, M = 100"``.
    """

    angles: np.ndarray
    pose: np.ndarray
    joint_error: np.ndarray
    tip_error: np.ndarray
    seconds: float
    description: str

    def summary(self) -> dict[str, Any]:
        """The summary keys a run adds: ``smoothed_mean_*`` errors and ``smoother``."""

        def mean(a: np.ndarray) -> float | None:
            finite = a[np.isfinite(a)]
            return float(finite.mean()) if finite.size else None

        return {
            "smoothed_mean_joint_error_deg": mean(self.joint_error),
            "smoothed_mean_tip_error_px": mean(self.tip_error),
            "smoother": self.description,
        }


class RunSmoother:
    """Collects a run's weighted sets frame by frame and smooths them at the end.

    Parameters
    ----------
    config
        The method's :class:`experiments.config.SmootherConfig`.
    method
        The method's name and prior's name (for messages): ``(method_name, prior_name)``.
    prior
        The built transition prior; it needs the pairwise ``log_density``, and must not be
        re-centred every frame (``recenter``, :class:`smc.interfaces.Recentred`): such a
        prior's density is not a function of the previous state alone, so there is nothing
        to smooth with.
    seed
        The run's seed (the generator is :func:`smoother_seed`).

    Raises
    ------
    ExperimentError
        For a prior the smoother cannot use, naming the method and the prior.
    """

    def __init__(self, config: Any, method: tuple[str, str], prior: Any, seed: int) -> None:
        import smc

        name, prior_name = method
        where = f"method {name!r}: smoother"
        if callable(getattr(prior, "recenter", None)):
            raise ExperimentError(
                f"{where}: prior {prior_name!r} is re-centred on the previous estimate every "
                "frame (recenter), so its transition density is not a function of the "
                "previous state and smoothing is not defined; remove the method's smoother "
                "or use a prior such as gaussian_ax"
            )
        if not callable(getattr(prior, "log_density", None)):
            raise ExperimentError(
                f"{where}: prior {prior_name!r} has no pairwise log_density(new, old), which "
                "the backward simulation needs"
            )
        self.prior = prior
        self.n_trajectories = int(config.n_trajectories)
        self.lag = config.lag
        self.rng = np.random.default_rng(smoother_seed(seed, name))
        self._sets: list[Any] = []
        self._seconds = 0.0
        self._fixed = (
            None
            if self.lag is None
            else smc.FixedLagSmoother(prior, int(self.lag), self.n_trajectories, self.rng)
        )

    @property
    def description(self) -> str:
        """What the smoother does, for the report."""
        m = self.n_trajectories
        if self.lag is None:
            return f"backward simulation, M = {m}"
        return f"fixed lag L = {self.lag}, M = {m}"

    def push(self, particles: Any) -> None:
        """Add the filter's weighted set after the next frame."""
        if self._fixed is None:
            self._sets.append(particles)
            return
        t0 = time.perf_counter()
        self._fixed.push(particles)
        self._seconds += time.perf_counter() - t0

    def finish(self, space: Any, model: Any, sequence: Any) -> SmoothedEstimate:
        """Smooth, map the means to joint angles and measure them against the truth.

        Parameters
        ----------
        space
            The method's state space (``to_render``).
        model
            The articulated model (fingertips).
        sequence
            The run's sequence (truth).
        """
        import smc

        t0 = time.perf_counter()
        if self._fixed is None:
            result = smc.backward_simulation(
                smc.ParticleHistory(tuple(self._sets)), self.prior, self.n_trajectories, self.rng
            )
            self._sets = []
        else:
            result = self._fixed.finish()
        self._seconds += time.perf_counter() - t0
        angles, pose = space.to_render(np.asarray(result.means))
        n = angles.shape[0]
        joint_err = np.full(n, np.nan)
        tip_err = np.full(n, np.nan)
        if sequence.truth_angles is not None:
            joint_err = joint_angle_error_deg(angles, sequence.truth_angles)
            if sequence.truth_pose is not None:
                tip_err = fingertip_error_px(
                    fingertips(model, angles, pose),
                    fingertips(model, sequence.truth_angles, sequence.truth_pose),
                )
        return SmoothedEstimate(
            np.asarray(angles), np.asarray(pose), joint_err, tip_err, self._seconds,
            self.description,
        )  # fmt: skip


def make_smoother(method: Any, prior: Any, seed: int) -> RunSmoother | None:
    """The run's smoother, or ``None`` when the method has none (the default)."""
    if getattr(method, "smoother", None) is None:
        return None
    return RunSmoother(method.smoother, (method.name, method.prior.name), prior, seed)
