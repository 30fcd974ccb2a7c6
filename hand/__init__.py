"""hand: articulated cardboard models, the natural-motion model and the hand plug-ins.

The package has three layers, each usable on its own:

- the generic articulated model (:mod:`hand.spec`, :mod:`hand.kinematics`,
  :mod:`hand.render`, :mod:`hand.synthetic`, :mod:`hand.observation`, :mod:`hand.overlay`)
  with the 20-DOF cardboard hand (:mod:`hand.hand_model`) as one instance;
- the natural-motion model learned from glove data (:mod:`hand.glove`,
  :mod:`hand.motion_model`, :mod:`hand.bases`, :mod:`hand.manifolds`);
- the tracker plug-ins implementing the :mod:`smc` interfaces (:mod:`hand.state_space`,
  :mod:`hand.priors`, :mod:`hand.proposals`, :mod:`hand.likelihoods`).
"""

from hand.fixtures import DEMO_FIXTURE, list_fixture_trajectories, load_fixture_trajectory
from hand.glove import TEST_SUBJECTS, TRAIN_SUBJECTS, export_test_trajectories
from hand.glove_cleaning import CleaningReport
from hand.hand_model import (
    HAND_POSES,
    apply_dip_coupling,
    cardboard_hand,
    dip_coupling_residual,
    named_pose,
)
from hand.joints import FINGERS, JOINT_LIMITS, JOINT_NAMES, N_JOINTS, clip_to_limits
from hand.kinematics import ArticulatedModel, Projection
from hand.likelihoods import CombinedLikelihood, EdgeLikelihood, SilhouetteLikelihood
from hand.motion_model import NaturalMotionModel
from hand.motion_synthetic import generate_natural_motion
from hand.natural_prior import NaturalPosePrior, ppca_covariance
from hand.observation import Observation, ObservationPipeline
from hand.overlay import draw_projection, save_gif, save_png
from hand.partitions import Partitions, branch_partitions
from hand.priors import GaussianAXPrior, GaussianScaleMixturePrior, ScaleMixturePrior
from hand.proposals import ManifoldProposal, RandomSearchProposal
from hand.render import render_labels, render_silhouettes, silhouette_area
from hand.spec import ArticulatedSpec, JointSpec, LinkSpec, SpecError, load_spec, save_spec
from hand.state_space import StateSpace
from hand.synthetic import SyntheticFrame, SyntheticRenderer, SyntheticSequence, clutter_background
from hand.trajectory import (
    CsvFormat,
    GloveDataError,
    JointTrajectory,
    load_csv_trajectory,
    read_trajectory_csv,
    write_trajectory_csv,
)

__all__ = [
    "FINGERS", "JOINT_LIMITS", "JOINT_NAMES", "N_JOINTS", "clip_to_limits",
    "ArticulatedSpec", "LinkSpec", "JointSpec", "SpecError", "load_spec", "save_spec",
    "ArticulatedModel", "Projection",
    "cardboard_hand", "named_pose", "HAND_POSES", "apply_dip_coupling", "dip_coupling_residual",
    "render_labels", "render_silhouettes", "silhouette_area",
    "SyntheticRenderer", "SyntheticFrame", "SyntheticSequence", "clutter_background",
    "ObservationPipeline", "Observation",
    "draw_projection", "save_png", "save_gif",
    "NaturalMotionModel", "generate_natural_motion",
    "JointTrajectory", "CsvFormat", "GloveDataError", "CleaningReport",
    "load_csv_trajectory", "read_trajectory_csv", "write_trajectory_csv",
    "export_test_trajectories", "TRAIN_SUBJECTS", "TEST_SUBJECTS",
    "load_fixture_trajectory", "list_fixture_trajectories", "DEMO_FIXTURE",
    "StateSpace", "GaussianAXPrior", "ManifoldProposal", "RandomSearchProposal",
    "EdgeLikelihood", "SilhouetteLikelihood", "CombinedLikelihood",
    "ScaleMixturePrior", "GaussianScaleMixturePrior", "NaturalPosePrior", "ppca_covariance",
    "Partitions", "branch_partitions",
]  # fmt: skip
