"""One run: one method, one seed, on the experiment's sequence.

:func:`run_single` builds the object model, the sequence (cached per process: every method
sees the same frames), the method's state space and plug-ins (through the registry), runs
:class:`smc.ParticleFilter` frame by frame, and measures the estimate against the truth
(:mod:`experiments.metrics`).

Seeds: a run's filter seed is derived from the config alone,
``SeedSequence([seed, crc32(method name)])``, so the same config gives a bit-identical run in
any process, thread or machine, and methods sharing a seed number still draw independently.
"""

from __future__ import annotations

import copy
import dataclasses
import time
import zlib
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from experiments.config import ExperimentConfig, MethodConfig
from experiments.errors import ExperimentError
from experiments.io import format_csv
from experiments.loading import config_hash
from experiments.metrics import (
    fingertip_error_px,
    fingertips,
    joint_angle_error_deg,
    loss_threshold_px,
    summarise_run,
)
from experiments.registry import Registry, default_registry
from experiments.sequences import Sequence, build_object, load_sequence
from experiments.smoothing import SmoothedEstimate, make_smoother

__all__ = ["RunResult", "run_single", "derive_seed", "build_state_space", "build_filter"]


def derive_seed(seed: int, method_name: str) -> np.random.SeedSequence:
    """The filter's seed for ``seed`` and ``method_name`` (deterministic, process-free)."""
    return np.random.SeedSequence([int(seed), zlib.crc32(method_name.encode("utf-8"))])


@dataclass
class RunResult:
    """Per-frame outputs and summary of one run."""

    method: str
    seed: int
    state_space: str
    weighting: str
    n_particles: int
    sequence: dict[str, Any]
    estimate_angles: np.ndarray  # (T, J)
    estimate_pose: np.ndarray  # (T, P) as the model projects it
    pose_labels: tuple[str, ...]
    joint_names: tuple[str, ...]
    joint_error: np.ndarray  # (T,)
    tip_error: np.ndarray  # (T,)
    ess: np.ndarray  # (T,)
    resampled: np.ndarray  # (T,) bool
    log_evidence_increments: np.ndarray  # (T,)
    summary: dict[str, Any]
    timing: dict[str, float]
    #: (T, J) the posterior's weighted standard deviation of each joint angle, degrees
    estimate_std: np.ndarray | None = None
    #: the smoothed estimate, when the method has a ``smoother`` (None otherwise)
    smoothed: SmoothedEstimate | None = None

    def trajectory_columns(self) -> dict[str, np.ndarray]:
        """The estimated joint angles as a trajectory CSV's columns (joint names, degrees).

        The file reads back as ``sequence.source: trajectory`` and with ``handsmc render``.
        """
        return {name: self.estimate_angles[:, i] for i, name in enumerate(self.joint_names)}

    def frames_columns(self) -> dict[str, np.ndarray]:
        """The columns of ``frames.csv``."""
        cols: dict[str, Any] = {
            "frame": np.arange(self.tip_error.shape[0]),
            "joint_error_deg": self.joint_error,
            "tip_error_px": self.tip_error,
            "ess": self.ess,
            "ess_fraction": self.ess / self.n_particles,
            "resampled": self.resampled,
            "log_evidence_increment": self.log_evidence_increments,
        }
        for i, lab in enumerate(self.pose_labels):
            cols[f"est_{lab}"] = self.estimate_pose[:, i]
        for i, name in enumerate(self.joint_names):
            cols[f"est_{name}"] = self.estimate_angles[:, i]
        if self.estimate_std is not None:
            for i, name in enumerate(self.joint_names):
                cols[f"std_{name}"] = self.estimate_std[:, i]
        if self.smoothed is not None:
            sm = self.smoothed
            cols["smoothed_joint_error_deg"] = sm.joint_error
            cols["smoothed_tip_error_px"] = sm.tip_error
            for i, lab in enumerate(self.pose_labels):
                cols[f"smoothed_{lab}"] = sm.pose[:, i]
            for i, name in enumerate(self.joint_names):
                cols[f"smoothed_{name}"] = sm.angles[:, i]
        return cols

    def smoothed_trajectory_columns(self) -> dict[str, np.ndarray] | None:
        """The smoothed joint angles as a trajectory CSV's columns (``None`` without)."""
        if self.smoothed is None:
            return None
        return {name: self.smoothed.angles[:, i] for i, name in enumerate(self.joint_names)}

    def to_payload(self) -> dict[str, Any]:
        """A picklable, JSON-friendly record (``frames_csv`` text and small arrays)."""
        return {
            "state_space": self.state_space,
            "weighting": self.weighting,
            "n_particles": self.n_particles,
            "sequence": self.sequence,
            "summary": self.summary,
            "log_evidence": float(np.sum(self.log_evidence_increments)),
            "frames_csv": format_csv(self.frames_columns()),
            "trajectory_csv": format_csv(self.trajectory_columns()),
            "arrays": {
                "tip_error": self.tip_error,
                "joint_error": self.joint_error,
                "ess_fraction": self.ess / self.n_particles,
                "estimate_angles": self.estimate_angles,
                "estimate_pose": self.estimate_pose,
            },
            "timing": self.timing,
            **(
                {}
                if self.smoothed is None
                else {
                    "smoothed_trajectory_csv": format_csv(self.smoothed_trajectory_columns()),
                    "smoothed_arrays": {
                        "tip_error": self.smoothed.tip_error,
                        "joint_error": self.smoothed.joint_error,
                    },
                }
            ),
        }


# -- per-process caches (config-determined, so safe to share between runs) -----------------
_SEQUENCES: OrderedDict[str, Sequence] = OrderedDict()
_MOTION: dict[str, Any] = {}


def _cached_sequence(config: ExperimentConfig) -> Sequence:
    key = config_hash(
        {
            "object": config.object.model_dump(mode="json"),
            "sequence": config.sequence.model_dump(mode="json"),
            "motion_model": config.motion_model.model_dump(mode="json"),
        }
    )
    if key not in _SEQUENCES:
        _SEQUENCES[key] = load_sequence(config)
        while len(_SEQUENCES) > 2:
            _SEQUENCES.popitem(last=False)
    _SEQUENCES.move_to_end(key)
    return _SEQUENCES[key]


def _with_fresh_caches(sequence: Sequence) -> Sequence:
    """The cached sequence with every observation's ``cache`` emptied, for one run.

    Likelihoods memoise per-frame work in ``observation.cache``, and may choose how to
    compute a value by what is memoised there (the edge response is read from a full
    array when one is cached and summed directly otherwise: equal values, not equal bits).
    Sharing the caches between runs would make a run's bits depend on the runs the same
    process ran before it (a pool worker's or a Dask worker's history); each run starts
    from the empty caches an observation is made with instead. The frames themselves are
    shared, not copied.
    """
    observations = []
    for obs in sequence.observations:
        if isinstance(getattr(obs, "cache", None), dict):
            obs = copy.copy(obs)
            try:
                obs.cache = {}
            except (AttributeError, dataclasses.FrozenInstanceError):
                object.__setattr__(obs, "cache", {})
        observations.append(obs)
    return dataclasses.replace(sequence, observations=observations)


def load_motion_model(config: ExperimentConfig) -> Any:
    """The natural-motion model of ``config`` (the shipped one or a file), cached."""
    mm = config.motion_model
    key = mm.source + ":" + str(mm.path)
    if key not in _MOTION:
        from hand.motion.natural_motion import NaturalMotionModel

        if mm.source == "shipped":
            _MOTION[key] = NaturalMotionModel.default()
        else:
            from experiments.loading import resolve_package_path

            _MOTION[key] = NaturalMotionModel.load(resolve_package_path(str(mm.path)))
    return _MOTION[key]


def build_state_space(method: MethodConfig, joint_names: tuple[str, ...], motion: Any) -> Any:
    """The method's :class:`hand.tracking.state_space.StateSpace` (``motion`` in config space)."""
    from hand.tracking.state_space import StateSpace

    if method.state_space == "joint":
        return StateSpace.joint_space(joint_names, pose=method.pose)
    if tuple(motion.joint_names) != tuple(joint_names):
        raise ExperimentError(
            f"method {method.name!r}: state_space 'config' needs a natural-motion model over the "
            f"object's joints; the model has {len(motion.joint_names)} joints "
            f"{tuple(motion.joint_names)[:3]}..., the object {len(joint_names)}"
        )
    return StateSpace.from_motion_model(motion, pose=method.pose)


class _LazyContext(Mapping):
    """The runner's context for plug-in injection; the motion model loads only if used."""

    def __init__(self, values: dict[str, Any], lazy: dict[str, Any]) -> None:
        self._values = values
        self._lazy = lazy

    def __getitem__(self, key: str) -> Any:
        if key not in self._values and key in self._lazy:
            self._values[key] = self._lazy.pop(key)()
        return self._values[key]

    def __iter__(self):
        return iter({**self._values, **self._lazy})

    def __len__(self) -> int:
        return len(self._values) + len(self._lazy)


def build_filter(
    config: ExperimentConfig,
    method: MethodConfig,
    seed: int,
    sequence: Sequence,
    model: Any,
    spec: Any,
    registry: Registry | None = None,
) -> tuple[Any, Any, dict[str, Any]]:
    """The method's particle filter, its state space and the built plug-ins (by role)."""
    import smc

    reg = registry or default_registry()
    needs_motion = method.state_space == "config"
    motion = load_motion_model(config) if needs_motion else None
    space = build_state_space(method, tuple(model.joint_names), motion)
    init = space.from_render(sequence.initial_angles[None], sequence.initial_pose[None])[0]
    ctx = _LazyContext(
        {
            "state_space": space,
            "model": model,
            "articulated_model": model,
            "spec": spec,
            "image_shape": sequence.image_shape,
            "initial_state": init,
            "dim": space.dim,
        },
        {} if motion is not None else {"motion_model": lambda: load_motion_model(config)},
    )
    if motion is not None:
        ctx._values["motion_model"] = motion
    plugins = {
        role: reg.build(role, getattr(method, role).name, getattr(method, role).params, ctx)
        for role in ("initial", "prior", "proposal", "likelihood", "resampler", "update")
    }
    pf = smc.ParticleFilter(
        initial=plugins["initial"],
        prior=plugins["prior"],
        proposal=plugins["proposal"],
        likelihood=plugins["likelihood"],
        resampler=plugins["resampler"],
        update=plugins["update"],
        n_particles=method.n_particles,
        weighting=method.weighting,
        ess_threshold=method.ess_threshold,
        seed=derive_seed(seed, method.name),
    )
    return pf, space, plugins


def run_single(
    config: ExperimentConfig,
    progress: str | None = None,
    registry: Registry | None = None,
    on_frame: Callable[[int, int], None] | None = None,
) -> RunResult:
    """Run the single method and seed of ``config``.

    Parameters
    ----------
    config
        An experiment with exactly one method and one seed (see
        :func:`experiments.sweep.expand_runs`).
    progress
        A label to show a progress bar over frames (``None``: no bar).
    registry
        The plug-in registry (default: the process-wide one).
    on_frame
        Called as ``on_frame(frames_done, n_frames)`` after every frame (progress reports
        from worker processes).

    Returns
    -------
    RunResult
    """
    if len(config.methods) != 1 or len(config.seeds) != 1:
        raise ExperimentError(
            f"run_single needs one method and one seed, got {len(config.methods)} methods and "
            f"{len(config.seeds)} seeds (use experiments.sweep.expand_runs)"
        )
    method, seed = config.methods[0], config.seeds[0]
    t0 = time.perf_counter()
    spec, model, hand_length = build_object(config.object)
    sequence = _with_fresh_caches(_cached_sequence(config))
    t_seq = time.perf_counter() - t0
    pf, space, plugins = build_filter(config, method, seed, sequence, model, spec, registry)
    smoother = make_smoother(method, plugins["prior"], seed)  # None unless methods[i].smoother
    centred = [p for p in (plugins["prior"], plugins["proposal"]) if hasattr(p, "set_center")]

    T = sequence.n_frames
    means = np.empty((T, space.dim))
    n_joints = len(model.joint_names)
    spread = np.empty((T, n_joints))
    ess = np.empty(T)
    resampled = np.zeros(T, dtype=bool)
    dlogz = np.empty(T)
    evals = np.zeros(T, dtype=np.int64)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=T, desc=progress, unit="frame", leave=False)
    t1 = time.perf_counter()
    try:
        for t in range(T):
            for p in centred:
                p.set_center(means[t - 1] if t > 0 else None)
            step = pf.step(sequence.observations[t])
            # this run's copy of the frame's memo (silhouette blur, padded edge map) is not
            # read again: dropping it keeps a run's memory flat in the number of frames
            cache = getattr(sequence.observations[t], "cache", None)
            if isinstance(cache, dict):
                cache.clear()
            means[t] = pf.particles.mean
            if smoother is not None:
                smoother.push(pf.particles)
            spread[t] = _joint_spread(space, pf.particles, n_joints)
            ess[t] = step.ess
            resampled[t] = bool(step.resampled)
            dlogz[t] = step.log_evidence_increment
            evals[t] = step.n_likelihood_evals
            if bar is not None:
                bar.update(1)
            if on_frame is not None:
                on_frame(t + 1, T)
    finally:
        if bar is not None:
            bar.close()
    t_filter = time.perf_counter() - t1
    smoothed = smoother.finish(space, model, sequence) if smoother is not None else None

    est_angles, est_pose = space.to_render(means)
    joint_err = np.full(T, np.nan)
    tip_err = np.full(T, np.nan)
    if sequence.truth_angles is not None:
        joint_err = joint_angle_error_deg(est_angles, sequence.truth_angles)
        if sequence.truth_pose is not None:
            tip_err = fingertip_error_px(
                fingertips(model, est_angles, est_pose),
                fingertips(model, sequence.truth_angles, sequence.truth_pose),
            )
    hl_px = hand_length * sequence.scale
    m = config.metrics
    summary = summarise_run(
        joint_err, tip_err, t_filter, method.n_particles, hl_px, m.lost_fraction, m.lost_run,
        ess=ess,
    )  # fmt: skip
    # the budget trackers are compared at: likelihood evaluations per frame (MCMC moves and
    # partial likelihoods count), frame 0 excluded (its initialisation is a plain weighting)
    summary["evals_per_frame"] = float(evals[1:].mean()) if T > 1 else float(evals[0])
    if smoothed is not None:
        summary.update(smoothed.summary())
    seq_info = {
        "name": sequence.name,
        "source": config.sequence.source,
        "n_frames": T,
        "hand_length_px": hl_px,
        "threshold_px": loss_threshold_px(hl_px, m.lost_fraction),
        "lost_fraction": m.lost_fraction,
        "lost_run": m.lost_run,
        "has_truth": sequence.truth_angles is not None,
        "has_tip_truth": sequence.truth_pose is not None,
        "n_clipped": int(getattr(sequence, "n_clipped", 0)),
        "notes": list(getattr(sequence, "notes", ())),
    }
    return RunResult(
        method=method.name,
        seed=seed,
        state_space=method.state_space,
        weighting=method.weighting,
        n_particles=method.n_particles,
        sequence=seq_info,
        estimate_angles=est_angles,
        estimate_pose=est_pose,
        pose_labels=("tx", "ty", "rotation", "scale")[: est_pose.shape[1]],
        joint_names=tuple(model.joint_names),
        joint_error=joint_err,
        tip_error=tip_err,
        ess=ess,
        resampled=resampled,
        log_evidence_increments=dlogz,
        summary=summary,
        timing={"sequence_s": t_seq, "filter_s": t_filter, "wall_s": time.perf_counter() - t0,
                **({"smoother_s": smoothed.seconds} if smoothed is not None else {})},
        estimate_std=spread,
        smoothed=smoothed,
    )


def _joint_spread(space: Any, particles: Any, n_joints: int) -> np.ndarray:
    """``(J,)`` weighted standard deviation of the particles' joint angles (degrees).

    In the joint space that is the square root of the diagonal of the weighted covariance;
    in the configuration space the (affine) PCA map pushes the covariance to joint angles
    (``P C P^T``), computed here by mapping the centred particles.
    """
    w = particles.weights
    angles, _ = space.to_render(particles.states)
    angles = np.asarray(angles, dtype=float)[:, :n_joints]
    centred = angles - w @ angles
    return np.sqrt(np.maximum(w @ (centred * centred), 0.0))
