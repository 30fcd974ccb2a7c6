"""hand: articulated cardboard models, the natural-motion model and the hand plug-ins.

The package has three sub-packages, one role each; every public name is importable from
``hand`` itself:

- :mod:`hand.model`: the articulated model (spec, kinematics, the 20-DOF cardboard hand,
  rendering, synthetic frames, the observation pipeline, overlays);
- :mod:`hand.motion`: natural motion learned from glove data (glove loaders and cleaning,
  trajectories, the PCA configuration space, bases, manifolds, synthetic motion, fixtures);
- :mod:`hand.tracking`: the plug-ins implementing the :mod:`smc` interfaces (state space,
  priors, proposals, likelihoods, partitions).
"""

from hand.model.cardboard import (
    HAND_POSES,
    apply_dip_coupling,
    cardboard_hand,
    dip_coupling_residual,
    named_pose,
)
from hand.model.joints import FINGERS, JOINT_LIMITS, JOINT_NAMES, N_JOINTS, clip_to_limits
from hand.model.keypoints import KEYPOINT_NAMES, TIP_KEYPOINTS, keypoint_columns, model_keypoints
from hand.model.kinematics import ArticulatedModel, Projection
from hand.model.observation import Observation, ObservationPipeline
from hand.model.overlay import draw_projection, save_gif, save_png
from hand.model.render import render_labels, render_silhouettes, silhouette_area
from hand.model.spec import (
    ArticulatedSpec,
    JointSpec,
    LinkSpec,
    SpecError,
    load_spec,
    register_spec,
    save_spec,
)
from hand.model.synthetic import (
    SyntheticFrame,
    SyntheticRenderer,
    SyntheticSequence,
    clutter_background,
)
from hand.motion.fixtures import DEMO_FIXTURE, list_fixture_trajectories, load_fixture_trajectory
from hand.motion.glove import TEST_SUBJECTS, TRAIN_SUBJECTS, export_test_trajectories
from hand.motion.glove_cleaning import CleaningReport
from hand.motion.natural_motion import NaturalMotionModel
from hand.motion.synthetic import generate_natural_motion
from hand.motion.trajectory import (
    CsvFormat,
    GloveDataError,
    JointTrajectory,
    load_csv_trajectory,
    read_trajectory_csv,
    write_trajectory_csv,
)
from hand.tracking.combined import CombinedLikelihood
from hand.tracking.edge import EdgeLikelihood
from hand.tracking.keypoint_fit import KeypointFit, fit_state_to_keypoints, fit_to_keypoints
from hand.tracking.keypoint_terms import KeypointImportance, KeypointLikelihood
from hand.tracking.natural_prior import NaturalPosePrior, ppca_covariance
from hand.tracking.partitions import Partitions, branch_partitions
from hand.tracking.priors import GaussianAXPrior, GaussianScaleMixturePrior, ScaleMixturePrior
from hand.tracking.proposals import ManifoldProposal, RandomSearchProposal
from hand.tracking.silhouette import SilhouetteLikelihood
from hand.tracking.state_space import StateSpace

__all__ = [
    "FINGERS", "JOINT_LIMITS", "JOINT_NAMES", "N_JOINTS", "clip_to_limits",
    "ArticulatedSpec", "LinkSpec", "JointSpec", "SpecError", "load_spec", "save_spec",
    "register_spec",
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
    "KEYPOINT_NAMES", "TIP_KEYPOINTS", "keypoint_columns", "model_keypoints",
    "KeypointFit", "fit_to_keypoints", "fit_state_to_keypoints",
    "KeypointLikelihood", "KeypointImportance",
]  # fmt: skip
