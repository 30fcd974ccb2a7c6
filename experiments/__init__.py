"""experiments: typed experiment configs, plug-in registry, runner, metrics, reports and CLI.

Examples
--------
>>> import experiments
>>> cfg = experiments.load_config("demo", ["sequence.n_frames=30", "seeds=[0]"])
>>> [m.name for m in cfg.methods][-2:]
['manifold_is', 'recommended']

Then ``experiments.run_experiment(cfg, "out")`` writes the run folder (see
:mod:`experiments.experiment`), and ``experiments.run_sweep(cfg, "sweep", {"n_particles":
[50, 100]})`` a resumable sweep (see :mod:`experiments.sweep`);
``experiments.diagnose_loss`` tells why a lost run was lost (:mod:`experiments.loss_diagnosis`).
"""

from experiments.config import ExperimentConfig, MethodConfig, PluginSpec, SequenceConfig
from experiments.errors import ConfigError, ExperimentError, RegistryError, SequenceError
from experiments.experiment import ExperimentResult, run_experiment
from experiments.loading import (
    config_from_dict,
    config_hash,
    dump_config,
    load_config,
    select_methods,
)
from experiments.loss_diagnosis import LossDiagnosis, diagnose_loss
from experiments.metrics import (
    fingertip_error_px,
    joint_angle_error_deg,
    lost_at_frame,
    tracked_fraction,
)
from experiments.registry import Registry, default_registry, register_plugin
from experiments.runner import RunResult, run_single
from experiments.scene import Scene, build_scene
from experiments.sequences import FrameSequence
from experiments.sweep import RunSpec, SweepResult, expand_runs, run_sweep

__all__ = [
    "ConfigError",
    "ExperimentConfig",
    "ExperimentError",
    "ExperimentResult",
    "FrameSequence",
    "LossDiagnosis",
    "MethodConfig",
    "PluginSpec",
    "Registry",
    "RegistryError",
    "RunResult",
    "RunSpec",
    "Scene",
    "SequenceConfig",
    "SequenceError",
    "SweepResult",
    "config_from_dict",
    "config_hash",
    "build_scene",
    "default_registry",
    "diagnose_loss",
    "dump_config",
    "expand_runs",
    "fingertip_error_px",
    "joint_angle_error_deg",
    "load_config",
    "lost_at_frame",
    "register_plugin",
    "run_experiment",
    "run_single",
    "run_sweep",
    "select_methods",
    "tracked_fraction",
]
