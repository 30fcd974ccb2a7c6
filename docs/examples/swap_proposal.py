"""Tutorial 1: swap the proposal - CONDENSATION against the manifold importance sampler.

Both trackers share everything (the frames, the configuration space, the prior, the
likelihood) except the proposal and the weighting scheme, so the comparison isolates the
hypothesis generator. Run it with ``python docs/examples/swap_proposal.py``; with
``HANDSMC_DOCS_QUICK=1`` it tracks a few frames with few particles (the test suite does).
"""

# ruff: noqa: E402 - each tutorial section imports what it shows, where it shows it

import os
from pathlib import Path

import numpy as np

QUICK = os.environ.get("HANDSMC_DOCS_QUICK") == "1"
N_FRAMES = 6 if QUICK else 90
N_CONDENSATION = 60 if QUICK else 1000  # the paper used 3000 in the 7-D space
N_MANIFOLD = 20 if QUICK else 100  # the paper's 100 hypotheses

# Everything the script writes goes to tutorial-output/swap_proposal/ under the current folder.
WORK = Path("tutorial-output") / Path(__file__).stem
WORK.mkdir(parents=True, exist_ok=True)
os.chdir(WORK)

# --8<-- [start:library]
import smc
from hand.model.cardboard import cardboard_hand
from hand.model.kinematics import ArticulatedModel
from hand.model.observation import ObservationPipeline
from hand.model.synthetic import SyntheticRenderer, clutter_background
from hand.motion.fixtures import load_fixture_trajectory
from hand.motion.natural_motion import NaturalMotionModel
from hand.tracking.combined import CombinedLikelihood
from hand.tracking.edge import EdgeLikelihood
from hand.tracking.priors import GaussianAXPrior
from hand.tracking.proposals import ManifoldProposal
from hand.tracking.silhouette import SilhouetteLikelihood
from hand.tracking.state_space import StateSpace

# One sequence: real recorded finger motion, rendered over clutter with sensor noise.
rng = np.random.default_rng(0)
spec = cardboard_hand(hand_length=160)
truth = load_fixture_trajectory("s6_harness_tied_t1").angles[:N_FRAMES]
poses = np.tile([160.0, 120.0], (N_FRAMES, 1))  # [tx, ty] pixels, a still hand
background = clutter_background((240, 320), rng)
renderer = SyntheticRenderer(spec, (240, 320), rng=rng, background=background)
frames = renderer.render_sequence(truth, poses, rng).images
observations = [ObservationPipeline().process(image) for image in frames]  # edges + silhouette

# The tracker's model: the learned configuration space, the paper's dynamics, p(Z | X).
motion = NaturalMotionModel.default()
space = StateSpace.from_motion_model(motion)  # state = [tx, ty, X_1 .. X_k]
model = ArticulatedModel(spec)
prior = GaussianAXPrior.from_sigmas(space, articulation_sigma=3.0, pose_sigma=2.0)
likelihood = CombinedLikelihood(
    [(EdgeLikelihood(model, space), 1.0), (SilhouetteLikelihood(model, space), 1.0)]
)
start = space.from_render(truth[:1], poses[:1])[0]
initial = smc.GaussianInitial(start, np.diag(np.r_[4.0, 4.0, np.full(space.articulation_dim, 4.0)]))

# The two methods differ only in these arguments.
manifold = ManifoldProposal.from_model(
    motion, space, sigma=0.1, cov=4.0 * np.eye(space.articulation_dim), pose_cov=4.0 * np.eye(2)
)
methods = {
    "condensation_kd": dict(
        proposal=smc.BootstrapProposal(),
        weighting="standard",
        n_particles=N_CONDENSATION,
        ess_threshold=1.0,
    ),
    "manifold_is": dict(
        proposal=manifold, weighting="marginal", n_particles=N_MANIFOLD, ess_threshold=0.5
    ),
}
for name, options in methods.items():
    pf = smc.ParticleFilter(initial=initial, prior=prior, likelihood=likelihood, seed=0, **options)
    result = pf.run(observations)
    angles, _ = space.to_render(result.means)  # weighted means -> joint angles
    error = np.sqrt(np.mean((angles - truth) ** 2, axis=1))  # RMS over the 20 joints, deg
    print(
        f"{name:16s} N={pf.n_particles:5d}  joint error {error.mean():5.2f} deg  "
        f"mean ESS {result.ess.mean():7.1f}  log evidence {result.log_evidence:9.1f}"
    )
# --8<-- [end:library]

assert np.all(np.isfinite(result.means)) and result.n_frames == N_FRAMES

# --8<-- [start:config]
# The same comparison as an experiment file, through the command line's entry point:
#   handsmc run docs/examples/swap_proposal.yaml --out runs/swap_proposal
from pathlib import Path

from experiments.cli import main

config = Path(__file__).with_name("swap_proposal.yaml")
# quick mode (the test suite): few frames and particles, no plots or animation
quick_settings = [
    f"sequence.n_frames={N_FRAMES}",
    "methods.*.n_particles=20",
    "output.animation=false",
    "output.plots=false",
]
quick = [arg for kv in quick_settings for arg in ("--set", kv)] if QUICK else []
assert (
    main(["run", str(config), "--out", "runs/swap_proposal", "--quiet", "--overwrite", *quick]) == 0
)
# --8<-- [end:config]
assert Path("runs/swap_proposal/summary.json").is_file()
