"""Edge / silhouette likelihoods on rendered frames of real test-subject motion."""

from types import SimpleNamespace

import numpy as np
import pytest

from hand.model.cardboard import cardboard_hand, named_pose
from hand.model.joints import joint_index
from hand.model.kinematics import ArticulatedModel
from hand.model.observation import ObservationPipeline
from hand.model.render import silhouette_area
from hand.model.synthetic import SyntheticRenderer
from hand.motion.fixtures import list_fixture_trajectories, load_fixture_trajectory
from hand.motion.natural_motion import NaturalMotionModel
from hand.testing import log_likelihood_reference
from hand.tracking.combined import CombinedLikelihood
from hand.tracking.edge import EdgeLikelihood, line_taps
from hand.tracking.occlusion import ProjectedStates
from hand.tracking.silhouette import SilhouetteLikelihood
from hand.tracking.state_space import StateSpace

POSE = np.array([160.0, 125.0])


@pytest.fixture(scope="module")
def setup():
    spec = cardboard_hand()
    model = ArticulatedModel(spec)
    space = StateSpace.joint_space(model.joint_names)
    rng = np.random.default_rng(0)
    renderer = SyntheticRenderer(spec, rng=rng)
    pipeline = ObservationPipeline()
    frames = []
    for name in list_fixture_trajectories():
        angles = load_fixture_trajectory(name).angles
        for t in (0, 150, 299):
            image = renderer.render(angles[t], POSE, rng).image
            frames.append((angles[t], pipeline.process(image)))
    edge = EdgeLikelihood(model, space)
    area = SilhouetteLikelihood(model, space, mode="area")
    overlap = SilhouetteLikelihood(model, space, mode="overlap")
    pixels = SilhouetteLikelihood(model, space)
    combined = CombinedLikelihood([(edge, 1.0), (pixels, 1.0)])
    paper_edge = EdgeLikelihood(model, space, form="paper", detection=0.2, clutter=0.1)
    return SimpleNamespace(
        model=model, space=space, frames=frames, edge=edge, area=area, overlap=overlap,
        pixels=pixels, combined=combined, paper_edge=paper_edge, renderer=renderer,
        pipeline=pipeline,
    )  # fmt: skip


def _perturbed(space, theta, rms, n, rng):
    d = rng.standard_normal((n, theta.size))
    d *= rms * np.sqrt(theta.size) / np.linalg.norm(d, axis=1, keepdims=True)
    x = np.repeat(space.from_render(theta[None], POSE[None]), n, axis=0)
    x[:, 2:] += d
    return x


def test_vectorised_equals_per_hypothesis_reference(setup):
    rng = np.random.default_rng(1)
    theta, obs = setup.frames[4]
    x = _perturbed(setup.space, theta, 15.0, 12, rng)
    x[:, :2] += rng.normal(0, 8, (12, 2))
    x[0, :2] = [-30.0, 400.0]  # entirely outside the image
    x[1, :2] = [15.0, 110.0]  # partly outside the image
    fingers = EdgeLikelihood(setup.model, setup.space, links=["index_distal", "palm"])
    fingers_paper = EdgeLikelihood(
        setup.model, setup.space, links=["index_distal", "palm"], form="paper"
    )
    liks = (setup.edge, setup.paper_edge, setup.area, setup.overlap, setup.pixels,
            setup.combined, fingers, fingers_paper)  # fmt: skip
    for lik in liks:
        fast = lik.log_likelihood(x, obs)
        ref = log_likelihood_reference(lik, x, obs)
        np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9)
    part, full = fingers.log_likelihood(x, obs), setup.edge.log_likelihood(x, obs)
    assert part[0] == full[0] == 0.0  # hypothesis 0 lies outside the image: no information
    assert np.all(part[1:] != full[1:])
    # in the paper's form every visible point adds log(1 + ...) >= 0
    part, full = fingers_paper.log_likelihood(x, obs), setup.paper_edge.log_likelihood(x, obs)
    assert part[0] == full[0] == 0.0 and np.all(part[1:] < full[1:])


def test_reference_agrees_on_flat_poses_with_collinear_patch_borders(setup):
    # open hand: parents and children share straight borders, depths tie (the degenerate
    # cases of the clipping)
    theta, obs = setup.frames[0]
    poses = np.stack([named_pose("open"), named_pose("spread"), named_pose("point")])
    x = setup.space.from_render(poses, np.tile(POSE, (3, 1)))
    for lik in (setup.edge, setup.area, setup.overlap, setup.pixels):
        np.testing.assert_allclose(
            lik.log_likelihood(x, obs), log_likelihood_reference(lik, x, obs), rtol=0, atol=1e-9
        )


def test_batch_scores_equal_single_scores(setup):
    rng = np.random.default_rng(2)
    theta, obs = setup.frames[1]
    x = _perturbed(setup.space, theta, 10.0, 9, rng)
    batch = setup.combined.log_likelihood(x, obs)
    single = np.array([setup.combined.log_likelihood(x[i : i + 1], obs)[0] for i in range(9)])
    np.testing.assert_allclose(batch, single, atol=1e-8)


def test_true_pose_beats_10_degree_perturbations(setup):
    rng = np.random.default_rng(3)
    wins = []
    for theta, obs in setup.frames:
        x0 = setup.space.from_render(theta[None], POSE[None])
        x = _perturbed(setup.space, theta, 10.0, 40, rng)
        wins.append(setup.combined.log_likelihood(x, obs) < setup.combined.log_likelihood(x0, obs))
    assert np.mean(wins) >= 0.95, np.mean(wins)


def test_score_falls_off_monotonically_with_perturbation_size(setup):
    rng = np.random.default_rng(4)
    sizes = [0.0, 2.5, 5.0, 10.0, 20.0, 40.0]
    means = np.zeros(len(sizes))
    for theta, obs in setup.frames[::2]:
        for i, rms in enumerate(sizes):
            means[i] += setup.combined.log_likelihood(
                _perturbed(setup.space, theta, rms, 30, rng), obs
            ).mean()
    assert np.all(np.diff(means) < 0), means


def _fist_occluded():
    theta = named_pose("fist")
    for f in ("index", "middle", "ring", "little"):
        theta[joint_index(f"{f}_dip")] = 90.0
    return theta


def test_occluded_finger_moving_does_not_change_the_score(setup):
    theta = _fist_occluded()
    frame = setup.renderer.render(theta, POSE, np.random.default_rng(5))
    obs = setup.pipeline.process(frame.image)
    col = 2 + joint_index("middle_dip")
    x = np.repeat(setup.space.from_render(theta[None], POSE[None]), 6, axis=0)
    x[:, col] = [90.0, 95.0, 100.0, 105.0, 110.0, 115.0]
    # the middle fingertip is entirely behind its middle phalanx in all these poses
    dense = SilhouetteLikelihood(setup.model, setup.space, grid=(20, 10))
    batch = setup.edge.project(x)
    quads = batch.projection.quads
    qx, qy, _ = dense.quadrature(quads)
    tip = setup.model.link_names.index("middle_distal")
    assert batch.occluded_points([(qx, qy, *dense.line_weights)])[0][:, tip].all()
    for lik in (setup.edge, setup.area, setup.overlap, setup.pixels, setup.combined):
        s = lik.log_likelihood(x, obs)
        np.testing.assert_allclose(s, s[0], rtol=0, atol=1e-9)
    # control: the same motion of a visible joint does change the score
    y = x.copy()
    y[:, col] = 90.0
    y[:, 2 + joint_index("index_mcp")] = [85.0, 80.0, 75.0, 70.0, 65.0, 60.0]
    assert np.ptp(setup.edge.log_likelihood(y, obs)) > 1.0


def test_occluded_points_contribute_nothing():
    model = ArticulatedModel(cardboard_hand())
    space = StateSpace.joint_space(model.joint_names)
    edge = EdgeLikelihood(model, space, clutter=0.1)  # fixed lambda: points score clearly > 0
    x = space.from_render(named_pose("fist")[None], POSE[None])
    batch = edge.project(x)
    # An edge map full of edges: away from the border every point of one orientation scores
    # the same positive value, so the score is a sum over the visible points only.
    obs = SimpleNamespace(edges=np.ones((240, 320), bool), silhouette=None, cache={})
    table = edge.offset + np.log1p(edge.gain(obs) * edge.response(obs))
    inner = table[:, 20:-20, 20:-20]
    assert np.ptp(inner, axis=(1, 2)).max() < 1e-12 and inner.min() > 0
    ex, ey, orient, ok = edge.sample_points(batch.projection.quads)
    assert ex.min() > 20 and ex.max() < 300 and ey.min() > 20 and ey.max() < 220
    visible = edge.visible_points(batch, (240, 320))[0]
    assert ok.all() and 0 < visible.sum() < visible.size  # some points are occluded
    per_point = np.broadcast_to(inner[:, 0, 0][orient][..., None], visible.shape)
    np.testing.assert_allclose(edge.log_likelihood(x, obs), per_point[visible].sum())


def test_edge_ratio_formula_by_hand(setup):
    # one point's log p_k from the Poisson-clutter likelihood ratio, written out by hand
    theta, obs = setup.frames[3]
    x = setup.space.from_render(theta[None], POSE[None])
    edge = EdgeLikelihood(setup.model, setup.space, detection=0.7, sigma_e=1.5, window=4.0)
    valid, o, py, px = edge.visible_points(edge.project(x), obs.edges.shape)
    lam = obs.edges.sum() / obs.edges.size  # clutter="auto": the edge-pixel fraction
    assert edge.clutter_density(obs) == pytest.approx(lam, rel=1e-12)
    total = 0.0
    for oo, yy, xx in zip(o[valid], py[valid], px[valid], strict=True):
        dx, dy, _ = line_taps(oo * np.pi / 16, 4.0, 1.5)
        qy, qx = yy + dy, xx + dx
        ok = (qy >= 0) & (qy < obs.edges.shape[0]) & (qx >= 0) & (qx < obs.edges.shape[1])
        z = (dx * np.cos(oo * np.pi / 16) + dy * np.sin(oo * np.pi / 16))[ok]
        hit = obs.edges[qy[ok], qx[ok]]
        density = np.exp(-(z[hit] ** 2) / (2 * 1.5**2)) / (np.sqrt(2 * np.pi) * 1.5)
        total += np.log((1 - 0.7) + 0.7 / lam * density.sum())
    assert edge.log_likelihood(x, obs)[0] == pytest.approx(total, rel=1e-10)
    # a fixed clutter density and the paper's form (no per-point constant)
    paper = EdgeLikelihood(setup.model, setup.space, form="paper", detection=0.2, clutter=0.1)
    resp = paper.response_at(obs, o, py, px, valid)
    expected = np.log1p(resp[valid] / (np.sqrt(2 * np.pi) * 2.0 * 0.8 * 0.1)).sum()
    assert paper.log_likelihood(x, obs)[0] == pytest.approx(expected, rel=1e-12)


def test_edge_ratio_does_not_reward_visible_points_in_clutter(setup):
    # random clutter: under the ratio form a visible point's expected log p_k is negative
    # (a likelihood ratio has mean 1 under clutter alone), in the paper's form positive
    rng = np.random.default_rng(11)
    obs = SimpleNamespace(edges=rng.random((240, 320)) < 0.08, silhouette=None, cache={})
    x = setup.space.from_render(named_pose("open")[None], POSE[None])
    for lik, sign in ((setup.edge, -1), (setup.paper_edge, 1)):
        valid = lik.visible_points(lik.project(x), (240, 320))[0]
        assert sign * lik.log_likelihood(x, obs)[0] / valid.sum() > 0.05


def test_pixels_mode_is_linear_in_the_symmetric_difference(setup):
    rng = np.random.default_rng(12)
    theta, obs = setup.frames[5]
    x = _perturbed(setup.space, theta, 8.0, 6, rng)
    cost = SilhouetteLikelihood(setup.model, setup.space, pixel_cost=0.2)
    area, inter = cost.areas(cost.project(x), obs)
    d = area + obs.silhouette.sum() - 2 * inter
    np.testing.assert_allclose(cost.log_likelihood(x, obs), -0.2 * d, rtol=1e-12)
    np.testing.assert_allclose(setup.pixels.log_likelihood(x, obs), -0.05 * d, rtol=1e-12)
    overlap = setup.overlap.log_likelihood(x, obs)
    np.testing.assert_allclose(overlap, -(d**2) / (2 * 500.0**2), rtol=1e-12)


def test_quadrature_area_matches_rasterised_area(setup):
    rng = np.random.default_rng(6)
    theta, obs = setup.frames[7]
    x = _perturbed(setup.space, theta, 20.0, 50, rng)
    area, _ = setup.area.areas(setup.area.project(x), obs)
    exact = silhouette_area(setup.model.project(*setup.space.to_render(x)))
    # a midpoint quadrature of the union: a few per cent, unbiased on average
    rel = (area - exact) / exact
    assert np.median(np.abs(rel)) < 0.05 and np.abs(rel).max() < 0.15
    assert abs(rel.mean()) < 0.02


def test_line_taps_cover_the_window_once():
    for angle in np.linspace(0, np.pi, 17)[:-1]:
        dx, dy, w = line_taps(angle, 6.0, 2.0)
        z = dx * np.cos(angle) + dy * np.sin(angle)
        assert np.all(np.abs(z) <= 6.0) and len(set(zip(dx, dy, strict=True))) == dx.size
        np.testing.assert_allclose(w, np.exp(-(z**2) / 8.0))
        assert (0, 0) in set(zip(dx.tolist(), dy.tolist(), strict=True))
    dx, dy, _ = line_taps(0.0, 3.0, 1.0)
    assert dx.tolist() == [-3, -2, -1, 0, 1, 2, 3] and not dy.any()


def test_response_is_memoised_per_observation_and_matches_its_definition(setup):
    theta, obs = setup.frames[0]
    r1 = setup.edge.response(obs)
    assert setup.edge.response(obs) is r1
    other = EdgeLikelihood(setup.model, setup.space, sigma_e=3.0)
    assert other.response(obs) is not r1
    # a few pixels by the definition: Gaussian-weighted edge pixels on the digital line
    rng = np.random.default_rng(8)
    h, w = obs.edges.shape
    for _ in range(30):
        o, y, x = rng.integers(16), rng.integers(h), rng.integers(w)
        dx, dy, wt = line_taps(o * np.pi / 16, setup.edge.window, setup.edge.sigma_e)
        qy, qx = y + dy, x + dx
        ok = (qy >= 0) & (qy < h) & (qx >= 0) & (qx < w)
        expected = (wt[ok] * obs.edges[qy[ok], qx[ok]]).sum()
        assert r1[o, y, x] == pytest.approx(expected, abs=1e-12)
    # the direct per-query path (used for few queries) agrees with the full array
    o, y, x = rng.integers(16, size=500), rng.integers(h, size=500), rng.integers(w, size=500)
    fresh = SimpleNamespace(edges=obs.edges, silhouette=obs.silhouette, cache={})
    direct = setup.edge.response_at(fresh, o, y, x)
    assert setup.edge._cache_key not in fresh.cache  # summed along the lines, no table built
    np.testing.assert_allclose(direct, r1[o, y, x], atol=1e-12)
    valid = rng.random(500) < 0.5
    np.testing.assert_array_equal(setup.edge.response_at(fresh, o, y, x, valid) == 0, ~valid
                                  | (direct == 0))  # fmt: skip


def test_same_likelihood_serves_the_configuration_space(setup):
    motion = NaturalMotionModel.default()
    conf = StateSpace.from_motion_model(motion)
    edge_c = EdgeLikelihood(setup.model, conf)
    theta, obs = setup.frames[2]
    rng = np.random.default_rng(7)
    xc = np.column_stack([np.tile(POSE, (5, 1)), rng.normal(0, 20, (5, conf.articulation_dim))])
    xj = setup.space.from_render(*conf.to_render(xc))
    np.testing.assert_allclose(
        edge_c.log_likelihood(xc, obs), setup.edge.log_likelihood(xj, obs), atol=1e-9
    )


def test_bad_input_is_rejected(setup):
    with pytest.raises(ValueError, match="joint_names"):
        EdgeLikelihood(setup.model, StateSpace.joint_space(("a", "b")))
    with pytest.raises(ValueError, match="global pose"):
        EdgeLikelihood(setup.model, StateSpace.joint_space(setup.model.joint_names, pose="none"))
    with pytest.raises(ValueError, match="sigma_e"):
        EdgeLikelihood(setup.model, setup.space, sigma_e=0.0)
    with pytest.raises(KeyError, match="unknown links"):
        EdgeLikelihood(setup.model, setup.space, links=["wrist"])
    with pytest.raises(ValueError, match="mode"):
        SilhouetteLikelihood(setup.model, setup.space, mode="iou")
    with pytest.raises(ValueError, match="pixel_cost"):
        SilhouetteLikelihood(setup.model, setup.space, pixel_cost=0.0)
    with pytest.raises(ValueError, match="clutter"):
        EdgeLikelihood(setup.model, setup.space, clutter="estimate")
    with pytest.raises(ValueError, match="detection"):
        EdgeLikelihood(setup.model, setup.space, detection=1.0)
    with pytest.raises(ValueError, match="form"):
        EdgeLikelihood(setup.model, setup.space, form="isard")
    with pytest.raises(TypeError, match="edges"):
        setup.edge.log_likelihood(np.zeros((1, 22)), object())
    with pytest.raises(ValueError, match="another model"):
        other = EdgeLikelihood(ArticulatedModel(cardboard_hand()), setup.space)
        CombinedLikelihood([(setup.edge, 1.0), (other, 1.0)])
    with pytest.raises(ValueError, match="states must be"):
        setup.edge.log_likelihood(np.zeros((1, 5)), setup.frames[0][1])


def test_occluding_pairs_follow_the_renderer_rule():
    model = ArticulatedModel(cardboard_hand())
    proj = model.project(named_pose("fist")[None], POSE)
    n, l, l2 = ProjectedStates(proj).occluding_pairs()
    d = proj.depth[0]
    assert np.all((d[l2] > d[l]) | ((d[l2] == d[l]) & (l2 > l)))
    assert not np.any(l == l2)


def test_compiled_kernels_equal_the_reference_on_a_particle_cloud(setup):
    # a tracker-like cloud (shared pixels, many overlapping pairs) in the configuration
    # space, with rotated / scaled poses; every term and a weighted combination
    motion = NaturalMotionModel.default()
    space = StateSpace.from_motion_model(motion, pose="similarity")
    theta, obs = setup.frames[2]
    centre = space.from_render(theta[None], np.array([[160.0, 125.0, 0.1, 1.05]]))[0]
    rng = np.random.default_rng(11)
    spread = np.concatenate([[5.0, 5.0, 0.1, 0.05], np.full(space.articulation_dim, 8.0)])
    x = centre + rng.standard_normal((60, centre.size)) * spread
    edge = EdgeLikelihood(setup.model, space)
    pixels = SilhouetteLikelihood(setup.model, space)
    liks = (edge, pixels, SilhouetteLikelihood(setup.model, space, mode="overlap"),
            EdgeLikelihood(setup.model, space, form="paper", links=["palm", "thumb_distal"]),
            CombinedLikelihood([(edge, 0.7), (pixels, 1.3)]))  # fmt: skip
    for lik in liks:
        fresh = SimpleNamespace(edges=obs.edges, silhouette=obs.silhouette, cache={})
        ref = log_likelihood_reference(lik, x, fresh)
        for _ in range(2):  # the second call reads the memoised log-response entries
            np.testing.assert_allclose(lik.log_likelihood(x, fresh), ref, rtol=0, atol=1e-9)


def test_log_likelihood_links_and_parts_sum_to_the_log_likelihood(setup):
    rng = np.random.default_rng(12)
    theta, obs = setup.frames[5]
    x = _perturbed(setup.space, theta, 8.0, 40, rng)
    x[:3, :2] += rng.normal(0, 40, (3, 2))  # some partly outside the image
    for lik in (setup.combined, CombinedLikelihood([(setup.edge, 0.5), (setup.overlap, 2.0)],
                                                   temperature=3.0)):  # fmt: skip
        full = lik.log_likelihood(x, obs)
        np.testing.assert_allclose(lik.log_likelihood_links(x, obs).sum(1), full, atol=1e-9)
        np.testing.assert_allclose(lik.log_likelihood_parts(x, obs).sum(1), full, atol=1e-9)
    batch = setup.pixels.project(x)
    area, inter = setup.pixels.link_areas(batch, obs)
    total_area, total_inter = setup.pixels.areas(batch, obs)
    np.testing.assert_allclose(area.sum(1), total_area, atol=1e-9)
    np.testing.assert_allclose(inter.sum(1), total_inter, atol=1e-9)


def test_log_response_scratch_follows_the_frame_and_pickles(setup):
    import pickle

    rng = np.random.default_rng(13)
    (theta_a, obs_a), (_, obs_b) = setup.frames[0], setup.frames[7]
    obs_a = SimpleNamespace(edges=obs_a.edges, silhouette=obs_a.silhouette, cache={})
    x = _perturbed(setup.space, theta_a, 10.0, 20, rng)
    first = setup.edge.log_likelihood(x, obs_a)
    other = setup.edge.log_likelihood(x, obs_b)  # another frame: the scratch is cleared
    again = setup.edge.log_likelihood(x, obs_a)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_allclose(other, log_likelihood_reference(setup.edge, x, obs_b), atol=1e-9)
    assert not any(isinstance(v, np.ndarray) and v.nbytes > 1e6 for v in obs_a.cache.values())
    copy = pickle.loads(pickle.dumps(setup.edge))
    np.testing.assert_array_equal(copy.log_likelihood(x, obs_a), first)
