"""The built-in plug-ins an experiment file can name, and their typed parameters.

Each built-in is a thin factory around a class of :mod:`smc` or :mod:`hand`: it turns the
file's readable parameters (sigmas in degrees and pixels) into the matrices the class takes,
for whichever state space the method uses. Sigmas given "in joint degrees" are pushed into a
configuration space with
:meth:`hand.tracking.state_space.StateSpace.joint_covariance_to_articulation`
(for orthonormal PCA axes, ``s^2 I_20 -> s^2 I_k``).

=========== ================ ==============================================================
role        name             builds
=========== ================ ==============================================================
initial     around_start     Gaussian around the first frame's state (truth or given pose)
prior       gaussian_ax      :class:`hand.tracking.priors.GaussianAXPrior` (random walk, A = I)
prior       random_search    a Gaussian around the previous estimate, independent of the
                             parent (the paper's random-search baseline as dynamics: with
                             the bootstrap proposal its weights are the likelihood alone)
proposal    bootstrap        :class:`smc.BootstrapProposal` (propose from the prior)
proposal    manifold         :class:`hand.tracking.proposals.ManifoldProposal` (the paper's sampler)
proposal    random_search    :class:`hand.tracking.proposals.RandomSearchProposal`
likelihood  edge             :class:`hand.tracking.edge.EdgeLikelihood`
likelihood  silhouette       :class:`hand.tracking.silhouette.SilhouetteLikelihood`
likelihood  edge_silhouette  their weighted product (a sum in log space)
resampler   multinomial, stratified, systematic, residual (:mod:`smc`)
=========== ================ ==============================================================

A prior or proposal with a ``recenter(particles)`` method (:class:`smc.interfaces.Recentred`)
receives the previous frame's weighted set before each step, from
:meth:`smc.ParticleFilter.run` (the random-search baselines use it).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

import smc
from hand.tracking.adaptive_prior import SubjectAdaptivePrior
from hand.tracking.combined import CombinedLikelihood
from hand.tracking.edge import EdgeLikelihood
from hand.tracking.joint_limits import JointLimits, PotentialSum
from hand.tracking.keypoint_terms import KeypointImportance, KeypointLikelihood
from hand.tracking.natural_prior import NaturalPosePrior, ppca_covariance
from hand.tracking.partitions import branch_partitions
from hand.tracking.priors import GaussianAXPrior, GaussianScaleMixturePrior, ScaleMixturePrior
from hand.tracking.proposals import ManifoldProposal, RandomSearchProposal
from hand.tracking.silhouette import SilhouetteLikelihood
from hand.tracking.silhouette_importance import SilhouetteImportance
from hand.tracking.state_space import StateSpace

__all__ = [
    "register_builtins",
    "AroundStart",
    "RandomSearchPrior",
    "articulation_cov",
    "pose_sigmas",
]


def articulation_cov(state_space: Any, sigma_deg: float) -> np.ndarray:
    """``(k, k)`` articulation covariance equivalent to ``sigma_deg`` per joint."""
    if not sigma_deg > 0:
        raise ValueError(f"sigma_deg must be positive, got {sigma_deg}")
    joint = np.eye(state_space.n_joints) * float(sigma_deg) ** 2
    return state_space.joint_covariance_to_articulation(joint)


def pose_sigmas(
    state_space: Any,
    translation_px: float,
    rotation_rad: float,
    log_scale: float,
    tilt_rad: float = 0.05,
) -> np.ndarray | None:
    """Per-column pose sigmas for the state space's pose (``None`` when it has no pose)."""
    if state_space.pose_dim == 0:
        return None
    p = state_space.pose_dim
    return state_space.state_sigmas(1.0, translation_px, rotation_rad, log_scale, tilt_rad)[:p]


def _pose_cov(
    state_space: Any, t: float, r: float, ls: float, tilt: float = 0.05
) -> np.ndarray | None:
    s = pose_sigmas(state_space, t, r, ls, tilt)
    return None if s is None else np.diag(s**2)


def _state_cov(
    state_space: Any, sigma_deg: float, t: float, r: float, ls: float, tilt: float
) -> np.ndarray:
    p = state_space.pose_dim
    cov = np.zeros((state_space.dim, state_space.dim))
    cov[p:, p:] = articulation_cov(state_space, sigma_deg)
    pc = _pose_cov(state_space, t, r, ls, tilt)
    if pc is not None:
        cov[:p, :p] = pc
    return cov


class AroundStart:
    """Initial particles: a Gaussian around the state of the first frame.

    Parameters
    ----------
    state_space
        Injected: the method's state space.
    initial_state
        Injected: ``(D,)`` state of the first frame (ground truth, or the given pose).
    sigma_deg
        Articulation spread, degrees per joint (pushed into configuration space).
    sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad
        Global-pose spread.
    """

    def __init__(
        self,
        state_space: Any,
        initial_state: Any,
        sigma_deg: float = 2.0,
        sigma_translation_px: float = 2.0,
        sigma_rotation_rad: float = 0.02,
        sigma_log_scale: float = 0.01,
        sigma_tilt_rad: float = 0.05,
    ) -> None:
        self.mean = np.asarray(initial_state, dtype=float).reshape(-1)
        if self.mean.shape != (state_space.dim,):
            raise ValueError(f"initial_state must be ({state_space.dim},), got {self.mean.shape}")
        cov = _state_cov(
            state_space,
            sigma_deg,
            sigma_translation_px,
            sigma_rotation_rad,
            sigma_log_scale,
            sigma_tilt_rad,
        )
        w, v = np.linalg.eigh(cov)
        self._sqrt = v * np.sqrt(np.clip(w, 0.0, None))  # cov = S S^T, PSD allowed

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``n`` initial states ``(n, D)``."""
        z = rng.standard_normal((int(n), self.mean.shape[0]))
        return self.mean + z @ self._sqrt.T


class RandomSearchPrior:
    """The random-search baseline as dynamics: ``p(x_t | x_{t-1}) = N(x_t; c, Sigma)``.

    ``c`` is the previous estimate (set through :meth:`recenter`, which the filter calls
    before every frame; the parents' mean otherwise) and the same for every parent. Paired
    with the bootstrap proposal, ``p / q = 1`` and each hypothesis is weighted by its
    likelihood alone, as in the paper's baseline. Wraps
    :class:`hand.tracking.proposals.RandomSearchProposal`.

    Parameters
    ----------
    state_space
        Injected: the method's state space.
    joint_sigma
        Degrees per joint (the paper: 5), pushed into configuration space.
    sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad
        Global-pose spread of the hypotheses.
    """

    def __init__(
        self,
        state_space: Any,
        joint_sigma: float = 5.0,
        sigma_translation_px: float = 3.0,
        sigma_rotation_rad: float = 0.02,
        sigma_log_scale: float = 0.01,
        sigma_tilt_rad: float = 0.05,
    ) -> None:
        self._q = _random_search_proposal(
            state_space,
            joint_sigma,
            sigma_translation_px,
            sigma_rotation_rad,
            sigma_log_scale,
            sigma_tilt_rad,
        )

    def recenter(self, particles: smc.ParticleSet | None) -> None:
        """Centre the next hypotheses on the weighted mean of ``particles`` (the previous
        frame's set; ``None`` before the first frame): :class:`smc.interfaces.Recentred`,
        called by :meth:`smc.ParticleFilter.run`."""
        self._q.recenter(particles)

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One hypothesis per parent, all from the same Gaussian."""
        return self._q.propose(states, None, rng, None)

    def log_density(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Pairwise ``(M, N)`` (equal columns)."""
        return self._q.log_density(new, old, None, None)

    def log_density_paired(self, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """Paired ``(N,)``."""
        return self._q.log_density_paired(new, old, None, None)


# ---------------------------------------------------------------------------- factories
def _gaussian_ax(
    state_space: Any,
    sigma_deg: float = 3.0,
    articulation_sigma: list[float] | None = None,
    sigma_translation_px: float = 2.0,
    sigma_rotation_rad: float = 0.02,
    sigma_log_scale: float = 0.01,
    sigma_tilt_rad: float = 0.05,
) -> Any:
    """The paper's dynamics N(A X, Sigma_2), A = I (a random walk).

    ``sigma_deg`` is the per-joint spread in degrees; ``articulation_sigma`` (state units, one
    per articulation column) replaces it when given.
    """

    if articulation_sigma is not None:
        cov = np.diag(np.asarray(articulation_sigma, dtype=float) ** 2)
    else:
        cov = articulation_cov(state_space, sigma_deg)
    pc = _pose_cov(
        state_space, sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad
    )
    return GaussianAXPrior(state_space, cov, pose_cov=pc)


def _manifold(
    state_space: Any,
    motion_model: Any,
    sigma: float = 0.1,
    sigma_deg: float = 3.0,
    sigma_translation_px: float = 2.0,
    sigma_rotation_rad: float = 0.02,
    sigma_log_scale: float = 0.01,
    sigma_tilt_rad: float = 0.05,
    defensive_fraction: float = 0.05,
    defensive_sigma_deg: float | None = None,
    basis_tolerance: float = 0.05,
    anchor: Literal["manifold", "parent"] = "manifold",
    defensive: Literal["random_walk", "dynamics"] = "random_walk",
) -> Any:
    """The paper's manifold sampler (along the nearest manifold between basis configurations).

    ``s' ~ N(s, sigma^2)`` along the nearest manifold, then ``N(A X~, Sigma_1)`` with
    ``Sigma_1`` from ``sigma_deg``; a ``defensive_fraction`` of random-walk children with
    ``defensive_sigma_deg`` (default ``sigma_deg``). ``anchor: parent`` steps parallel to
    the nearest manifold from the parent instead of snapping onto it. ``defensive:
    dynamics`` draws the defensive children from the method's prior instead (the whole
    state, bursts included: :class:`smc.MixtureProposal` of the bootstrap and the manifold
    walk; ``defensive_sigma_deg`` does not apply).
    """

    from_dynamics = defensive == "dynamics"
    if from_dynamics and defensive_sigma_deg is not None:
        raise ValueError("defensive_sigma_deg applies to defensive: random_walk only")
    if from_dynamics and not 0.0 < defensive_fraction < 1.0:
        raise ValueError(
            f"defensive: dynamics needs defensive_fraction in (0, 1), got {defensive_fraction}"
        )
    cov = articulation_cov(state_space, sigma_deg)
    dcov = (
        None if defensive_sigma_deg is None else articulation_cov(state_space, defensive_sigma_deg)
    )
    walk = ManifoldProposal.from_model(
        motion_model,
        state_space,
        sigma,
        cov,
        pose_cov=_pose_cov(
            state_space, sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad
        ),
        defensive_fraction=0.0 if from_dynamics else defensive_fraction,
        defensive_cov=dcov,
        basis_tolerance=basis_tolerance,
        anchor=anchor,
    )
    if not from_dynamics:
        return walk
    return smc.MixtureProposal(
        [smc.BootstrapProposal(), walk], [defensive_fraction, 1.0 - defensive_fraction]
    )


def _random_search_proposal(
    state_space: Any,
    joint_sigma: float = 5.0,
    sigma_translation_px: float = 3.0,
    sigma_rotation_rad: float = 0.02,
    sigma_log_scale: float = 0.01,
    sigma_tilt_rad: float = 0.05,
) -> Any:
    """Hypotheses from N(previous estimate, joint_sigma^2 per joint) (the paper's baseline)."""

    ps = pose_sigmas(
        state_space, sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad
    )
    return RandomSearchProposal.from_joint_sigma(state_space, joint_sigma, ps)


def _branch_groups(model: Any, state_space: Any) -> tuple[list[list[int]], list[list[int]]]:
    """State-column groups and joint-index groups of the model's branches (joint space)."""

    parts = branch_partitions(model, state_space)
    p = state_space.pose_dim
    joints = [[c - p for c in g if c >= p] for g in parts.state_dims]
    return parts.state_partitions, joints


def _heavy_tailed(
    state_space: Any,
    model: Any,
    motion_model: Any,
    sigma_deg: float = 3.0,
    tail_prob: float = 0.1,
    tail_scale: float = 4.0,
    reset_prob: float = 0.0,
    reset_to: str = "natural",
    reset_sigma_deg: float = 5.0,
    off_subspace_sigma_deg: float | None = None,
    sigma_translation_px: float = 2.0,
    sigma_rotation_rad: float = 0.02,
    sigma_log_scale: float = 0.01,
    sigma_tilt_rad: float = 0.05,
) -> Any:
    """Heavy-tailed random walk (:class:`hand.tracking.priors.ScaleMixturePrior`).

    Each dimension moves by ``sigma`` with probability ``1 - tail_prob`` and by
    ``tail_scale * sigma`` otherwise (``sigma_deg`` per joint, pushed into configuration
    space; the pose sigmas for the pose). With ``reset_prob > 0`` each branch (finger) of a
    joint-space state, or the whole configuration, is redrawn from the natural-motion model
    with that probability per frame (recovery after a loss): from the model's
    probabilistic-PCA Gaussian (``reset_to: natural``) or from its basis configurations
    (``reset_to: bases``: an equal mixture of Gaussians of ``reset_sigma_deg`` per joint
    around them).

    ``off_subspace_sigma_deg`` (joint space): the step is ``sigma_deg`` along the learned
    configuration axes and this (smaller) value off them, a full covariance, with one burst
    scale for the whole state (:class:`hand.tracking.priors.GaussianScaleMixturePrior`; not for the
    partitioned update, no resets).
    """

    p = state_space.pose_dim
    sig = state_space.state_sigmas(
        sigma_deg, sigma_translation_px, sigma_rotation_rad, sigma_log_scale, sigma_tilt_rad
    )
    if off_subspace_sigma_deg is not None:
        if state_space.kind != "joint":
            raise ValueError("off_subspace_sigma_deg needs state_space: joint")
        if not off_subspace_sigma_deg > 0:
            raise ValueError(
                f"off_subspace_sigma_deg must be positive, got {off_subspace_sigma_deg}"
            )
        if reset_prob > 0:
            raise ValueError("off_subspace_sigma_deg and reset_prob cannot be combined")
        axes = np.asarray(motion_model.components, dtype=float)
        on = axes.T @ axes
        cov = np.diag(sig**2)
        cov[p:, p:] = sigma_deg**2 * on + off_subspace_sigma_deg**2 * (np.eye(on.shape[0]) - on)
        return GaussianScaleMixturePrior(state_space, cov, tail_prob, tail_scale)
    if reset_prob <= 0:
        return ScaleMixturePrior(state_space, sig, tail_prob, tail_scale)
    if reset_to not in ("natural", "bases"):
        raise ValueError(f"reset_to must be 'natural' or 'bases', got {reset_to!r}")
    joint = state_space.kind == "joint"
    if reset_to == "bases":
        bases = np.asarray(motion_model.bases, dtype=float)
        if joint:
            bases = motion_model.to_joint_angles(bases)
        mean = np.zeros((bases.shape[0], state_space.dim))
        mean[:, p:] = bases
        cov = np.eye(state_space.dim)
        cov[p:, p:] = articulation_cov(state_space, reset_sigma_deg)
    else:
        mean = np.zeros(state_space.dim)
        cov = np.eye(state_space.dim)
        if joint:
            mean[p:], cov[p:, p:] = ppca_covariance(motion_model)
        else:
            cov[p:, p:] = np.diag(np.asarray(motion_model.component_variances, dtype=float))
    if joint:
        groups, _ = _branch_groups(model, state_space)
        groups = [[c for c in g if c >= p] for g in groups]
    else:
        groups = [list(range(p, state_space.dim))]
    return ScaleMixturePrior(
        state_space,
        sig,
        tail_prob,
        tail_scale,
        reset_groups=[g for g in groups if g],
        reset_prob=reset_prob,
        reset_mean=mean,
        reset_cov=cov,
    )


def _importance_update() -> Any:
    """One reweighting of the proposed particles by the likelihood (the default)."""

    return smc.ImportanceUpdate()


def _partitions_param(value: Any, model: Any, state_space: Any, what: str) -> Any:
    if value is None:
        return None
    if value == "branches":
        return _branch_groups(model, state_space)[0]
    if isinstance(value, str):
        raise ValueError(f"{what} must be 'branches', a list of lists of state columns or null")
    return value


def _tempered_settings(params: dict[str, Any] | None) -> Any:

    return None if params is None else smc.TemperedUpdate(**params)


def _partitioned_update(
    model: Any,
    state_space: Any,
    partitions: str | list[list[int]] = "branches",
    tempered: dict[str, Any] | None = None,
) -> Any:
    """Partitioned sampling (MacCormick & Isard 2000) over ordered groups of state columns.

    ``partitions: branches`` (default) uses the object's branches: palm and global pose,
    then thumb, index, middle, ring and little for the hand (joint space only). ``tempered``
    (the :class:`smc.TemperedUpdate` parameters) tempers inside each group.
    """

    groups = _partitions_param(partitions, model, state_space, "partitions")
    return smc.PartitionedUpdate(groups, tempered=_tempered_settings(tempered))


def _annealed_update(
    model: Any,
    state_space: Any,
    layers: int = 10,
    survival: float = 0.5,
    diffusion: float = 1.0,
    shrink: float | None = None,
    partitions: str | list[list[int]] | None = None,
) -> Any:
    """The annealed particle filter (Deutscher, Blake & Reid 2000): a search, no evidence.

    ``partitions: branches`` diffuses one branch per layer in turn (partitioned annealing,
    Deutscher & Reid 2005).
    """

    groups = _partitions_param(partitions, model, state_space, "partitions")
    return smc.AnnealedUpdate(layers, survival, diffusion, shrink, groups)


def _tempered_update(
    target_ess: float = 0.5,
    criterion: str = "ess",
    n_moves: int = 2,
    max_stages: int = 100,
    scale: float | None = None,
    independent_fraction: float = 0.0,
    independent_inflation: float = 1.5,
    chain_length: int | None = None,
) -> Any:
    """Adaptive likelihood tempering with random-walk Metropolis moves inside a frame.

    ``independent_fraction > 0`` mixes in independent proposals from a Gaussian fitted to
    the cloud (``smc.IndependentMetropolis``, Chopin 2002): that share of the particles
    proposes from it at each move, spread ``independent_inflation`` times the cloud's.
    ``chain_length`` makes each stage waste-free (Dau & Chopin 2022): ``N / chain_length``
    chains of ``chain_length - 1`` moves, every state kept (``n_moves`` then unused).
    """

    move = None
    if not 0.0 <= independent_fraction <= 1.0:
        raise ValueError(f"independent_fraction must be in [0, 1], got {independent_fraction}")
    if not independent_inflation > 0.0:
        raise ValueError(f"independent_inflation must be positive, got {independent_inflation}")
    if independent_fraction:
        move = smc.IndependentMetropolis(independent_fraction, independent_inflation)
    return smc.TemperedUpdate(
        target_ess, criterion, n_moves, max_stages, scale, move, chain_length=chain_length
    )


def _bootstrap() -> Any:
    """Propose from the prior (CONDENSATION)."""

    return smc.BootstrapProposal()


#: ``params_model(factory, model_name) -> (model, injected names)``: the registry's builder
#: of a strict parameter model from a factory's signature
#: (:meth:`experiments.registry.Registry.params_model_from_signature`).
ParamsModelBuilder = Callable[[Any, str], tuple[type[BaseModel], tuple[str, ...]]]


def _likelihood_params(params_model: ParamsModelBuilder) -> tuple[type, type]:
    """Strict parameter models of the edge and silhouette terms, from their signatures."""

    edge, _ = params_model(EdgeLikelihood, "EdgeParams")
    sil, _ = params_model(SilhouetteLikelihood, "SilhouetteParams")
    return edge, sil


def _edge_silhouette_entry(params_model: ParamsModelBuilder) -> tuple[Any, type]:
    """The combined likelihood's factory and its params model (nested, strict)."""

    edge_model, sil_model = _likelihood_params(params_model)

    class EdgeSilhouetteParams(BaseModel):
        """Parameters of the combined edge + silhouette likelihood."""

        model_config = ConfigDict(extra="forbid")
        edge: edge_model = Field(default_factory=edge_model)  # type: ignore[valid-type]
        silhouette: sil_model = Field(default_factory=sil_model)  # type: ignore[valid-type]
        edge_weight: float = 1.0
        silhouette_weight: float = 1.0
        temperature: float = Field(
            1.0, gt=0, description="divide the image log likelihood by this (see hand docs)"
        )
        natural_prior: float = Field(
            0.0,
            ge=0,
            description="weight of the natural-motion model as a soft prior over joint "
            "angles (hand.tracking.natural_prior; 0: off)",
        )
        natural_prior_adapt: float = Field(
            0.0,
            ge=0,
            description="adapt the natural prior to the tracked hand: the variance between "
            "hands (subjects, tasks) as a multiple of the prior's covariance "
            "(hand.tracking.adaptive_prior; 0: off, the shared prior throughout)",
        )
        natural_prior_adapt_within: float | None = Field(
            None,
            gt=0,
            description="the variance within one hand's motion, a multiple of the prior's "
            "covariance (default 1 - natural_prior_adapt: the covariance is split, so the "
            "prior before the first frame is the shared one)",
        )
        natural_prior_adapt_frames: float = Field(
            30.0,
            ge=1,
            description="frames that count as one independent observation of the hand's "
            "offset for natural_prior_adapt (consecutive frames are correlated)",
        )
        natural_prior_dof: float | None = Field(
            None,
            gt=0,
            description="heavy tails for the natural prior: a Student-t with these degrees "
            "of freedom and the Gaussian's curvature at its mean (null: the Gaussian)",
        )
        joint_limits: bool = Field(
            False,
            description="refuse states outside the joint limits (hand.tracking.joint_limits; "
            "a finger bent backwards projects like one bent forwards)",
        )
        keypoints: float = Field(
            0.0,
            ge=0,
            description="weight of the detected-keypoint term (hand.tracking.keypoint_terms."
            "KeypointLikelihood; 0: off; needs sequence.detector)",
        )
        keypoint_sigma_px: float = Field(8.0, gt=0, description="keypoint error scale, pixels")
        keypoint_dof: float = Field(4.0, gt=0, description="t degrees of freedom")

        @model_validator(mode="after")
        def _adapt_needs_prior(self) -> EdgeSilhouetteParams:
            if self.natural_prior_adapt > 0 and self.natural_prior <= 0:
                raise ValueError(
                    "natural_prior_adapt needs natural_prior > 0 (the prior it adapts)"
                )
            if self.natural_prior_adapt >= 1 and self.natural_prior_adapt_within is None:
                raise ValueError(
                    "natural_prior_adapt must be < 1 without natural_prior_adapt_within (it "
                    f"splits the covariance), got {self.natural_prior_adapt}"
                )
            if self.natural_prior_dof is not None and self.natural_prior <= 0:
                raise ValueError("natural_prior_dof needs natural_prior > 0 (the prior it shapes)")
            return self

    def edge_silhouette(
        model: Any,
        state_space: Any,
        motion_model: Any,
        edge: Any,
        silhouette: Any,
        edge_weight: float,
        silhouette_weight: float,
        temperature: float,
        natural_prior: float,
        natural_prior_adapt: float,
        natural_prior_adapt_within: float | None,
        natural_prior_adapt_frames: float,
        natural_prior_dof: float | None,
        joint_limits: bool,
        keypoints: float,
        keypoint_sigma_px: float,
        keypoint_dof: float,
    ) -> Any:
        """The paper's p(Z|X) = p_a prod_k p_k: edge and silhouette terms, weighted (log space);
        with ``keypoints > 0`` fused with a detector's keypoints (smc.ProductLikelihood)."""

        e = EdgeLikelihood(model, state_space, **edge.model_dump())
        s = SilhouetteLikelihood(model, state_space, **silhouette.model_dump())
        potentials: list[Any] = []
        if natural_prior > 0 or joint_limits:
            if state_space.kind == "joint":
                groups = _branch_groups(model, state_space)[1]
            else:  # one part carries the prior; a configuration space has no branches
                n_parts = len(_branch_groups(model, _joint_twin(state_space))[1])
                groups = [list(range(state_space.n_joints))] + [[]] * (n_parts - 1)
        if natural_prior > 0:
            mean, cov = ppca_covariance(motion_model)
            if natural_prior_adapt > 0:
                potentials.append(SubjectAdaptivePrior(
                    state_space, mean, cov, natural_prior, groups, between=natural_prior_adapt,
                    within=natural_prior_adapt_within,
                    frames_per_observation=natural_prior_adapt_frames, dof=natural_prior_dof,
                ))  # fmt: skip
            else:
                potentials.append(NaturalPosePrior(
                    state_space, mean, cov, natural_prior, groups, dof=natural_prior_dof
                ))  # fmt: skip
        if joint_limits:
            potentials.append(JointLimits(state_space, model.lower, model.upper, groups))
        prior = None
        if potentials:
            prior = potentials[0] if len(potentials) == 1 else PotentialSum(potentials)
        image = CombinedLikelihood(
            [(e, edge_weight), (s, silhouette_weight)], temperature=temperature, prior=prior
        )
        if keypoints <= 0:
            return image
        term = KeypointLikelihood(model, state_space, sigma_px=keypoint_sigma_px, dof=keypoint_dof)
        return smc.ProductLikelihood([(image, 1.0), (term, keypoints)])

    return edge_silhouette, EdgeSilhouetteParams


def _silhouette_driven(
    model: Any,
    state_space: Any,
    motion_model: Any,
    fraction: float = 0.1,
    sigma_translation_px: float = 15.0,
    sigma_rotation_rad: float = 0.3,
    sigma_log_scale: float = 0.15,
    sigma_tilt_rad: float = 0.05,
    sigma_deg: float = 10.0,
) -> Any:
    """ICONDENSATION from the image alone: a ``fraction`` of the particles from the
    silhouette's moments (pose) and the basis configurations (articulation), weighted by the
    exact mixture (:class:`smc.ObservationDrivenProposal`,
    :class:`hand.tracking.silhouette_importance.SilhouetteImportance`; ``pose: similarity``
    or ``weak_perspective``)."""
    bases = motion_model.to_joint_angles(np.asarray(motion_model.bases, dtype=float))
    importance = SilhouetteImportance(
        model, state_space, bases, sigma_translation_px=sigma_translation_px,
        sigma_rotation_rad=sigma_rotation_rad, sigma_log_scale=sigma_log_scale,
        sigma_tilt_rad=sigma_tilt_rad, sigma_deg=sigma_deg,
    )  # fmt: skip
    return smc.ObservationDrivenProposal(importance, fraction)


def _keypoint_driven(
    model: Any,
    state_space: Any,
    initial_state: Any,
    fraction: float = 0.3,
    sigma_deg: float = 6.0,
    sigma_translation_px: float = 4.0,
    sigma_rotation_rad: float = 0.05,
    sigma_log_scale: float = 0.03,
    sigma_tilt_rad: float = 0.05,
    max_rms_px: float = 25.0,
    laplace_sigma_px: float | None = None,
    anchored: bool = False,
) -> Any:
    """ICONDENSATION with a keypoint detector: a ``fraction`` of the particles around the
    state fitted to the frame's detected keypoints, the rest from the dynamics, weighted by
    the exact mixture (:class:`smc.ObservationDrivenProposal`,
    :class:`hand.tracking.keypoint_terms.KeypointImportance`; needs ``pose: similarity`` or
    ``weak_perspective``)."""
    importance = KeypointImportance(
        model, state_space, initial_state, sigma_deg=sigma_deg,
        sigma_translation_px=sigma_translation_px, sigma_rotation_rad=sigma_rotation_rad,
        sigma_log_scale=sigma_log_scale, sigma_tilt_rad=sigma_tilt_rad, max_rms_px=max_rms_px,
        laplace_sigma_px=laplace_sigma_px, anchored=anchored,
    )  # fmt: skip
    return smc.ObservationDrivenProposal(importance, fraction)


def _joint_twin(state_space: Any) -> Any:

    return StateSpace.joint_space(state_space.joint_names, pose=state_space.pose)


def _resampler(cls_name: str) -> Any:
    def make() -> Any:

        return getattr(smc, cls_name)()

    make.__doc__ = f"smc.{cls_name}"
    return make


def register_builtins(registry: Any) -> None:
    """Register the built-in plug-ins in ``registry`` (names already taken are kept)."""

    def add(role: str, name: str, factory: Any) -> None:
        if name not in registry._entries[role]:
            registry.register(role, name, factory)

    add("initial", "around_start", AroundStart)
    add("prior", "gaussian_ax", _gaussian_ax)
    add("prior", "random_search", RandomSearchPrior)
    add("proposal", "bootstrap", _bootstrap)
    add("proposal", "manifold", _manifold)
    add("proposal", "random_search", _random_search_proposal)
    add("proposal", "keypoint_driven", _keypoint_driven)
    add("proposal", "silhouette_driven", _silhouette_driven)

    add("likelihood", "edge", EdgeLikelihood)
    add("likelihood", "silhouette", SilhouetteLikelihood)
    if "edge_silhouette" not in registry._entries["likelihood"]:
        factory, params = _edge_silhouette_entry(registry.params_model_from_signature)
        registry.register("likelihood", "edge_silhouette", factory, params_model=params,
                          inject=("model", "state_space", "motion_model"))  # fmt: skip
    add("prior", "heavy_tailed", _heavy_tailed)
    add("update", "importance", _importance_update)
    add("update", "tempered", _tempered_update)
    add("update", "partitioned", _partitioned_update)
    add("update", "annealed", _annealed_update)
    for name, cls in (
        ("multinomial", "MultinomialResampler"),
        ("stratified", "StratifiedResampler"),
        ("systematic", "SystematicResampler"),
        ("residual", "ResidualResampler"),
    ):
        add("resampler", name, _resampler(cls))
