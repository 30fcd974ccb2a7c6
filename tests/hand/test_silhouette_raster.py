"""The silhouette term on the image's pixels (``rasterise=True``): exact union, no double count."""

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hand.model.cardboard import cardboard_hand, named_pose
from hand.model.kinematics import ArticulatedModel
from hand.model.render import (
    link_overlap,
    render_labels,
    render_silhouettes,
    silhouette_overlap,
)
from hand.tracking.combined import CombinedLikelihood
from hand.tracking.edge import EdgeLikelihood
from hand.tracking.silhouette import SilhouetteLikelihood
from hand.tracking.state_space import StateSpace

SHAPE = (240, 320)
MODEL = ArticulatedModel(cardboard_hand())
SPACE = StateSpace.joint_space(MODEL.joint_names)


def _poses(seed, n, spread):
    rng = np.random.default_rng(seed)
    theta = named_pose("open")[None] + rng.normal(0.0, spread, (n, len(MODEL.joint_names)))
    pose = np.c_[rng.uniform(-40, 360, n), rng.uniform(-40, 280, n)]  # some partly outside
    return theta, pose


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), spread=st.sampled_from([3.0, 30.0, 90.0]))
def test_union_and_its_overlap_equal_the_rendered_silhouettes(seed, spread):
    theta, pose = _poses(seed, 12, spread)
    proj = MODEL.project(theta, pose)
    image = np.random.default_rng(seed + 1).random(SHAPE)
    area, overlap = silhouette_overlap(proj, image)
    sil = render_silhouettes(proj, SHAPE)
    np.testing.assert_array_equal(area, sil.sum(axis=(1, 2)))
    np.testing.assert_allclose(overlap, (sil * image).sum(axis=(1, 2)), rtol=1e-12, atol=1e-9)
    # per link: the pixels each link owns in the rendered labels; the rows sum to the union
    link_area, link_over = link_overlap(proj, image)
    labels = render_labels(proj, SHAPE)
    for link in (0, 3, len(MODEL.link_names) - 1):
        np.testing.assert_array_equal(link_area[:, link], (labels == link).sum(axis=(1, 2)))
        np.testing.assert_allclose(
            link_over[:, link], ((labels == link) * image).sum(axis=(1, 2)), atol=1e-9
        )
    np.testing.assert_array_equal(link_area.sum(axis=1), area)
    np.testing.assert_allclose(link_over.sum(axis=1), overlap, atol=1e-9)


def _observation(theta, pose):
    sil = render_silhouettes(MODEL.project(theta[None], pose[None]), SHAPE)[0]
    return SimpleNamespace(silhouette=sil, edges=np.zeros(SHAPE, bool), cache={})


def _folded(mcp, pip, dip):
    theta = named_pose("open").copy()
    for f in ("index", "middle", "ring", "little"):
        for joint, angle in (("mcp", mcp), ("pip", pip), ("dip", dip)):
            theta[MODEL.joint_names.index(f"{f}_{joint}")] = angle
    return theta


@pytest.mark.parametrize("name", ["fist", "folded", "curled"])
def test_the_rendered_pose_scores_zero_on_the_pixels_but_not_by_quadrature(name):
    # fingers folded over the palm: the quadrature resolves overlaps only at its grid
    # points, so the score of the very pose that made the silhouette errs by nats
    theta = {"fist": named_pose("fist"), "folded": _folded(60, 100, 70),
             "curled": _folded(30, 100, 60)}[name]  # fmt: skip
    pose = np.array([160.0, 130.0])
    obs = _observation(theta, pose)
    x = SPACE.from_render(theta[None], pose[None])
    exact = SilhouetteLikelihood(MODEL, SPACE, blur=0.0, rasterise=True)
    quad = SilhouetteLikelihood(MODEL, SPACE, blur=0.0)
    area, overlap = exact.areas(exact.project(x), obs)
    assert area[0] == overlap[0] == obs.silhouette.sum()
    assert exact.log_likelihood(x, obs)[0] == 0.0
    assert abs(quad.log_likelihood(x, obs)[0]) > 4.0
    if name == "fist":  # counted twice, even inside the silhouette: more than all of it
        q_area, q_overlap = quad.areas(quad.project(x), obs)
        assert q_overlap[0] > 1.01 * obs.silhouette.sum()
        assert quad.log_likelihood(x, obs)[0] > 0.0  # impossible for -c * D, D >= 0


def test_rasterised_term_in_the_combined_likelihood_and_its_parts():
    theta, pose = _poses(3, 20, 10.0)
    pose = np.c_[np.full(20, 160.0), np.full(20, 125.0)] + pose * 0.05
    obs = _observation(named_pose("open"), np.array([160.0, 125.0]))
    x = SPACE.from_render(theta, pose)
    sil = SilhouetteLikelihood(MODEL, SPACE, rasterise=True)
    comb = CombinedLikelihood([(EdgeLikelihood(MODEL, SPACE), 1.0), (sil, 2.0)], temperature=3.0)
    full = comb.log_likelihood(x, obs)
    np.testing.assert_allclose(comb.log_likelihood_links(x, obs).sum(axis=1), full, atol=1e-9)
    np.testing.assert_allclose(comb.log_likelihood_parts(x, obs).sum(axis=1), full, atol=1e-9)
    # the pixel mode's definition, on the blurred silhouette
    area, overlap = sil.areas(sil.project(x), obs)
    d = area + obs.silhouette.sum() - 2.0 * overlap
    np.testing.assert_allclose(sil.log_likelihood(x, obs), -0.05 * d, rtol=1e-12)


def test_rasterise_must_be_a_bool():
    with pytest.raises(TypeError, match="rasterise"):
        SilhouetteLikelihood(MODEL, SPACE, rasterise="yes")
