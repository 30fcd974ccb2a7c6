"""Segment geometry and the manifold graph (hand.motion.manifolds) and basis finding
(hand.motion.bases)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hand.model.joints import FINGERS, JOINT_NAMES
from hand.motion import manifolds
from hand.motion.bases import finger_scores, finger_state_bases, kmeans_bases, make_bases

finite = st.floats(-50, 50, allow_nan=False, allow_infinity=False)


def _brute(x: np.ndarray, bi: np.ndarray, bj: np.ndarray, n: int = 200001):
    s = np.linspace(0.0, 1.0, n)
    pts = s[:, None] * bi + (1.0 - s[:, None]) * bj
    d = np.linalg.norm(pts - x, axis=1)
    k = int(np.argmin(d))
    return s[k], d[k]


@settings(max_examples=40, deadline=None)
@given(arrays(float, (3, 4), elements=finite))
def test_projection_equals_brute_force_minimiser(pts):
    x, bi, bj = pts
    if np.linalg.norm(bj - bi) < 1e-3:
        return
    s, d2 = manifolds.project_onto_segments(x[None], np.stack([bi, bj]), np.array([[0, 1]]))
    s_bf, d_bf = _brute(x, bi, bj)
    assert np.sqrt(d2[0, 0]) == pytest.approx(d_bf, abs=1e-3 + 1e-6 * d_bf)
    # the closed form is never worse, up to the rounding of its dot-product expansion
    scale = 1.0 + x @ x + bi @ bi + bj @ bj
    assert d2[0, 0] <= d_bf**2 + 1e-12 * scale
    # s is unique unless the distance is flat along the segment
    assert s[0, 0] == pytest.approx(s_bf, abs=2e-3 * (1 + 100 / np.linalg.norm(bj - bi)))


def test_projection_uses_squared_norm():
    # the paper's formula (divide by the norm) would give t = 1 here instead of 0.25
    b = np.array([[0.0, 0.0], [4.0, 0.0]])
    s, d2 = manifolds.project_onto_segments(np.array([[1.0, 2.0]]), b, np.array([[0, 1]]))
    assert s[0, 0] == pytest.approx(0.75) and d2[0, 0] == pytest.approx(4.0)
    # beyond the ends: clipped, s = 1 at b_i and s = 0 at b_j
    s, _ = manifolds.project_onto_segments(
        np.array([[-3.0, 0.0], [9.0, 1.0]]), b, np.array([[0, 1]])
    )
    np.testing.assert_array_equal(s[:, 0], [1.0, 0.0])


def test_degenerate_edge_is_distance_to_the_point():
    b = np.array([[1.0, 1.0], [1.0, 1.0], [5.0, 5.0]])
    s, d2 = manifolds.project_onto_segments(np.array([[4.0, 5.0]]), b, np.array([[0, 1]]))
    assert s[0, 0] == 1.0 and d2[0, 0] == pytest.approx(25.0)


def test_nearest_manifold_matches_loop_and_is_block_invariant():
    rng = np.random.default_rng(0)
    bases = rng.normal(size=(9, 5)) * 10
    edges = manifolds.graph_edges(nx.gnm_random_graph(9, 20, seed=1))
    x = rng.normal(size=(301, 5)) * 10
    i, j, s, d = manifolds.nearest_manifold(x, bases, edges)
    best = np.full(x.shape[0], np.inf)
    for a, b in edges:
        dd = bases[b] - bases[a]
        t = np.clip((x - bases[a]) @ dd / (dd @ dd), 0, 1)
        best = np.minimum(best, np.linalg.norm(x - bases[a] - t[:, None] * dd, axis=1))
    np.testing.assert_allclose(d, best, rtol=1e-10, atol=1e-9)
    pts = manifolds.segment_points(bases, i, j, s)
    np.testing.assert_allclose(np.linalg.norm(x - pts, axis=1), d)
    assert np.all((s >= 0) & (s <= 1))
    for blk in (1, 7, 1000):
        out = manifolds.nearest_manifold(x, bases, edges, block_size=blk)
        # ties (a point nearest to a basis shared by two edges) may pick either edge: compare
        # the nearest points, which agree
        np.testing.assert_allclose(manifolds.segment_points(bases, *out[:3]), pts, atol=1e-9)
        np.testing.assert_allclose(out[3], d, rtol=1e-12)
    np.testing.assert_allclose(manifolds.distance_to_manifolds(x, bases, edges), d)


def test_nearest_basis_and_input_errors():
    b = np.array([[0.0, 0.0], [10.0, 0.0]])
    idx, dist = manifolds.nearest_basis(np.array([[1.0, 1.0], [8.0, 0.0]]), b)
    np.testing.assert_array_equal(idx, [0, 1])
    np.testing.assert_allclose(dist, [np.sqrt(2), 2.0])
    with pytest.raises(ValueError, match="2 columns"):
        manifolds.nearest_basis(np.zeros((3, 3)), b)
    with pytest.raises(ValueError, match="outside"):
        manifolds.nearest_manifold(np.zeros((1, 2)), b, np.array([[0, 2]]))
    with pytest.raises(TypeError, match="integers"):
        manifolds.nearest_manifold(np.zeros((1, 2)), b, np.array([[0.0, 1.0]]))


def test_transition_counts_and_learned_graph_connected():
    bases = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [100.0, 0.0], [110.0, 0.0]])
    # a trajectory sweeping 0 -> 2 and back, and one between 3 and 4; no 2-3 transition
    traj1 = np.stack([np.r_[np.linspace(0, 20, 21), np.linspace(20, 0, 21)], np.zeros(42)], 1)
    traj2 = np.stack([np.linspace(100, 110, 11), np.zeros(11)], 1)
    counts = manifolds.transition_counts(
        [manifolds.nearest_basis(t, bases)[0] for t in (traj1, traj2)], 5
    )
    assert counts[0, 1] == counts[1, 0] == 2 and counts[1, 2] == 2 and counts[3, 4] == 1
    assert counts[0, 2] == 0 and counts[2, 3] == 0
    g = manifolds.learned_graph(bases, [traj1, traj2])
    assert nx.is_connected(g) and set(g.nodes) == set(range(5))
    assert g.edges[0, 1]["count"] == 2 and not g.edges[0, 1]["mst"]
    # the shortest link between the two components is added: 2-3
    assert g.has_edge(2, 3) and g.edges[2, 3]["mst"] and g.edges[2, 3]["count"] == 0
    assert g.number_of_edges() == 4
    np.testing.assert_array_equal(manifolds.graph_edges(g), [[0, 1], [1, 2], [2, 3], [3, 4]])
    assert manifolds.complete_graph(5).number_of_edges() == 10


# ---------------------------------------------------------------- bases
def test_kmeans_bases_deterministic_and_recover_clusters():
    rng = np.random.default_rng(0)
    centres = np.array([[0.0, 0.0], [50.0, 0.0], [0.0, 50.0]])
    sizes = [300, 200, 100]
    x = np.concatenate([c + rng.normal(size=(n, 2)) for c, n in zip(centres, sizes, strict=True)])
    a = kmeans_bases(x, 3, np.random.default_rng(5))
    b = kmeans_bases(x, 3, np.random.default_rng(5))
    np.testing.assert_array_equal(a.bases, b.bases)
    np.testing.assert_array_equal(a.counts, sizes)  # ordered by size
    np.testing.assert_allclose(a.bases, centres, atol=0.3)
    with pytest.raises(ValueError, match="n_bases"):
        kmeans_bases(x, 1, rng)


def _theta_for_states(states: np.ndarray) -> np.ndarray:
    """Joint angles where each finger is at its extended (0) or flexed (1) extreme."""
    theta = np.zeros((states.shape[0], 20))
    for f, finger in enumerate(FINGERS):
        joints = [n for n in JOINT_NAMES if n.startswith(finger) and not n.endswith("abd")]
        for n in joints:
            theta[:, JOINT_NAMES.index(n)] = 80.0 * states[:, f]
    return theta


def test_finger_state_bases_pick_most_visited_states():
    rng = np.random.default_rng(1)
    wanted = np.array([[0, 0, 0, 0, 0], [1, 1, 1, 1, 1], [0, 1, 1, 1, 1], [0, 1, 0, 0, 0]])
    visits = [50, 30, 20, 10]
    states = np.repeat(wanted, visits, axis=0)
    theta = _theta_for_states(states) + rng.normal(0, 2, size=(states.shape[0], 20))
    x = theta[:, :3] * 0.5  # any configuration map; the bases are its per-state means
    bs = finger_state_bases(theta, x, 3)
    np.testing.assert_array_equal(bs.states, wanted[:3])
    np.testing.assert_array_equal(bs.counts, visits[:3])
    np.testing.assert_allclose(bs.bases[1], x[50:80].mean(0))
    assert finger_scores(theta).shape == (110, 5)
    with pytest.raises(ValueError, match="visit only 4"):
        finger_state_bases(theta, x, 5)
    with pytest.raises(ValueError, match="method"):
        make_bases("random", theta, x, 3, rng)
