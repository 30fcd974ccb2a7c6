"""Rasterisation: occlusion, pixel rule, agreement with the per-pose reference, areas."""

import numpy as np
import pytest

from hand.model.cardboard import cardboard_hand, named_pose
from hand.model.joints import joint_index
from hand.model.kinematics import ArticulatedModel, Projection
from hand.model.render import (
    label_dtype,
    render_labels,
    render_silhouettes,
    silhouette_area,
)
from hand.model.spec import load_spec
from hand.testing import render_labels_reference


def quads_projection(quads, depth):
    quads = np.asarray(quads, dtype=float)
    n, L = quads.shape[:2]
    return Projection(
        quads=quads,
        front=np.ones((n, L), bool),
        depth=np.asarray(depth, float),
        base=quads[:, :, :2].mean(2),
        tip=quads[:, :, 2:].mean(2),
        facing=np.ones((n, L)),
        link_names=tuple(f"l{i}" for i in range(L)),
    )


def box(x0, y0, x1, y1):
    return [[x0, y1], [x1, y1], [x1, y0], [x0, y0]]


def test_pixel_rule_and_nearer_patch_wins():
    # pixel centres at integers; [9.5, 19.5) covers columns 10..19
    proj = quads_projection([[box(9.5, 4.5, 19.5, 14.5), box(14.5, 9.5, 29.5, 19.5)]],
                            [[0.0, 1.0]])  # fmt: skip
    lab = render_labels(proj, (30, 40))[0]
    assert lab.dtype == np.int8 and lab[0, 0] == -1
    assert (lab == 0).sum() == 100 - 25 and (lab == 1).sum() == 150
    proj2 = quads_projection(proj.quads, [[2.0, 1.0]])  # now link 0 is nearer
    lab2 = render_labels(proj2, (30, 40))[0]
    assert (lab2 == 0).sum() == 100 and (lab2 == 1).sum() == 125
    proj3 = quads_projection(proj.quads, [[1.0, 1.0]])  # tie: the later link wins
    assert np.array_equal(render_labels(proj3, (30, 40))[0], lab)


def test_degenerate_and_offscreen_quads():
    line = [[5, 5], [5, 5], [5, 20], [5, 20]]  # zero area: a link seen end-on
    off = box(-50, -50, -10, -10)
    part = box(-10.5, -10.5, 4.5, 4.5)  # partly outside: clipped to 5 x 5 pixels
    proj = quads_projection([[line, off, part]], [[0, 0, 0]])
    lab = render_labels(proj, (30, 40))[0]
    assert (lab == 0).sum() == 0 and (lab == 1).sum() == 0 and (lab == 2).sum() == 25


def test_vectorised_renderer_agrees_with_per_pose_reference():
    model = ArticulatedModel(cardboard_hand())
    rng = np.random.default_rng(7)
    n = 12
    q = rng.uniform(model.lower, model.upper, (n, 20))
    pose = np.column_stack([rng.uniform(100, 220, n), rng.uniform(80, 160, n),
                            rng.uniform(-1, 1, n), rng.uniform(0.7, 1.3, n)])  # fmt: skip
    proj = model.project(q, pose)
    ours, ref = render_labels(proj), render_labels_reference(proj)
    covered = (ref >= 0).sum()
    assert covered > n * 3000
    assert (ours != ref).sum() <= 1e-3 * covered  # border pixels may differ, nothing else
    assert np.array_equal(render_silhouettes(proj), ours >= 0)
    assert np.array_equal(silhouette_area(proj), (ours >= 0).sum(axis=(1, 2)))


def test_finger_flexed_over_the_palm_occludes_it():
    model = ArticulatedModel(cardboard_hand())
    q = np.zeros((2, 20))
    q[1, [joint_index("index_mcp"), joint_index("index_pip")]] = [80, 100]
    lab = render_labels(model.project(q, [160, 120]))
    palm = model.link_names.index("palm")
    index_links = [model.link_names.index(f"index_{s}") for s in ("proximal", "middle", "distal")]
    was_palm = lab[0] == palm
    now_index = np.isin(lab[1], index_links)
    assert (was_palm & now_index).sum() > 150  # the folded finger covers palm pixels
    assert not np.isin(lab[0][was_palm], index_links).any()
    # the flexed finger is foreshortened: far fewer finger pixels above the palm
    assert now_index.sum() < 0.7 * np.isin(lab[0], index_links).sum()


def test_fist_is_smaller_than_open_hand_and_figure_renders():
    model = ArticulatedModel(cardboard_hand())
    area = silhouette_area(model.project(np.stack([named_pose("open"), named_pose("fist")]),
                                         [160, 120]))  # fmt: skip
    assert area[1] < 0.75 * area[0]
    fig = ArticulatedModel(load_spec("figure2d"))
    lab = render_labels(fig.project(np.zeros(fig.n_joints), [160, 120]))[0]
    assert set(np.unique(lab)) == set(range(-1, fig.n_links))  # every link visible
    rows = np.flatnonzero((lab >= 0).any(axis=1))
    assert rows.min() > 0 and rows.max() < 239  # the whole figure fits the frame


def test_label_dtype_and_bad_arguments():
    assert label_dtype(16) == np.int8 and label_dtype(300) == np.int16
    proj = quads_projection([[box(0, 0, 5, 5)]], [[0]])
    with pytest.raises(ValueError, match="image_shape"):
        render_labels(proj, (0, 10))
    with pytest.raises(TypeError, match="Projection"):
        render_labels(np.zeros((1, 1, 4, 2)))
