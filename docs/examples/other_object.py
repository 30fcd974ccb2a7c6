"""Tutorial 2: track another articulated object - the 2-D human figure shipped with hand.

The spec file ``hand/specs/figure2d.yaml`` describes a torso, a head, two 2-link arms and two
2-link legs with 9 in-plane joints. Nothing in the kinematics, the renderer, the likelihood or
the experiment runner knows it is not a hand. ``HANDSMC_DOCS_QUICK=1`` shrinks the run.
"""

# ruff: noqa: E402 - each tutorial section imports what it shows, where it shows it

import os
import shutil
from pathlib import Path

import numpy as np

QUICK = os.environ.get("HANDSMC_DOCS_QUICK") == "1"
N_FRAMES = 5 if QUICK else 90
N_PARTICLES = 40 if QUICK else 500

# Everything the script writes goes to tutorial-output/other_object/ under the current folder.
WORK = Path("tutorial-output") / Path(__file__).stem
WORK.mkdir(parents=True, exist_ok=True)
os.chdir(WORK)

# --8<-- [start:library]
import smc
from hand.model.kinematics import ArticulatedModel
from hand.model.observation import ObservationPipeline
from hand.model.overlay import overlay_sequence, save_gif
from hand.model.spec import load_spec
from hand.model.synthetic import SyntheticRenderer, clutter_background
from hand.tracking.combined import CombinedLikelihood
from hand.tracking.edge import EdgeLikelihood
from hand.tracking.priors import GaussianAXPrior
from hand.tracking.silhouette import SilhouetteLikelihood
from hand.tracking.state_space import StateSpace

spec = load_spec("figure2d")  # a shipped spec by name, or any YAML file path
model = ArticulatedModel(spec)
print(model.joint_names)

# A motion: the arms wave, one leg steps; angles within the spec's joint limits.
t = np.arange(N_FRAMES) / 30.0
wave = {
    "left_shoulder": 60 + 50 * np.sin(2 * t),
    "left_elbow": 40 + 30 * np.sin(3 * t),
    "right_shoulder": -60 - 50 * np.sin(2 * t + 1),
    "right_elbow": -40 - 30 * np.sin(3 * t),
    "left_hip": 20 + 15 * np.sin(1.5 * t),
    "left_knee": -30 - 25 * np.sin(1.5 * t),
}
truth = np.zeros((N_FRAMES, model.n_joints))
for name, values in wave.items():
    truth[:, model.joint_names.index(name)] = values
truth = model.clip(truth)
poses = np.tile([160.0, 120.0], (N_FRAMES, 1))

rng = np.random.default_rng(1)
background = clutter_background((240, 320), rng, n_shapes=30)
renderer = SyntheticRenderer(spec, (240, 320), rng=rng, background=background)
frames = renderer.render_sequence(truth, poses, rng).images
observations = [ObservationPipeline().process(image) for image in frames]

# The same plug-ins as for the hand, on the figure's 9-D joint space plus translation.
space = StateSpace.joint_space(model.joint_names)
prior = GaussianAXPrior.from_sigmas(space, articulation_sigma=4.0, pose_sigma=2.0)
likelihood = CombinedLikelihood(
    [(EdgeLikelihood(model, space), 1.0), (SilhouetteLikelihood(model, space), 1.0)]
)
start = space.from_render(truth[:1], poses[:1])[0]
initial = smc.GaussianInitial(start, np.diag(np.r_[4.0, 4.0, np.full(model.n_joints, 9.0)]))
pf = smc.ParticleFilter(
    initial=initial,
    prior=prior,
    likelihood=likelihood,
    n_particles=N_PARTICLES,
    ess_threshold=1.0,
    seed=0,
)
result = pf.run(observations)

angles, pose = space.to_render(result.means)
error = np.sqrt(np.mean((angles - truth) ** 2, axis=1))
tips = model.project(angles, pose).end_effector_tips  # head, hands and feet, (T, 5, 2)
true_tips = model.project(truth, poses).end_effector_tips
tip_error = np.linalg.norm(tips - true_tips, axis=2).mean(axis=1)
print(f"joint error {error.mean():.1f} deg RMS, end-effector error {tip_error.mean():.1f} px")
save_gif("figure_tracked.gif", overlay_sequence(frames, model.project(angles, pose)))
# --8<-- [end:library]

assert angles.shape == truth.shape and Path("figure_tracked.gif").is_file()

# --8<-- [start:config]
# The experiment-file route: a trajectory CSV with the figure's joint names as header...
header = ",".join(model.joint_names)
np.savetxt("figure_motion.csv", truth, fmt="%.4f", delimiter=",", header=header, comments="")
# ...next to the experiment file, then `handsmc run other_object.yaml --out runs/figure`.
shutil.copy(Path(__file__).with_name("other_object.yaml"), "other_object.yaml")
# (docs/examples/figure_motion.csv ships this motion, for the commands run from the root)
shipped = np.loadtxt(Path(__file__).with_name("figure_motion.csv"), delimiter=",", skiprows=1)
np.testing.assert_allclose(truth, shipped[:N_FRAMES], atol=1e-4)

from experiments.cli import main

# quick mode (the test suite): few frames and particles, no plots or animation
quick_settings = [
    "methods.*.n_particles=20",
    "seeds=[0]",
    "sequence.n_frames=4",
    "output.animation=false",
    "output.plots=false",
]
quick = [arg for kv in quick_settings for arg in ("--set", kv)] if QUICK else []
assert (
    main(["run", "other_object.yaml", "--out", "runs/figure", "--quiet", "--overwrite", *quick])
    == 0
)
# --8<-- [end:config]
assert Path("runs/figure/summary.json").is_file()
