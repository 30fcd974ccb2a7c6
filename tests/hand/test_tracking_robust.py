"""The pieces of the robust hand tracker: heavy-tailed prior, natural prior, parts, branches."""

import numpy as np
import pytest
from scipy import integrate, stats

import smc
from hand.model.cardboard import cardboard_hand
from hand.model.kinematics import ArticulatedModel
from hand.motion.natural_motion import NaturalMotionModel
from hand.testing import log_likelihood_reference, rendered_fixture_frame
from hand.tracking.combined import CombinedLikelihood
from hand.tracking.edge import EdgeLikelihood
from hand.tracking.joint_limits import JointLimits, PotentialSum
from hand.tracking.natural_prior import NaturalPosePrior, ppca_covariance
from hand.tracking.partitions import branch_partitions
from hand.tracking.priors import ScaleMixturePrior
from hand.tracking.silhouette import SilhouetteLikelihood
from hand.tracking.state_space import StateSpace

POSE = np.array([160.0, 125.0])


@pytest.fixture(scope="module")
def scene():
    return rendered_fixture_frame("s7_zip_tie_t1", 0, POSE, seed=0)


# ------------------------------------------------------------------ heavy-tailed prior
def test_scale_mixture_density_is_the_mixture_and_normalised():
    space = StateSpace.joint_space(("a",), pose="none")
    prior = ScaleMixturePrior(space, [2.0], tail_prob=0.2, tail_scale=5.0)
    x = np.linspace(-40, 40, 9)[:, None]
    want = np.log(
        0.8 * stats.norm.pdf(x[:, 0], 1.0, 2.0) + 0.2 * stats.norm.pdf(x[:, 0], 1.0, 10.0)
    )
    got = prior.log_density_paired(x, np.ones_like(x))
    np.testing.assert_allclose(got, want, rtol=1e-12)
    total, _ = integrate.quad(
        lambda v: np.exp(prior.log_density_paired(np.array([[v]]), np.zeros((1, 1)))[0]), -80, 80
    )
    assert total == pytest.approx(1.0, abs=1e-8)


def test_scale_mixture_samples_match_the_density():
    space = StateSpace.joint_space(("a", "b"), pose="none")
    prior = ScaleMixturePrior(space, [1.0, 3.0], tail_prob=0.1, tail_scale=6.0)
    x = prior.sample(np.zeros((200_000, 2)), np.random.default_rng(1))
    for d, s in enumerate((1.0, 3.0)):
        var = 0.9 * s**2 + 0.1 * (6 * s) ** 2
        assert x[:, d].var() == pytest.approx(var, rel=0.03)
        # tails: P(|step| > 3 sigma) is the mixture's, far above a Gaussian's 0.27 %
        p = 0.9 * 2 * stats.norm.sf(3) + 0.1 * 2 * stats.norm.sf(0.5)
        assert np.mean(np.abs(x[:, d]) > 3 * s) == pytest.approx(p, abs=0.003)


def test_scale_mixture_resets_are_an_exact_mixture_and_pairwise_agrees():
    space = StateSpace.joint_space(("a", "b", "c"), pose="none")
    mean, cov = np.array([10.0, -5.0, 3.0]), np.diag([4.0, 9.0, 1.0])
    prior = ScaleMixturePrior(space, [1.0, 1.0, 1.0], 0.0, 1.0, reset_groups=[[0, 1]],
                              reset_prob=0.3, reset_mean=mean, reset_cov=cov)  # fmt: skip
    new = np.array([[10.0, -5.0, 0.5], [0.2, 0.1, -0.3]])
    old = np.zeros((2, 3))
    walk = stats.norm.logpdf(new, old, 1.0)
    fresh = stats.multivariate_normal.logpdf(new[:, :2], mean[:2], cov[:2, :2])
    want = np.logaddexp(np.log(0.7) + walk[:, :2].sum(1), np.log(0.3) + fresh) + walk[:, 2]
    np.testing.assert_allclose(prior.log_density_paired(new, old), want, rtol=1e-12)
    pair = prior.log_density(new, np.vstack([old, old + 1.0]))
    np.testing.assert_allclose(np.diag(pair[:, :2]), want, rtol=1e-12)
    x = prior.sample(np.zeros((100_000, 3)), np.random.default_rng(2))
    near = np.abs(x[:, 0] - 10.0) < 4.0  # only resets land there
    assert near.mean() == pytest.approx(0.3 * (stats.norm.cdf(2) - stats.norm.cdf(-2)), abs=0.01)


def test_scale_mixture_rejects_bad_arguments():
    space = StateSpace.joint_space(("a", "b"), pose="none")
    with pytest.raises(ValueError, match="sigmas"):
        ScaleMixturePrior(space, [1.0, -1.0])
    with pytest.raises(ValueError, match="tail_prob"):
        ScaleMixturePrior(space, [1.0, 1.0], tail_prob=1.0)
    with pytest.raises(ValueError, match=r"reset_groups\[0\]\[1\]"):
        ScaleMixturePrior(space, [1.0, 1.0], reset_groups=[[0, 5]], reset_prob=0.1,
                          reset_mean=np.zeros(2), reset_cov=np.eye(2))  # fmt: skip


# ------------------------------------------------------------------ natural prior
def test_ppca_prior_is_the_gaussian_and_its_parts_sum_to_it():
    mm = NaturalMotionModel.default()
    mean, cov = ppca_covariance(mm)
    space = StateSpace.joint_space(mm.joint_names)
    groups = [[], [0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 10, 11], [12, 13, 14, 15], [16, 17, 18, 19]]
    prior = NaturalPosePrior(space, mean, cov, weight=0.7, groups=groups)
    x = np.concatenate(
        [np.zeros((5, 2)), mean + np.random.default_rng(3).normal(size=(5, 20)) * 15], 1
    )
    want = 0.7 * stats.multivariate_normal.logpdf(x[:, 2:], mean, cov)
    np.testing.assert_allclose(prior.log_density(x), want, rtol=1e-10)
    np.testing.assert_allclose(prior.log_density_parts(x).sum(1), want, rtol=1e-10)
    # the retained axes are wide, the discarded ones narrow: natural synergies cost little
    along = mean + 2 * np.sqrt(mm.component_variances[0]) * mm.components[0]
    off = mean + 2 * np.sqrt(mm.component_variances[0]) * np.linalg.svd(
        np.eye(20) - mm.components.T @ mm.components)[0][:, 0]  # fmt: skip
    lo = prior.log_density(np.concatenate([[0, 0], along])[None])
    hi = prior.log_density(np.concatenate([[0, 0], off])[None])
    assert lo[0] > hi[0] + 10


# ------------------------------------------------------------------ likelihood parts
def test_parts_sum_to_the_likelihood_and_temperature_divides(scene):
    model, space, obs, truth = scene
    e, s = EdgeLikelihood(model, space), SilhouetteLikelihood(model, space)
    mm = NaturalMotionModel.default()
    groups = [[c - 2 for c in g if c >= 2] for g in branch_partitions(model, space).state_dims]
    prior = NaturalPosePrior(space, *ppca_covariance(mm), 1.0, groups)
    plain = CombinedLikelihood([(e, 1.0), (s, 1.0)])
    hot = CombinedLikelihood([(e, 1.0), (s, 1.0)], temperature=4.0, prior=prior)
    x = truth + np.random.default_rng(4).normal(size=(64, truth.size)) * 4.0
    base = plain.log_likelihood(x, obs)
    parts = plain.log_likelihood_parts(x, obs)
    assert parts.shape == (64, 6)
    np.testing.assert_allclose(parts.sum(1), base, rtol=1e-10, atol=1e-9)
    want = base / 4.0 + prior.log_density(x)
    np.testing.assert_allclose(hot.log_likelihood(x, obs), want, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(hot.log_likelihood_parts(x, obs).sum(1), want, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(log_likelihood_reference(hot, x[:4], obs), want[:4], atol=1e-8)


def test_a_finger_part_sees_only_its_finger(scene):
    model, space, obs, truth = scene
    lik = CombinedLikelihood(
        [(EdgeLikelihood(model, space), 1.0), (SilhouetteLikelihood(model, space), 1.0)]
    )
    x = np.repeat(truth[None], 2, axis=0)
    x[1, 18:22] += [40.0, 10.0, 40.0, 30.0]  # move the little finger only
    parts = lik.log_likelihood_parts(x, obs)
    moved = np.abs(parts[1] - parts[0]) > 1e-9
    assert moved[5] and parts[1, 5] < parts[0, 5]  # the little finger's part falls
    assert not moved[1:5].any()  # thumb, index, middle, ring: unchanged (no overlap here)


def test_branch_partitions_of_the_hand_and_errors():
    model = ArticulatedModel(cardboard_hand())
    space = StateSpace.joint_space(model.joint_names)
    p = branch_partitions(model, space)
    assert p.names == ("palm", "thumb_metacarpal", "index_proximal", "middle_proximal",
                       "ring_proximal", "little_proximal")  # fmt: skip
    cols = sorted(c for g in p.state_dims for c in g)
    assert cols == list(range(space.dim))
    for g, links in zip(p.state_dims[1:], p.links[1:], strict=True):
        names = {model.link_names[i].split("_")[0] for i in links}
        assert len(names) == 1
        assert {space.labels[c].split("_")[0] for c in g} == names
    mm = NaturalMotionModel.default()
    with pytest.raises(ValueError, match="joint-angle state space"):
        branch_partitions(model, StateSpace.from_motion_model(mm))


def test_partitioned_update_runs_on_the_hand_and_replays(scene):
    model, space, obs, truth = scene
    lik = CombinedLikelihood(
        [(EdgeLikelihood(model, space), 1.0), (SilhouetteLikelihood(model, space), 1.0)]
    )
    prior = ScaleMixturePrior(space, np.full(space.dim, 2.0), 0.1, 4.0)
    parts = branch_partitions(model, space).state_partitions

    def run():
        pf = smc.ParticleFilter(initial=smc.GaussianInitial(truth, np.eye(truth.size)), prior=prior,
                                likelihood=lik, update=smc.PartitionedUpdate(parts),
                                n_particles=60, ess_threshold=1.0, seed=5)  # fmt: skip
        return pf.run([obs, obs, obs])

    a, b = run(), run()
    np.testing.assert_array_equal(a.means, b.means)
    assert list(a.stages[1:]) == [6, 6] and list(a.n_likelihood_evals[1:]) == [7 * 60, 7 * 60]
    # on a static frame the estimate stays on the hand: tips within a few pixels of the truth
    tips = model.project(*space.to_render(a.means[-1:])).end_effector_tips
    true_tips = model.project(*space.to_render(truth[None])).end_effector_tips
    assert np.abs(tips - true_tips).max() < 8.0


# ------------------------------------------------------------------ joint limits
def test_joint_limits_refuse_exactly_the_states_outside_and_mark_their_part(scene):
    model, space, obs, truth = scene
    groups = [[c - 2 for c in g if c >= 2] for g in branch_partitions(model, space).state_dims]
    limits = JointLimits(space, model.lower, model.upper, groups)
    rng = np.random.default_rng(5)
    x = truth + np.concatenate([np.zeros((200, 2)), rng.normal(0, 40, (200, 20))], axis=1)
    theta = x[:, 2:]
    outside = (theta < model.lower) | (theta > model.upper)
    np.testing.assert_array_equal(np.isinf(limits.log_density(x)), outside.any(axis=1))
    assert np.all(limits.log_density(x)[~outside.any(axis=1)] == 0.0)
    parts = limits.log_density_parts(x)
    for part, group in enumerate(groups):
        want = outside[:, group].any(axis=1) if group else np.zeros(200, bool)
        np.testing.assert_array_equal(np.isinf(parts[:, part]), want)
    np.testing.assert_array_equal(parts.sum(1), limits.log_density(x))
    # in the likelihood: -inf outside, unchanged inside, alone or summed with the natural prior
    natural = NaturalPosePrior(space, *ppca_covariance(NaturalMotionModel.default()), 1.0, groups)
    plain = CombinedLikelihood([(EdgeLikelihood(model, space), 1.0)], prior=natural)
    both = CombinedLikelihood(
        [(EdgeLikelihood(model, space), 1.0)], prior=PotentialSum([natural, limits])
    )
    a, b = plain.log_likelihood(x, obs), both.log_likelihood(x, obs)
    inside = ~outside.any(axis=1)
    np.testing.assert_array_equal(b[inside], a[inside])
    assert np.all(b[~inside] == -np.inf)
    np.testing.assert_array_equal(both.log_likelihood_parts(x, obs).sum(1) == -np.inf, ~inside)


def test_joint_limits_bad_arguments():
    space = StateSpace.joint_space(ArticulatedModel(cardboard_hand()).joint_names)
    lo, hi = np.zeros(20), np.ones(20)
    with pytest.raises(ValueError, match="lower and upper"):
        JointLimits(space, lo[:5], hi)
    with pytest.raises(ValueError, match="lower <= upper"):
        JointLimits(space, hi, lo)
    with pytest.raises(ValueError, match="groups"):
        JointLimits(space, lo, hi, groups=[[0, 1], [1]])
    with pytest.raises(ValueError, match="states"):
        JointLimits(space, lo, hi).log_density(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="at least one"):
        PotentialSum([])
    mixed = PotentialSum([JointLimits(space, lo, hi), JointLimits(space, lo, hi, [[0], [1]])])
    with pytest.raises(ValueError, match="same groups"):
        mixed.log_density_parts(np.zeros((2, space.dim)))
