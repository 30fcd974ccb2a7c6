"""The edge term's exclusion principle: one image edge explains one sample point."""

from types import SimpleNamespace

import numpy as np
import pytest

from hand.model.cardboard import cardboard_hand, named_pose
from hand.model.kinematics import ArticulatedModel
from hand.testing import edge_log_likelihood_reference, rendered_fixture_frame
from hand.tracking.edge import EdgeLikelihood
from hand.tracking.state_space import StateSpace

POSE = np.array([160.0, 125.0])


@pytest.fixture(scope="module")
def scene():
    model, space, obs, truth = rendered_fixture_frame("s6_harness_tied_t1", 150, POSE, seed=3)
    states = np.repeat(truth[None], 40, axis=0)
    rng = np.random.default_rng(4)
    states[1:, 2:] += rng.normal(0.0, 10.0, (39, space.dim - 2))
    return SimpleNamespace(model=model, space=space, obs=obs, states=states)


def _by_points(edge, states, obs):
    """The edge term summed in numpy over :meth:`visible_points` (an independent path)."""
    visible, o, py, px = edge.visible_points(edge.project(states), obs.edges.shape)
    resp = edge.response_at(obs, o, py, px, visible)
    values = np.where(visible, edge.offset + np.log1p(edge.gain(obs) * resp), 0.0)
    return values.reshape(len(states), -1).sum(axis=1), visible


@pytest.mark.parametrize("cell", [1, 2, 3])
def test_kernel_matches_first_claim_rule_in_numpy(scene, cell):
    edge = EdgeLikelihood(scene.model, scene.space, exclusion=cell)
    expected, visible = _by_points(edge, scene.states, scene.obs)
    ll = edge.log_likelihood(scene.states, scene.obs)
    np.testing.assert_allclose(ll, expected, atol=1e-9)
    # the plain-loop reference (its own occlusion by clipping, its own line search)
    reference = edge_log_likelihood_reference(edge, scene.states[:6], scene.obs)
    np.testing.assert_allclose(ll[:6], reference, atol=1e-9)
    # no two kept points of one hypothesis share an orientation and a cell
    _, o, py, px = edge.visible_points(edge.project(scene.states), scene.obs.edges.shape)
    for n in range(len(scene.states)):
        keys = np.stack([o[n], py[n] // cell, px[n] // cell])[:, visible[n]]
        assert np.unique(keys, axis=1).shape[1] == keys.shape[1]


def test_off_by_default_and_larger_cells_keep_fewer_points(scene):
    plain = EdgeLikelihood(scene.model, scene.space)
    off = EdgeLikelihood(scene.model, scene.space, exclusion=0)
    ll = plain.log_likelihood(scene.states, scene.obs)
    np.testing.assert_array_equal(off.log_likelihood(scene.states, scene.obs), ll)
    counts = []
    for cell in (0, 1, 2, 4):
        edge = EdgeLikelihood(scene.model, scene.space, exclusion=cell)
        counts.append(_by_points(edge, scene.states, scene.obs)[1].sum())
    assert counts[0] > counts[1] > counts[2] > counts[3] > 0


def test_a_hypothesis_scores_the_same_alone_in_any_batch_and_on_repeated_calls(scene):
    edge = EdgeLikelihood(scene.model, scene.space, exclusion=2)
    ll = edge.log_likelihood(scene.states, scene.obs)
    again = edge.log_likelihood(scene.states, scene.obs)  # the claim stamps have moved on
    np.testing.assert_array_equal(again, ll)
    order = np.random.default_rng(5).permutation(len(scene.states))
    np.testing.assert_array_equal(edge.log_likelihood(scene.states[order], scene.obs), ll[order])
    for n in (0, 7):
        assert edge.log_likelihood(scene.states[n : n + 1], scene.obs)[0] == ll[n]


def test_crowded_points_of_a_short_lateral_count_once_per_pixel():
    # a fist seen along the palm normal: the flexed phalanges are short, so several of a
    # lateral's eight sample points share one pixel; with cells of one pixel each pixel and
    # orientation counts once, and on an edge map full of edges every kept point of one
    # orientation scores alike
    model = ArticulatedModel(cardboard_hand())
    space = StateSpace.joint_space(model.joint_names)
    x = space.from_render(named_pose("fist")[None], POSE[None])
    obs = SimpleNamespace(edges=np.ones((240, 320), bool), silhouette=None, cache={})
    plain = EdgeLikelihood(model, space, clutter=0.1)
    excl = EdgeLikelihood(model, space, clutter=0.1, exclusion=1)
    vis_plain = plain.visible_points(plain.project(x), (240, 320))[0]
    vis_excl, o, py, px = excl.visible_points(excl.project(x), (240, 320))
    distinct = np.unique(np.stack([o[vis_plain], py[vis_plain], px[vis_plain]]), axis=1)
    assert vis_excl.sum() == distinct.shape[1] < vis_plain.sum()
    per_orient = (excl.offset + np.log1p(excl.gain(obs) * excl.response(obs)))[:, 120, 160]
    expected = per_orient[o[vis_excl]].sum()
    assert excl.log_likelihood(x, obs)[0] == pytest.approx(expected, rel=1e-9)
    assert plain.log_likelihood(x, obs)[0] == pytest.approx(per_orient[o[vis_plain]].sum())


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2", float("nan")])
def test_bad_exclusion_is_refused_by_name(bad):
    model = ArticulatedModel(cardboard_hand())
    space = StateSpace.joint_space(model.joint_names)
    with pytest.raises(ValueError, match="exclusion"):
        EdgeLikelihood(model, space, exclusion=bad)
