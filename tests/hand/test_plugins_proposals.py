"""The manifold proposal's density is the density of what it samples; random search too."""

import networkx as nx
import numpy as np
import pytest
from scipy.stats import multivariate_normal

import smc.weighting
from hand.motion.manifolds import nearest_manifold
from hand.tracking.proposals import ManifoldProposal, RandomSearchProposal
from hand.tracking.state_space import StateSpace

BASES = np.array([[0.0, 0.0], [2.0, 0.0], [0.5, 1.5]])
EDGES = [(0, 1), (1, 2), (2, 0)]
A = np.array([[0.95, 0.1], [-0.05, 1.02]])
S1 = np.array([[0.03, 0.01], [0.01, 0.05]])
SPACE = StateSpace.joint_space(("x", "y"), pose="none")


def _proposal(eps=0.1, **kw):
    return ManifoldProposal(
        SPACE, BASES, EDGES, sigma=0.15, cov=S1, A=A, defensive_fraction=eps, **kw
    )


# Parents: interior of an edge, at a basis (within tolerance), past a segment end, off-graph.
PARENTS = np.array([[1.0, 0.1], [1.99, 0.03], [-0.3, -0.2], [1.3, 1.0], [0.6, 0.5]])


def test_nearest_manifold_projection_and_locate_edge():
    i, j, s, d = nearest_manifold(PARENTS, BASES, np.array(EDGES))
    assert (i[0], j[0]) == EDGES[0] and s[0] == pytest.approx(0.5) and d[0] == pytest.approx(0.1)
    # the proposal's edge row is the nearest manifold's (i, j)
    e, s_loc, _ = _proposal().locate(PARENTS)
    assert [EDGES[k] for k in e] == list(zip(i.tolist(), j.tolist(), strict=True))
    np.testing.assert_array_equal(s_loc, s)
    assert s[2] in (0.0, 1.0)  # clipped: beyond b_0 (a tie between its two edges)
    # brute force over a fine parametrisation of every segment
    tt = np.linspace(0, 1, 20001)
    for n, x in enumerate(PARENTS):
        best = min(
            np.min(np.linalg.norm(BASES[i] + tt[:, None] * (BASES[j] - BASES[i]) - x, axis=1))
            for i, j in EDGES
        )
        assert d[n] == pytest.approx(best, abs=1e-6)


def test_locate_switches_at_bases():
    q = _proposal()
    _, _, at = q.locate(PARENTS)
    assert at.tolist() == [-1, 1, 0, -1, -1]


@pytest.mark.parametrize("anchor", ["manifold", "parent"])
def test_pairwise_matches_explicit_mixture_and_paired(anchor):
    q = _proposal(anchor=anchor)
    rng = np.random.default_rng(0)
    new = q.propose(PARENTS, None, rng, None)
    pair = q.log_density(new, PARENTS, None, None)
    np.testing.assert_allclose(np.diag(pair), q.log_density_paired(new, PARENTS, None, None))
    e, s, at = q.locate(PARENTS)

    def comp(mean_point, d, x):
        c = S1 + 0.15**2 * np.outer(A @ d, A @ d)
        return multivariate_normal(A @ mean_point, c).logpdf(x)

    for n in range(len(PARENTS)):
        # the paper's walk starts on the manifold; anchor="parent" at the parent itself
        if at[n] < 0:
            i, j = EDGES[e[n]]
            start = s[n] * BASES[i] + (1 - s[n]) * BASES[j]
            start = PARENTS[n] if anchor == "parent" else start
            man = comp(start, BASES[i] - BASES[j], new)
        else:
            b = at[n]
            start = PARENTS[n] if anchor == "parent" else BASES[b]
            nb = [j if i == b else i for i, j in EDGES if b in (i, j)]
            man = np.log(
                np.mean([np.exp(comp(start, BASES[b] - BASES[m], new)) for m in nb], axis=0)
            )
        dfn = multivariate_normal(PARENTS[n], S1).logpdf(new)
        ref = np.logaddexp(np.log(0.9) + man, np.log(0.1) + dfn)
        np.testing.assert_allclose(pair[:, n], ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    ("parent", "anchor"),
    [(0, "manifold"), (1, "manifold"), (2, "manifold"), (3, "parent"), (1, "parent")],
)
def test_histogram_matches_density(parent, anchor):
    q = _proposal(eps=0.2, anchor=anchor)
    n = 200_000
    par = np.repeat(PARENTS[parent : parent + 1], n, axis=0)
    kids = q.propose(par, None, np.random.default_rng(10 + parent), None)
    lo, hi = kids.min(0) - 0.5, kids.max(0) + 0.5
    nb = 40
    ex, ey = np.linspace(lo[0], hi[0], nb + 1), np.linspace(lo[1], hi[1], nb + 1)
    counts, _, _ = np.histogram2d(kids[:, 0], kids[:, 1], bins=[ex, ey])
    sub = 5  # sub-grid midpoint rule inside every bin
    fx = ex[0] + (np.arange(nb * sub) + 0.5) * (ex[1] - ex[0]) / sub
    fy = ey[0] + (np.arange(nb * sub) + 0.5) * (ey[1] - ey[0]) / sub
    gx, gy = np.meshgrid(fx, fy, indexing="ij")
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    dens = np.exp(q.log_density(pts, PARENTS[parent : parent + 1], None, None)[:, 0])
    cell = (ex[1] - ex[0]) * (ey[1] - ey[0]) / sub**2
    prob = dens.reshape(nb, sub, nb, sub).sum(axis=(1, 3)) * cell
    assert prob.sum() == pytest.approx(1.0, abs=2e-3)  # it integrates to one
    expected = prob * n
    ok = expected > 20
    chi2 = ((counts[ok] - expected[ok]) ** 2 / expected[ok]).sum()
    df = ok.sum()
    assert chi2 < df + 5 * np.sqrt(2 * df), (chi2, df)
    # The paper's joint density of (s', X') evaluated at X' is not this density: a wrong
    # density must fail the same check (guards the test itself).
    wrong = np.exp(q.log_density(pts, PARENTS[parent : parent + 1], None, None)[:, 0] * 1.05)
    wprob = wrong.reshape(nb, sub, nb, sub).sum(axis=(1, 3)) * cell
    wexp = wprob / wprob.sum() * n
    wchi2 = ((counts[ok] - wexp[ok]) ** 2 / wexp[ok]).sum()
    assert wchi2 > df + 5 * np.sqrt(2 * df)


def test_importance_identity_with_the_marginal_mixture():
    """E_g[f/g h] = E_f[h] with g the mixture the children were drawn from (pairwise)."""
    q = _proposal(eps=0.1)
    reps = 40_000
    par = np.repeat(PARENTS, reps, axis=0)
    kids = q.propose(par, None, np.random.default_rng(7), None)
    log_g = np.log(np.exp(q.log_density(kids, PARENTS, None, None)).mean(axis=1))
    f = multivariate_normal([1.0, 0.4], [[0.15, 0.03], [0.03, 0.1]])
    w = np.exp(f.logpdf(kids) - log_g)
    hs = {
        "one": (np.ones(len(kids)), 1.0),
        "x": (kids[:, 0], 1.0),
        "y": (kids[:, 1], 0.4),
        "xy": (kids[:, 0] * kids[:, 1], 0.03 + 0.4),
        "x2": (kids[:, 0] ** 2, 0.15 + 1.0),
    }
    for name, (h, truth) in hs.items():
        vals = w * h
        se = vals.std() / np.sqrt(len(vals))
        assert abs(vals.mean() - truth) < 4 * se + 1e-3, name


def test_pose_part_and_determinism():
    sp = StateSpace.joint_space(("x", "y"), pose="translation")
    pose_cov = np.diag([4.0, 9.0])
    q = ManifoldProposal(sp, BASES, EDGES, 0.15, S1, A=A, pose_cov=pose_cov)
    q0 = _proposal(eps=0.05)
    par = np.column_stack([np.array([[100.0, 50.0]] * 5), PARENTS])
    a = q.propose(par, None, np.random.default_rng(3), None)
    b = q.propose(par, None, np.random.default_rng(3), None)
    np.testing.assert_array_equal(a, b)
    pair = q.log_density(a, par, None, None)
    ref = q0.log_density(a[:, 2:], PARENTS, None, None)
    for n in range(5):
        ref[:, n] += multivariate_normal(par[n, :2], pose_cov).logpdf(a[:, :2])
    np.testing.assert_allclose(pair, ref, rtol=1e-10)


def test_blocked_pairwise_equals_unblocked(monkeypatch):
    q = _proposal()
    kids = q.propose(np.repeat(PARENTS, 30, axis=0), None, np.random.default_rng(1), None)
    full = q.log_density(kids, PARENTS, None, None)
    monkeypatch.setattr(smc.weighting, "MAX_BLOCK_ENTRIES", 17)
    np.testing.assert_array_equal(q.log_density(kids, PARENTS, None, None), full)
    # the per-parent memo follows the parents' values, not the array object
    moved = PARENTS.copy()
    moved[0] += 0.3
    np.testing.assert_array_equal(
        q.log_density(kids, moved, None, None), _proposal().log_density(kids, moved, None, None)
    )
    np.testing.assert_array_equal(q.log_density(kids, PARENTS.copy(), None, None), full)


def test_from_model_uses_graph_edges_and_joint_mapping():
    class TinyModel:  # the NaturalMotionModel attributes from_model reads
        bases = BASES
        graph = nx.Graph([(0, 1), (1, 2)])

        @staticmethod
        def to_joint_angles(x):
            return np.column_stack([x, x[:, :1] * 2.0])

    basis = np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 0.0]])
    conf = StateSpace.configuration_space(("a", "b", "c"), np.zeros(3), basis, pose="none")
    q = ManifoldProposal.from_model(TinyModel(), conf, 0.1, S1)
    assert q.edges.tolist() == [[0, 1], [1, 2]]
    np.testing.assert_array_equal(q.bases, BASES)
    sp3 = StateSpace.joint_space(("a", "b", "c"), pose="none")
    q3 = ManifoldProposal.from_model(TinyModel(), sp3, 0.1, np.eye(3))
    np.testing.assert_allclose(q3.bases[:, 2], 2 * BASES[:, 0])


def test_manifold_proposal_rejects_bad_input():
    with pytest.raises(ValueError, match="self-loops"):
        ManifoldProposal(SPACE, BASES, [(0, 0)], 0.1, S1)
    with pytest.raises(ValueError, match="edge indices"):
        ManifoldProposal(SPACE, BASES, [(0, 5)], 0.1, S1)
    with pytest.raises(ValueError, match="repeat"):
        ManifoldProposal(SPACE, BASES, [(0, 1), (1, 0)], 0.1, S1)
    with pytest.raises(ValueError, match="bases must be"):
        ManifoldProposal(SPACE, BASES[:, :1], EDGES, 0.1, S1)
    with pytest.raises(ValueError, match="defensive_fraction"):
        ManifoldProposal(SPACE, BASES, EDGES, 0.1, S1, defensive_fraction=1.0)
    with pytest.raises(ValueError, match="anchor must be one of"):
        ManifoldProposal(SPACE, BASES, EDGES, 0.1, S1, anchor="basis")
    with pytest.raises(ValueError, match="parents must be"):
        _proposal().propose(np.zeros((2, 3)), None, np.random.default_rng(0), None)


def test_random_search_centre_and_density():
    sp = StateSpace.joint_space(("x", "y"), pose="translation")
    q = RandomSearchProposal.from_joint_sigma(sp, joint_sigma=5.0, pose_sigma=2.0)
    np.testing.assert_allclose(np.diag(q.cov), [4, 4, 25, 25])
    par = np.random.default_rng(0).normal(size=(50, 4)) * 3 + 10
    kids = q.propose(par, None, np.random.default_rng(1), None)
    ref = multivariate_normal(par.mean(0), q.cov).logpdf(kids)
    np.testing.assert_allclose(q.log_density_paired(kids, par, None, None), ref)
    pair = q.log_density(kids, par[:7], None, None)  # same q for every parent
    np.testing.assert_allclose(pair, np.repeat(ref[:, None], 7, axis=1))
    q.set_center(np.zeros(4))
    kids = q.propose(par, None, np.random.default_rng(1), None)
    assert abs(kids.mean(0)).max() < 3.0
    with pytest.raises(ValueError, match="center"):
        q.set_center(np.zeros(3))


def test_random_search_in_configuration_space_projects_joint_cov():
    rng = np.random.default_rng(2)
    basis = np.linalg.qr(rng.standard_normal((6, 2)))[0].T * 1.0
    sp = StateSpace.configuration_space(tuple("abcdef"), np.zeros(6), basis, pose="none")
    q = RandomSearchProposal.from_joint_sigma(sp)
    np.testing.assert_allclose(q.cov, 25 * np.eye(2), atol=1e-12)


def test_parent_anchor_keeps_the_offset_from_the_manifold():
    """anchor="parent" moves parallel to the nearest manifold: with no diffusion and no
    defensive children the step is along b_i - b_j only, and the parent's offset stays."""
    q = ManifoldProposal(SPACE, BASES, EDGES, sigma=0.2, cov=1e-12 * np.eye(2),
                         defensive_fraction=0.0, anchor="parent")  # fmt: skip
    parent = np.array([[1.0, 0.4]])  # interior of edge (0, 1), 0.4 above it
    kids = q.propose(np.repeat(parent, 500, axis=0), None, np.random.default_rng(3), None)
    np.testing.assert_allclose(kids[:, 1], 0.4, atol=1e-4)  # the offset is kept
    assert kids[:, 0].std() == pytest.approx(0.2 * 2.0, rel=0.1)  # sigma * |b_1 - b_0|
    paper = ManifoldProposal(SPACE, BASES, EDGES, sigma=0.2, cov=1e-12 * np.eye(2),
                             defensive_fraction=0.0)  # fmt: skip
    on = paper.propose(np.repeat(parent, 500, axis=0), None, np.random.default_rng(3), None)
    np.testing.assert_allclose(on[:, 1], 0.0, atol=1e-4)  # the paper's walk snaps onto it
