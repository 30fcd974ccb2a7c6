"""Experiment files: validation errors name the file, line, field path and allowed values."""

import textwrap

import pytest
import yaml

from experiments.errors import ConfigError
from experiments.loading import (
    apply_overrides,
    config_hash,
    dump_config,
    load_config,
    load_config_text,
    parse_override,
    select_methods,
)

BASE = textwrap.dedent(
    """\
    name: tiny
    sequence:
      source: trajectory
      path: motion.csv
      n_frames: 5
    seeds: [0, 1]
    methods:
      - name: cond
        state_space: joint
        prior: {name: gaussian_ax, params: {sigma_deg: 2.0}}
        proposal: bootstrap
        likelihood: edge_silhouette
        n_particles: 50
        ess_threshold: 1.0
      - name: man
        state_space: config
        prior: gaussian_ax
        proposal: {name: manifold, params: {sigma: 0.1}}
        likelihood: edge
        weighting: marginal
        n_particles: 20
    """
)


def write(tmp_path, text, name="exp.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_base_file_is_valid_and_fully_resolved(tmp_path):
    cfg = load_config(write(tmp_path, BASE))
    assert [m.name for m in cfg.methods] == ["cond", "man"]
    # relative paths resolve against the file's folder
    assert cfg.sequence.path == str((tmp_path / "motion.csv").resolve())
    # plug-in defaults are filled in: the saved config needs no code defaults to reproduce
    man = cfg.method("man")
    assert man.proposal.params["defensive_fraction"] == 0.05
    assert cfg.method("cond").resampler.name == "systematic"
    assert "edge" in cfg.method("cond").likelihood.params
    # the dump reloads to an equal config with an equal hash
    again = load_config_text(dump_config(cfg), "dumped")
    assert again.model_dump() == cfg.model_dump() and config_hash(again) == config_hash(cfg)


def test_hash_ignores_presentation_but_not_results(tmp_path):
    cfg = load_config(write(tmp_path, BASE))
    renamed = cfg.model_copy(update={"name": "other", "description": "x"})
    assert config_hash(renamed) == config_hash(cfg)
    more = load_config(write(tmp_path, BASE), ["methods.cond.n_particles=51"])
    assert config_hash(more) != config_hash(cfg)


def test_settings_added_later_keep_the_hash_of_configs_written_before_them(tmp_path):
    """A method's own motion model, the experiment's shipped-model name and the tempered
    update's chain_length are left out of the hash at their old behaviour, and count when
    they change it (so sweeps over old configs stay resumable)."""
    cfg = load_config(write(tmp_path, BASE))
    data = cfg.model_dump(mode="json")
    del data["motion_model"]["name"]
    for m in data["methods"]:
        del m["motion_model"]
    assert config_hash(data) == config_hash(cfg)
    tempered = ["methods.cond.update=tempered"]
    plain = load_config(write(tmp_path, BASE), tempered)
    data = plain.model_dump(mode="json")
    del data["methods"][0]["update"]["params"]["chain_length"]
    assert config_hash(data) == config_hash(plain)
    for change in ("methods.man.motion_model.name=k12", "motion_model.name=k12"):
        assert config_hash(load_config(write(tmp_path, BASE), [change])) != config_hash(cfg)
    chain = "methods.cond.update.params.chain_length=5"
    waste_free = load_config(write(tmp_path, BASE), [*tempered, chain])
    assert config_hash(waste_free) != config_hash(plain)
    # the manifold proposal's anchor, at the paper's walk, is the proposal before it existed
    data = cfg.model_dump(mode="json")
    assert data["methods"][1]["proposal"]["params"].pop("anchor") == "manifold"
    assert config_hash(data) == config_hash(cfg)
    parallel = load_config(write(tmp_path, BASE), ["methods.man.proposal.params.anchor=parent"])
    assert config_hash(parallel) != config_hash(cfg)
    # a nested parameter group: the silhouette term's rasterise, off, is the term before it
    data = cfg.model_dump(mode="json")
    assert data["methods"][0]["likelihood"]["params"]["silhouette"].pop("rasterise") is False
    assert config_hash(data) == config_hash(cfg)
    pixels = ["methods.cond.likelihood.params.silhouette.rasterise=true"]
    assert config_hash(load_config(write(tmp_path, BASE), pixels)) != config_hash(cfg)


MALFORMED = [
    # (replace old -> new in BASE, expected fragments of the message)
    ("name: tiny\n", "name: tiny\nmethodz: []\n",
     ["exp.yaml:2", "methodz", "unknown field", "allowed fields: name, description, object"]),
    ("n_particles: 50", "n_partcles: 50",
     ["methods[0].n_partcles", "unknown field", "n_particles"]),
    ("n_particles: 50", "n_particles: many",
     ["exp.yaml:13", "methods[0].n_particles", "valid integer", "'many'"]),
    ("n_particles: 20", "n_particles: 0", ["methods[1].n_particles", "greater than or equal to 1"]),
    ("state_space: joint", "state_space: latent",
     ["methods[0].state_space", "'joint' or 'configuration'", "'latent'"]),
    ("proposal: bootstrap", "proposal: bootstrp",
     ["methods[0].proposal", "unknown proposal 'bootstrp'", "bootstrap, keypoint_driven, manifold",
      "import path"]),
    ("params: {sigma: 0.1}", "params: {sigmaa: 0.1}",
     ["methods[1].proposal", "bad params for proposal 'manifold'", "sigmaa", "defensive_fraction"]),
    ("  path: motion.csv\n", "", ["sequence", "sequence.path is required", "'trajectory'"]),
    ("source: trajectory", "source: video",
     ["sequence.source", "'synthetic', 'trajectory' or 'frames'"]),
    ("name: man", "name: cond", ["methods", "method names must be unique; repeated: cond"]),
    ("ess_threshold: 1.0", "ess_threshold: 1.5",
     ["methods[0].ess_threshold", "less than or equal to 1"]),
    ("weighting: marginal", "weighting: optimal",
     ["methods[1].weighting", "'standard' or 'marginal'"]),
    ("seeds: [0, 1]", "seeds: [0, 0]", ["seeds", "distinct"]),
    ("likelihood: edge\n", "likelihood: {name: edge, params: {window: -}}\n",
     ["methods[1].likelihood", "bad params for likelihood 'edge'", "window"]),
    ("    prior: gaussian_ax\n", "",
     ["methods[1].prior", "field required"]),
    ("    proposal: bootstrap\n",
     "    proposal: bootstrap\n    resampler: {name: systematic, x: 1}\n",
     ["methods[0].resampler.x", "unknown field", "allowed fields: name, params"]),
    ("    proposal: bootstrap\n",
     "    proposal: bootstrap\n    update: {name: tempered, params: {chain_length: 7}}\n",
     ["methods[0]", "update.params.chain_length:",
      "chain_length (7) must divide the number of particles (50)"]),
    ("n_particles: 20", "n_particles: 20\n    motion_model: {name: k7}",
     ["methods[1].motion_model", "motion_model.name must be one of ['default', 'k12']", "'k7'"]),
    ("n_particles: 20",
     "n_particles: 20\n    motion_model: {source: file, path: m.json, name: k12}",
     ["methods[1].motion_model", "with source 'file' give path only"]),
]  # fmt: skip


@pytest.mark.parametrize("old,new,fragments", MALFORMED, ids=[m[1][:24] for m in MALFORMED])
def test_malformed_files_give_readable_errors(tmp_path, old, new, fragments):
    assert old in BASE
    path = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(ConfigError) as exc:
        load_config(path)
    msg = str(exc.value)
    assert str(path) in msg  # names the file
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in:\n{msg}"
    assert "pydantic" not in msg.lower()  # no raw pydantic traceback text or links


def test_yaml_syntax_error_names_file_and_line(tmp_path):
    path = write(tmp_path, BASE.replace("seeds: [0, 1]", "seeds: [0, 1"))
    with pytest.raises(ConfigError, match=r"exp\.yaml:\d+: not valid YAML"):
        load_config(path)


def test_empty_missing_and_non_mapping_files(tmp_path):
    with pytest.raises(ConfigError, match="the file is empty"):
        load_config(write(tmp_path, "\n"))
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_config(write(tmp_path, "- a\n- b\n"))
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match=r"methods: field required"):
        load_config(write(tmp_path, "sequence: {source: synthetic, n_frames: 3}\n"))


def test_overrides_by_dotted_path_name_index_and_wildcard(tmp_path):
    path = write(tmp_path, BASE)
    (tmp_path / "elsewhere").mkdir()
    cfg = load_config(
        path,
        [
            "sequence.source=trajectory",
            "sequence.path=elsewhere/my.csv",  # relative to the current directory
            "methods.man.proposal.params.sigma=0.25",  # a plug-in given by mapping
            "methods.0.proposal.name=random_search",  # by index
            "methods.*.n_particles=7",
            "methods.man.likelihood.params.window=5",  # a plug-in given by bare name
            "seeds=[3, 4, 5]",
            "metrics.lost_run=1e1",
        ],
    )
    import os

    assert cfg.sequence.path == os.path.abspath("elsewhere/my.csv")
    assert cfg.method("man").proposal.params["sigma"] == 0.25
    assert cfg.method("cond").proposal.name == "random_search"
    assert [m.n_particles for m in cfg.methods] == [7, 7]
    assert cfg.method("man").likelihood.params["window"] == 5.0
    assert cfg.seeds == [3, 4, 5] and cfg.metrics.lost_run == 10


def test_bad_overrides(tmp_path):
    path = write(tmp_path, BASE)
    with pytest.raises(ConfigError, match="expected dotted.key=value"):
        load_config(path, ["n_particles"])
    with pytest.raises(ConfigError, match="no entry named 'nope'; names: cond, man"):
        load_config(path, ["methods.nope.n_particles=3"])
    with pytest.raises(ConfigError) as exc:
        load_config(path, ["methods.cond.n_particles=-3"])
    assert "[from --set]" in str(exc.value) and "methods[0].n_particles" in str(exc.value)


def test_parse_override_and_apply_do_not_mutate():
    assert parse_override("a.b=[1, 2]") == ("a.b", [1, 2])
    assert parse_override("a=true") == ("a", True)
    assert parse_override("a=hello") == ("a", "hello")
    data = {"a": {"b": 1}}
    out = apply_overrides(data, [("a.c", 2)])
    assert out == {"a": {"b": 1, "c": 2}} and data == {"a": {"b": 1}}


def test_select_methods(tmp_path):
    cfg = load_config(write(tmp_path, BASE))
    assert [m.name for m in select_methods(cfg, ["man"]).methods] == ["man"]
    with pytest.raises(ConfigError, match="unknown method.*zzz.*methods of this config: cond, man"):
        select_methods(cfg, ["zzz"])


def test_shipped_configs_are_valid():
    for name in ("demo", "paper_comparison"):
        cfg = load_config(name)
        assert cfg.methods
    paper = load_config("paper_comparison")
    by = {m.name: m for m in paper.methods}
    assert set(by) == {
        "random_search_20d", "random_search_kd", "condensation_20d", "condensation_kd",
        "manifold_is",
    }  # fmt: skip
    assert by["random_search_20d"].n_particles == 5000
    assert by["random_search_20d"].state_space == "joint"
    assert by["random_search_kd"].n_particles == 5000
    assert by["random_search_kd"].state_space == "configuration"
    assert by["condensation_20d"].n_particles == 5000
    assert by["condensation_20d"].proposal.name == "bootstrap"
    assert by["condensation_20d"].ess_threshold == 1.0
    assert by["condensation_kd"].n_particles == 3000
    assert by["manifold_is"].n_particles == 100
    assert by["manifold_is"].proposal.name == "manifold"
    assert by["manifold_is"].weighting == "marginal"
    assert len(paper.seeds) >= 3
    assert yaml.safe_load(dump_config(paper))["methods"][0]["name"] == "random_search_20d"


def test_state_space_config_is_an_alias_of_configuration():
    from experiments.config import MethodConfig

    old = MethodConfig(name="m", state_space="config", prior="gaussian_ax", likelihood="edge",
                       n_particles=5)  # fmt: skip
    assert old.state_space == "configuration"


def test_the_demo_shows_the_recommended_tracker_of_the_comparison():
    """``handsmc demo``'s recommended is robust_tracking.yaml's, setting for setting."""
    from experiments.loading import resolve_package_path

    def recommended(name: str) -> dict:
        path = resolve_package_path(f"package://experiments/configs/{name}.yaml")
        return load_config(path).method("recommended").model_dump(mode="json")

    assert recommended("demo") == recommended("robust_tracking")
    assert recommended("demo")["motion_model"]["name"] == "k12"
