"""The natural-motion model (hand.motion.natural_motion) and the synthetic generator."""

from __future__ import annotations

import json
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

import hand.motion.natural_motion as mm
from hand.model.joints import JOINT_NAMES, limits_array
from hand.motion.natural_motion import NaturalMotionModel, fit_pca, learn
from hand.motion.synthetic import generate_natural_motion, minimum_jerk
from tests.shared_data import require_shared_data


@pytest.fixture(scope="module")
def shipped() -> NaturalMotionModel:
    return NaturalMotionModel.default()


@pytest.fixture(scope="module")
def small_model() -> NaturalMotionModel:
    rng = np.random.default_rng(0)
    latent = rng.normal(size=(4, 200, 3)) * [30.0, 15.0, 5.0]
    mix = rng.normal(size=(3, 20))
    trajs = [
        np.cumsum(z * 0.05, axis=0) @ mix + 30.0 + rng.normal(0, 0.3, (200, 20)) for z in latent
    ]
    return learn(trajs, rng=np.random.default_rng(1), n_bases=6, n_init=2)


def test_shipped_model_contract(shipped):
    m = shipped
    assert m.joint_names == JOINT_NAMES
    k = m.components.shape[0]
    assert k == 8  # 95 % of the training split's variance
    assert m.mean.shape == (20,) and m.components.shape == (k, 20)
    assert m.explained_variance_ratio.shape == (k,)
    assert 0.95 <= m.explained_variance_ratio.sum() < 0.96
    assert m.bases.shape == (28, k)
    assert isinstance(m.graph, nx.Graph) and set(m.graph.nodes) == set(range(28))
    assert nx.is_connected(m.graph)
    assert all("count" in d for _, _, d in m.graph.edges(data=True))
    theta = m.to_joint_angles(m.bases)
    lo, hi = limits_array()
    # k-D reconstructions of cluster means of clipped data may pass a limit slightly (ring
    # MCP of one basis: 121.7 deg against 120 since the thumb calibration)
    assert np.all(theta > lo - 2) and np.all(theta < hi + 2)
    i, j, s, d = m.nearest_manifold(m.bases[:5])
    np.testing.assert_allclose(d, 0.0, atol=1e-9)
    assert all(m.graph.has_edge(a, b) for a, b in zip(i, j, strict=True))
    assert m.info["settings"]["n_bases"] == 28


def test_pca_round_trip_and_subspace(shipped):
    m = shipped
    x = np.random.default_rng(0).normal(size=(50, m.n_components)) * 20
    np.testing.assert_allclose(m.to_configuration(m.to_joint_angles(x)), x, atol=1e-8)
    theta = m.to_joint_angles(x) + np.random.default_rng(1).normal(size=(50, 20))
    proj = m.project_to_subspace(theta)
    np.testing.assert_allclose(m.to_configuration(proj), m.to_configuration(theta), atol=1e-8)
    res = theta - proj
    np.testing.assert_allclose(res @ m.components.T, 0.0, atol=1e-8)  # orthogonal residual
    np.testing.assert_allclose(m.distance_to_subspace(theta), np.linalg.norm(res, axis=1))
    with pytest.raises(ValueError, match="20 columns"):
        m.to_configuration(np.zeros((3, 19)))


def test_fit_pca_variance_target_and_signs():
    rng = np.random.default_rng(2)
    theta = rng.normal(size=(500, 20)) * np.geomspace(40, 0.1, 20)
    mean, comp, var = fit_pca(theta, variance=0.9)
    cum = np.cumsum(var) / var.sum()
    k = comp.shape[0]
    assert cum[k - 1] >= 0.9 > cum[k - 2]
    np.testing.assert_allclose(comp @ comp.T, np.eye(k), atol=1e-12)
    assert np.all(comp[np.arange(k), np.argmax(np.abs(comp), 1)] > 0)
    assert fit_pca(theta, n_components=3)[1].shape == (3, 20)
    with pytest.raises(ValueError, match="n_components"):
        fit_pca(theta, n_components=21)


def test_save_load_bit_identical(small_model, tmp_path):
    p1 = small_model.save(tmp_path / "m.json")
    back = NaturalMotionModel.load(p1)
    assert back == small_model
    for name in ("mean", "components", "all_variances", "bases", "edges"):
        a, b = getattr(small_model, name), getattr(back, name)
        assert a.tobytes() == b.tobytes(), name
    p2 = back.save(tmp_path / "m2.json")
    assert p1.read_bytes() == p2.read_bytes()
    assert nx.utils.graphs_equal(back.graph, small_model.graph)


def test_load_errors_name_file_and_field(small_model, tmp_path):
    data = small_model.to_dict()
    data["version"] = 99
    (tmp_path / "v.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"v\.json: field 'version'"):
        NaturalMotionModel.load(tmp_path / "v.json")
    data = small_model.to_dict()
    del data["bases"]
    (tmp_path / "b.json").write_text(json.dumps(data))
    with pytest.raises(KeyError, match=r"b\.json: missing field 'bases'"):
        NaturalMotionModel.load(tmp_path / "b.json")
    data = small_model.to_dict()
    data["edges"][2] = [0, 1]
    (tmp_path / "e.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"e\.json: field 'edges'\[2\]"):
        NaturalMotionModel.load(tmp_path / "e.json")
    data = small_model.to_dict()
    data["edges"] = data["edges"][:1]  # disconnected graph
    (tmp_path / "g.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"g\.json: .*connected"):
        NaturalMotionModel.load(tmp_path / "g.json")


def test_learn_is_deterministic_and_complete_graph(small_model):
    rng = np.random.default_rng(0)
    trajs = [rng.normal(size=(100, 20)) * 10 for _ in range(2)]
    a = learn(trajs, rng=np.random.default_rng(3), n_bases=5, n_init=2)
    b = learn(trajs, rng=np.random.default_rng(3), n_bases=5, n_init=2)
    assert a == b
    c = learn(trajs, rng=np.random.default_rng(3), n_bases=5, n_init=2, graph="complete")
    assert c.edges.shape[0] == 10
    fs = learn(trajs, rng=np.random.default_rng(3), n_bases=3, basis_method="finger_state")
    assert fs.bases.shape[0] == 3 and "basis_finger_states" in fs.info


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(mm.SHIPPED_MODELS))
def test_rebuild_reproduces_shipped_file_exactly(tmp_path, name):
    shared = require_shared_data()
    out = tmp_path / "model.json"
    model = mm.rebuild_default(shared, out, name=name)
    shipped_file = Path(mm.__file__).parents[1] / "data" / mm.SHIPPED_MODELS[name][0]
    assert out.read_bytes() == shipped_file.read_bytes()
    assert model == NaturalMotionModel.shipped(name)


def test_the_shipped_k12_model_extends_the_default_space():
    """Same data and settings, four more axes: the first eight agree with the default's."""
    default, wide = NaturalMotionModel.default(), NaturalMotionModel.shipped("k12")
    assert (default.n_components, wide.n_components) == (8, 12)
    np.testing.assert_array_equal(wide.mean, default.mean)
    np.testing.assert_allclose(np.abs(wide.components[:8]), np.abs(default.components), atol=1e-6)
    assert wide.info["settings"]["n_components"] == 12
    assert NaturalMotionModel.shipped() == default
    with pytest.raises(ValueError, match=r"no shipped natural-motion model named 'k7'.*k12"):
        NaturalMotionModel.shipped("k7")


# ---------------------------------------------------------------- synthetic motion
def test_minimum_jerk_profile():
    tau = np.linspace(0, 1, 101)
    s = minimum_jerk(tau)
    assert s[0] == 0 and s[-1] == 1 and s[50] == pytest.approx(0.5)
    v = np.gradient(s, tau)
    assert v[0] == pytest.approx(0, abs=1e-3) and v[-1] == pytest.approx(0, abs=1e-3)
    assert np.all(np.diff(s) >= 0)


def test_generator_deterministic_coupled_and_on_graph(shipped):
    a = generate_natural_motion(shipped, 240, np.random.default_rng(7))
    b = generate_natural_motion(shipped, 240, np.random.default_rng(7))
    c = generate_natural_motion(shipped, 240, np.random.default_rng(8))
    assert a.angles.tobytes() == b.angles.tobytes() and a.path == b.path
    assert not np.array_equal(a.angles, c.angles)
    assert a.angles.shape == (240, 20)
    for f in ("index", "middle", "ring", "little"):
        pip, dip = JOINT_NAMES.index(f"{f}_pip"), JOINT_NAMES.index(f"{f}_dip")
        np.testing.assert_allclose(a.angles[:, dip], 2.0 / 3.0 * a.angles[:, pip])
    lo, hi = limits_array()
    assert np.all(a.angles >= lo) and np.all(a.angles <= hi)
    assert len(a.path) >= 2
    assert all(shipped.graph.has_edge(u, v) for u, v in zip(a.path[:-1], a.path[1:], strict=True))
    # the noise-free path lies on the manifolds
    np.testing.assert_allclose(shipped.distance_to_manifolds(a.configurations), 0.0, atol=1e-8)
    # smooth: small frame-to-frame steps compared with the distance travelled
    steps = np.linalg.norm(np.diff(a.configurations, axis=0), axis=1)
    assert steps.max() < 10.0
    assert a.to_trajectory().rate_hz == 30.0
    with pytest.raises(ValueError, match="start"):
        generate_natural_motion(shipped, 10, np.random.default_rng(0), start=99)
