"""methods[i].motion_model: a method's own natural-motion model (configuration space and prior)."""

import numpy as np

from experiments.config import ExperimentConfig
from experiments.loading import load_config
from experiments.runner import build_filter, run_single
from experiments.scene import build_scene
from experiments.sweep import expand_runs

QUIET = ["output.plots=false", "output.animation=false"]


def test_a_method_tracks_in_its_own_configuration_space(tiny_dir):
    cfg = load_config(tiny_dir / "tiny.yaml", [*QUIET, "methods.man.motion_model.name=k12"])
    scene = build_scene(cfg)
    _, own, plugins = build_filter(scene, cfg.method("man"), 0)
    _, shared, _ = build_filter(scene, load_config(tiny_dir / "tiny.yaml", QUIET).method("man"), 0)
    assert (own.articulation_dim, shared.articulation_dim) == (12, 8)
    # the manifold proposal walks the k12 model's bases, in 12-D
    assert plugins["proposal"].bases.shape[1] == 12
    one = ExperimentConfig.model_validate(expand_runs(cfg, {"method": ["man"]})[0].config)
    res = run_single(one)
    assert res.summary.n_frames == 5 and np.isfinite(res.summary.mean_tip_error_px)


def test_a_methods_model_file_resolves_against_the_config_file(tiny_dir, monkeypatch, tmp_path):
    text = (tiny_dir / "tiny.yaml").read_text().replace(
        "    weighting: marginal\n",
        "    weighting: marginal\n    motion_model: {source: file, path: models/m.json}\n",
    )
    (tiny_dir / "own.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)  # another working directory
    cfg = load_config(tiny_dir / "own.yaml")
    assert cfg.method("man").motion_model.path == str((tiny_dir / "models" / "m.json").resolve())


def test_a_shipped_model_takes_no_path(tiny_dir):
    import pytest

    from experiments.errors import ConfigError

    with pytest.raises(ConfigError, match="motion_model.path applies to source 'file'"):
        load_config(tiny_dir / "tiny.yaml", ["methods.man.motion_model.path=m.json"])


def test_manifold_proposal_options_build_what_they_name(tiny_dir):
    """anchor: parent reaches the proposal; defensive: dynamics mixes the bootstrap (the
    method's prior) with a manifold walk that has no random-walk children of its own."""
    import pytest

    import smc
    from experiments.errors import ConfigError
    from hand.tracking.proposals import ManifoldProposal

    params = "methods.man.proposal.params"
    cfg = load_config(tiny_dir / "tiny.yaml", [
        *QUIET, f"{params}.anchor=parent", f"{params}.defensive=dynamics",
        f"{params}.defensive_fraction=0.4",
    ])  # fmt: skip
    _, _, plugins = build_filter(build_scene(cfg), cfg.method("man"), 0)
    q = plugins["proposal"]
    assert isinstance(q, smc.MixtureProposal)
    assert isinstance(q.components[0], smc.BootstrapProposal)
    walk = q.components[1]
    assert isinstance(walk, ManifoldProposal)
    assert (walk.anchor, walk.defensive_fraction) == ("parent", 0.0)
    np.testing.assert_allclose(q.weights, [0.4, 0.6])
    with pytest.raises(ConfigError, match="anchor"):
        load_config(tiny_dir / "tiny.yaml", [f"{params}.anchor=basis"])
    both = load_config(tiny_dir / "tiny.yaml", [
        *QUIET, f"{params}.defensive=dynamics", f"{params}.defensive_sigma_deg=5",
    ])  # fmt: skip
    with pytest.raises(ValueError, match="defensive_sigma_deg applies to defensive: random_walk"):
        build_filter(build_scene(both), both.method("man"), 0)
