"""One run: one method, one seed, on the experiment's sequence.

:func:`run_single` takes the experiment's :class:`experiments.scene.Scene` (the object, its
model, the motion model and the sequence; built once per process, every method sees the
same frames), builds the method's state space and plug-ins (through the registry), runs
:meth:`smc.ParticleFilter.run` over the sequence's observations (produced one frame at a
time, each with its own memo; a per-frame callback records the spread, feeds the smoother
and reports progress), and measures the estimate against the truth
(:mod:`experiments.metrics`). It returns a :class:`experiments.records.RunRecord` (the
summary numbers and the per-frame arrays; no CSV text: files are written by the callers).

Seeds: a run's filter seed is derived from the config alone,
``SeedSequence([seed, crc32(method name)])``, so the same config gives a bit-identical run in
any process, thread or machine, and methods sharing a seed number still draw independently.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np
from tqdm.auto import tqdm

import smc
from experiments.config import ExperimentConfig, MethodConfig
from experiments.errors import ExperimentError
from experiments.metrics import (
    fingertip_error_px,
    fingertips,
    jitter_px,
    joint_angle_error_deg,
    keypoint_errors_px,
    nanmean_or_none,
    summarise_run,
)
from experiments.objects import load_motion_model
from experiments.records import POSE_LABELS, RunFrames, RunRecord, RunSummary
from experiments.registry import Registry, default_registry
from experiments.scene import Scene, cached_scene
from experiments.smoothing import make_smoother
from hand.model.keypoints import TIP_KEYPOINTS, model_keypoints
from hand.tracking.state_space import StateSpace

__all__ = [
    "RunRecord",
    "RunResult",
    "run_single",
    "derive_seed",
    "build_state_space",
    "build_filter",
    "build_likelihood",
    "load_motion_model",
]


def derive_seed(seed: int, method_name: str) -> np.random.SeedSequence:
    """The filter's seed for ``seed`` and ``method_name`` (deterministic, process-free)."""
    return np.random.SeedSequence([int(seed), zlib.crc32(method_name.encode("utf-8"))])


#: The former name of :class:`experiments.records.RunRecord`.
RunResult = RunRecord


def build_state_space(
    method: MethodConfig, joint_names: tuple[str, ...], motion: Any
) -> StateSpace:
    """The method's :class:`hand.tracking.state_space.StateSpace`.

    ``motion`` (the natural-motion model) is used in the configuration space only.
    """
    if method.state_space == "joint":
        return StateSpace.joint_space(joint_names, pose=method.pose)
    if tuple(motion.joint_names) != tuple(joint_names):
        raise ExperimentError(
            f"method {method.name!r}: state_space 'configuration' needs a natural-motion model "
            f"over the object's joints; the model has {len(motion.joint_names)} joints "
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

    def __iter__(self) -> Iterator[str]:
        return iter({**self._values, **self._lazy})

    def __len__(self) -> int:
        return len(self._values) + len(self._lazy)


def build_filter(
    scene: Scene,
    method: MethodConfig,
    seed: int,
    registry: Registry | None = None,
) -> tuple[smc.ParticleFilter, StateSpace, dict[str, Any]]:
    """The method's particle filter, its state space and the built plug-ins (by role).

    Parameters
    ----------
    scene
        The experiment's scene (object, model, motion model, sequence).
    method
        The method.
    seed
        The run's seed number (the filter's seed is :func:`derive_seed`).
    registry
        The plug-in registry (default: the process-wide one).
    """
    space, ctx, reg = _context(scene, method, registry)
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


def _context(
    scene: Scene, method: MethodConfig, registry: Registry | None
) -> tuple[StateSpace, Mapping[str, Any], Registry]:
    """The method's state space, the plug-ins' injection context and the registry."""
    reg = registry or default_registry()
    load = _loader(scene, method)
    motion = load() if method.state_space == "configuration" else None
    space = build_state_space(method, scene.joint_names, motion)
    sequence = scene.sequence
    init = space.from_render(sequence.initial_angles[None], sequence.initial_pose[None])[0]
    values: dict[str, Any] = {
        "state_space": space,
        "model": scene.model,
        "articulated_model": scene.model,
        "spec": scene.spec,
        "image_shape": sequence.image_shape,
        "initial_state": init,
        "dim": space.dim,
    }
    if motion is not None:
        values["motion_model"] = motion
    ctx = _LazyContext(values, {} if motion is not None else {"motion_model": load})
    return space, ctx, reg


def build_likelihood(
    scene: Scene, method: MethodConfig, registry: Registry | None = None
) -> tuple[smc.Likelihood, StateSpace]:
    """The method's likelihood plug-in and state space alone (no filter, no other plug-in).

    Parameters
    ----------
    scene
        The experiment's scene.
    method
        The method (its ``likelihood``, ``state_space``, ``pose`` and ``motion_model``).
    registry
        The plug-in registry (default: the process-wide one).
    """
    space, ctx, reg = _context(scene, method, registry)
    return reg.build("likelihood", method.likelihood.name, method.likelihood.params, ctx), space


def _loader(scene: Scene, method: MethodConfig) -> Callable[[], Any]:
    """The method's natural-motion model (its own ``motion_model``, else the scene's), loaded
    when it is first asked for."""
    if method.motion_model is not None:
        own = method.motion_model
        return lambda: load_motion_model(own)
    return lambda: scene.motion_model


def run_single(
    config: ExperimentConfig,
    progress: str | None = None,
    registry: Registry | None = None,
    on_frame: Callable[[int, int], None] | None = None,
    scene: Scene | None = None,
) -> RunRecord:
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
    scene
        The experiment's scene (default: :func:`experiments.scene.cached_scene` of
        ``config``).

    Returns
    -------
    RunRecord
        With the per-frame arrays (``frames``); ``key`` and ``point`` are left empty (the
        sweep sets them).
    """
    if len(config.methods) != 1 or len(config.seeds) != 1:
        raise ExperimentError(
            f"run_single needs one method and one seed, got {len(config.methods)} methods and "
            f"{len(config.seeds)} seeds (use experiments.sweep.expand_runs)"
        )
    method, seed = config.methods[0], config.seeds[0]
    t0 = time.perf_counter()
    scene = cached_scene(config) if scene is None else scene
    sequence, model = scene.sequence, scene.model
    t_seq = time.perf_counter() - t0
    pf, space, plugins = build_filter(scene, method, seed, registry)
    smoother = make_smoother(method, plugins["prior"], seed)  # None unless methods[i].smoother

    T = sequence.n_frames
    n_joints = len(model.joint_names)
    spread = np.empty((T, n_joints))
    bar = tqdm(total=T, desc=progress, unit="frame", leave=False) if progress else None

    def after_frame(t: int, particles: smc.ParticleSet, _: smc.FrameDiagnostics) -> None:
        if smoother is not None:
            smoother.push(particles)
        spread[t] = _joint_spread(space, particles, n_joints)
        if bar is not None:
            bar.update(1)
        if on_frame is not None:
            on_frame(t + 1, T)

    t1 = time.perf_counter()
    try:
        # recentred plug-ins (random search) follow the previous weighted mean: the
        # filter calls their recenter() before every frame (smc.interfaces.Recentred)
        res = pf.run(sequence.run_observations(), callback=after_frame)
    finally:
        if bar is not None:
            bar.close()
    t_filter = time.perf_counter() - t1
    smoothed = smoother.finish(space, model, sequence) if smoother is not None else None

    est_angles, est_pose = space.to_render(res.means)
    joint_err = np.full(T, np.nan)
    tip_err = np.full(T, np.nan)
    if sequence.truth_angles is not None:
        joint_err = joint_angle_error_deg(est_angles, sequence.truth_angles)
        if sequence.truth_pose is not None:
            tip_err = fingertip_error_px(
                fingertips(model, est_angles, est_pose),
                fingertips(model, sequence.truth_angles, sequence.truth_pose),
            )
    est_kp, kp_err, extra = None, None, {}
    if config.object.kind == "hand":
        est_kp = model_keypoints(model.project(est_angles, est_pose))
        if sequence.truth_keypoints is not None:
            kp_err, tip_err = keypoint_errors_px(est_kp, sequence.truth_keypoints, TIP_KEYPOINTS)
            extra = {
                "mean_keypoint_error_px": nanmean_or_none(kp_err),
                "keypoint_jitter_px": jitter_px(est_kp, sequence.truth_keypoints),
            }
    seq_info = scene.sequence_info(config)
    hl_px = seq_info["hand_length_px"]
    m = config.metrics
    evals = res.n_likelihood_evals
    summary = summarise_run(
        joint_err, tip_err, t_filter, method.n_particles, hl_px, m.lost_fraction, m.lost_run,
        ess=res.ess,
    )  # fmt: skip
    # the budget trackers are compared at: likelihood evaluations per frame (MCMC moves and
    # partial likelihoods count), frame 0 excluded (its initialisation is a plain weighting)
    summary["evals_per_frame"] = float(evals[1:].mean()) if T > 1 else float(evals[0])
    summary.update(extra)
    if smoothed is not None:
        summary.update(smoothed.summary())
    frames = RunFrames(
        joint_names=tuple(model.joint_names),
        pose_labels=POSE_LABELS[: est_pose.shape[1]],
        estimate_angles=est_angles,
        estimate_pose=est_pose,
        joint_error=joint_err,
        tip_error=tip_err,
        ess=res.ess,
        ess_fraction=res.ess / method.n_particles,
        resampled=res.resampled,
        log_evidence_increments=res.log_evidence_increments,
        estimate_std=spread,
        smoothed=smoothed,
        keypoints=est_kp,
        frame_numbers=sequence.frame_numbers,
        keypoint_error=kp_err,
    )
    timing = {"sequence_s": t_seq, "filter_s": t_filter, "wall_s": time.perf_counter() - t0}
    if smoothed is not None:
        timing["smoother_s"] = smoothed.seconds
    return RunRecord(
        method=method.name,
        seed=seed,
        state_space=method.state_space,
        weighting=method.weighting,
        n_particles=method.n_particles,
        sequence=seq_info,
        summary=RunSummary.from_dict(summary),
        frames=frames,
        log_evidence=frames.log_evidence,
        timing=timing,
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
