"""smc: a generic, vectorised sequential Monte Carlo (particle filter) framework.

Plug-ins (initial distribution, transition prior, proposal, likelihood, resampler) are small
classes following the :mod:`smc.interfaces` protocols; :class:`ParticleFilter` composes them
with the standard or the marginal weighting scheme and tracks the log evidence. How the
children meet each observation is the ``update=`` argument (:mod:`smc.updates`): importance
(default), tempered, partitioned or annealed. :func:`backward_simulation` and
:class:`FixedLagSmoother` (:mod:`smc.smoothing`) turn the filter's weighted sets into smoothed
estimates.
"""

from smc.dynamics import LinearGaussianPrior
from smc.errors import DegenerateWeightsError, SMCError
from smc.filter import Callback, FilterResult, FrameDiagnostics, ParticleFilter
from smc.gaussian import GaussianKernel, as_covariance
from smc.initial import GaussianInitial
from smc.interfaces import (
    Initial,
    Likelihood,
    Proposal,
    Recentred,
    Resampler,
    TransitionPrior,
    recenter_parts,
)
from smc.kalman import KalmanResult, kalman_filter, rts_smoother
from smc.likelihoods import LinearGaussianLikelihood, ProductLikelihood
from smc.logmath import ess_from_log_weights, log_sum_exp, normalise_log_weights
from smc.mixture_proposal import MixtureProposal
from smc.observation_driven import ImportanceFunction, ObservationDrivenProposal
from smc.particle_set import ParticleSet
from smc.proposals import BootstrapProposal, GaussianRandomWalkProposal, proposes_from_prior
from smc.resampling import (
    RESAMPLERS,
    MultinomialResampler,
    ResidualResampler,
    StratifiedResampler,
    SystematicResampler,
    make_resampler,
    multinomial_resample,
    offspring_counts,
    residual_resample,
    stratified_resample,
    systematic_resample,
)
from smc.simulate import simulate
from smc.smoothing import (
    FixedLagSmoother,
    ParticleHistory,
    SmoothingResult,
    backward_simulation,
)
from smc.updates import (
    AnnealedUpdate,
    FrameContext,
    ImportanceUpdate,
    IndependentMetropolis,
    MoveTarget,
    PartitionedUpdate,
    TemperedUpdate,
    Update,
    UpdateResult,
    random_walk_metropolis,
)
from smc.weighting import WEIGHTINGS, log_mixture_density

__all__ = [
    "ProductLikelihood", "ObservationDrivenProposal", "ImportanceFunction",
    "AnnealedUpdate",
    "BootstrapProposal",
    "Callback",
    "DegenerateWeightsError",
    "FixedLagSmoother",
    "FilterResult",
    "FrameContext",
    "FrameDiagnostics",
    "GaussianInitial",
    "GaussianKernel",
    "GaussianRandomWalkProposal",
    "ImportanceUpdate",
    "Initial",
    "KalmanResult",
    "MixtureProposal",
    "Likelihood",
    "LinearGaussianLikelihood",
    "LinearGaussianPrior",
    "MoveTarget",
    "IndependentMetropolis",
    "MultinomialResampler",
    "ParticleFilter",
    "ParticleHistory",
    "ParticleSet",
    "PartitionedUpdate",
    "Proposal",
    "RESAMPLERS",
    "Recentred",
    "recenter_parts",
    "Resampler",
    "ResidualResampler",
    "SMCError",
    "SmoothingResult",
    "StratifiedResampler",
    "SystematicResampler",
    "TemperedUpdate",
    "TransitionPrior",
    "Update",
    "UpdateResult",
    "WEIGHTINGS",
    "as_covariance",
    "backward_simulation",
    "ess_from_log_weights",
    "kalman_filter",
    "log_mixture_density",
    "log_sum_exp",
    "make_resampler",
    "multinomial_resample",
    "normalise_log_weights",
    "offspring_counts",
    "proposes_from_prior",
    "random_walk_metropolis",
    "residual_resample",
    "rts_smoother",
    "simulate",
    "stratified_resample",
    "systematic_resample",
]
