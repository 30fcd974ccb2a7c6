"""Tutorial 4: write your own plug-in (a proposal), check it, register it for configs.

The plug-in lives in ``docs/examples/my_plugins.py``. ``HANDSMC_DOCS_QUICK=1`` shrinks the
tracking run at the end.
"""

# ruff: noqa: E402 - each tutorial section imports what it shows, where it shows it

import os
import sys
from pathlib import Path

import numpy as np

QUICK = os.environ.get("HANDSMC_DOCS_QUICK") == "1"
N_CHECK = 400 if QUICK else 2000  # particles of the Kalman check
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # make my_plugins importable, as PYTHONPATH=. would

# Everything the script writes goes to tutorial-output/custom_plugin/ under the current folder.
WORK = Path("tutorial-output") / Path(__file__).stem
WORK.mkdir(parents=True, exist_ok=True)
os.chdir(WORK)

# --8<-- [start:check]
from my_plugins import StudentTProposal

import smc
from hand.tracking.state_space import StateSpace

# 1. Check the proposal where the answer is known: a linear-Gaussian model, the Kalman filter.
initial = smc.GaussianInitial(np.zeros(2), np.eye(2))
prior = smc.LinearGaussianPrior([[1.0, 1.0], [0.0, 1.0]], 0.05 * np.eye(2))
likelihood = smc.LinearGaussianLikelihood([[1.0, 0.0]], [[0.5]])
_, z = smc.simulate(initial, prior, likelihood, 20, np.random.default_rng(1))
exact = smc.kalman_filter(initial, prior, likelihood, z)
space = StateSpace.joint_space(("position", "velocity"), pose="none")  # D = 2, no pose
q = StudentTProposal(space, df=3.0, scale_deg=0.5)
assert isinstance(q, smc.Proposal)
for weighting in ("standard", "marginal"):
    pf = smc.ParticleFilter(
        initial=initial,
        prior=prior,
        likelihood=likelihood,
        proposal=q,
        weighting=weighting,
        n_particles=N_CHECK,
        seed=0,
    )
    result = pf.run(z)
    z_score = np.abs(result.means - exact.means) / np.sqrt(np.diagonal(exact.covs, 0, 1, 2))
    print(
        f"{weighting:8s}: mean |error| = {z_score.mean():.2f} posterior std, "
        f"log Z {result.log_evidence:.2f} (exact {exact.log_evidence:.2f})"
    )
    assert z_score.mean() < 0.5
# --8<-- [end:check]

# --8<-- [start:register]
# 2. The registry: importing my_plugins registered it as "student_t", with typed parameters.
from experiments.errors import RegistryError
from experiments.registry import default_registry

registry = default_registry()
print(registry.validate_params("proposal", "student_t", {"df": 5}))  # defaults filled in
try:
    registry.validate_params("proposal", "student_t", {"df": -1, "sclae_deg": 2})
except (ValueError, RegistryError) as err:
    print("rejected:", err)
# An import path needs no registration at all:
print(registry.get("proposal", "my_plugins:StudentTProposal").params_model.model_fields.keys())
# --8<-- [end:register]

# --8<-- [start:run]
# 3. Track with it from an experiment file (the import path form).
from experiments.cli import main

# quick mode (the test suite): few frames and particles, no plots or animation
quick_settings = [
    "sequence.n_frames=4",
    "methods.*.n_particles=20",
    "output.animation=false",
    "output.plots=false",
]
quick = [arg for kv in quick_settings for arg in ("--set", kv)] if QUICK else []
config = HERE / "custom_plugin.yaml"
assert main(["run", str(config), "--out", "runs/plugin", "--quiet", "--overwrite", *quick]) == 0
# The short name works too, in any process that imported my_plugins:
assert (
    main(
        [
            "run",
            str(config),
            "--out",
            "runs/plugin_short",
            "--quiet",
            "--overwrite",
            "--methods",
            "student_t",
            "--set",
            "methods.student_t.proposal.name=student_t",
            *quick,
        ]
    )
    == 0
)
# --8<-- [end:run]
