"""Articulated specs: validation messages, graph view, YAML round trip, shipped specs."""

import ast
from pathlib import Path

import networkx as nx
import pytest

import hand.model.spec as spec_module
from hand.model.cardboard import cardboard_hand
from hand.model.spec import (
    ArticulatedSpec,
    JointSpec,
    LinkSpec,
    SpecError,
    load_spec,
    register_spec,
    save_spec,
)


def chain(**overrides):
    links = [
        dict(name="a", length=30, width_base=10),
        dict(name="b", parent="a", length=20, width_base=8,
             joints=[dict(name="j1", axis=[0, 0, 1], limits=[-10, 10])]),
        dict(name="c", parent="b", length=10, width_base=6,
             joints=[dict(name="j2", axis=[0, -1, 0], limits=[0, 90])]),
    ]  # fmt: skip
    for name, upd in overrides.items():
        next(lk for lk in links if lk["name"] == name).update(upd)
    return dict(name="chain", links=links)


def test_valid_chain_and_graph_view():
    spec = ArticulatedSpec.model_validate(chain())
    assert spec.joint_names == ("j1", "j2")
    assert spec.link_names == ("a", "b", "c")
    g = spec.graph
    assert isinstance(g, nx.DiGraph)
    assert list(g.edges) == [("a", "b"), ("b", "c")]
    assert g.edges["b", "c"]["joints"] == ("j2",)
    assert nx.is_arborescence(g)


def test_children_listed_before_parents_are_ordered_topologically():
    data = chain()
    data["links"] = data["links"][::-1]
    spec = ArticulatedSpec.model_validate(data)
    assert spec.link_names == ("a", "b", "c")


@pytest.mark.parametrize(
    "overrides, pattern",
    [
        ({"b": {"parent": "nope"}}, r"link 'b': field 'parent' names 'nope'"),
        ({"a": {"parent": "c"}}, r"link '.': field 'parent' forms a cycle"),
        ({"a": {"parent": "a"}}, r"link 'a': field 'parent' forms a cycle a -> a"),
        ({"b": {"length": -5}}, r"link 'b': field 'length' must be a positive number"),
        ({"c": {"width_base": -1}}, r"link 'c': field 'width_base' must be >= 0"),
        ({"c": {"joints": [dict(name="j2", axis=[0, 1, 0], limits=[50, 10])]}},
         r"link 'c': joint 'j2': field 'limits' has min 50.0 > max 10.0"),
        ({"c": {"joints": [dict(name="j2", axis=[0, 0, 0], limits=[0, 1])]}},
         r"link 'c': joint 'j2': field 'axis'"),
        ({"c": {"name": "b"}}, r"link 'b': field 'name' is used by more than one link"),
        ({"c": {"joints": [dict(name="j1", axis=[0, 0, 1], limits=[0, 1])]}},
         r"link 'c': field 'joints': joint 'j1' is also defined on link 'b'"),
    ],
)  # fmt: skip
def test_bad_specs_are_rejected_naming_link_and_field(overrides, pattern):
    with pytest.raises(ValueError, match=pattern):
        ArticulatedSpec.model_validate(chain(**overrides))


def test_unknown_keys_joint_order_and_end_effectors_checked():
    with pytest.raises(ValueError, match="lenght"):
        ArticulatedSpec.model_validate(chain(a={"lenght": 3}))
    with pytest.raises(ValueError, match="joint_order"):
        ArticulatedSpec.model_validate({**chain(), "joint_order": ["j1"]})
    with pytest.raises(ValueError, match="end_effectors"):
        ArticulatedSpec.model_validate({**chain(), "end_effectors": ["zz"]})


@pytest.mark.parametrize("make", [cardboard_hand, lambda: load_spec("figure2d")])
def test_yaml_round_trip(tmp_path, make):
    spec = make()
    again = ArticulatedSpec.from_yaml(spec.to_yaml())
    assert again == spec
    path = save_spec(spec, tmp_path / "s.yaml")
    assert load_spec(path) == spec


def test_yaml_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nlinks: [\n")
    with pytest.raises(SpecError, match="bad.yaml: not valid YAML"):
        load_spec(bad)
    bad.write_text(ArticulatedSpec.model_validate(chain()).to_yaml().replace("20.0", "-20.0"))
    with pytest.raises(SpecError, match=r"bad.yaml.*link 'b': field 'length'"):
        load_spec(bad)
    with pytest.raises(FileNotFoundError, match="figure2d"):
        load_spec("no_such_spec")


def test_shipped_figure_and_hand_by_name():
    fig = load_spec("figure2d")
    assert len(fig.links) == 10 and len(fig.joint_names) == 9
    assert set(fig.end_effectors) == {"head", "left_forearm", "right_forearm", "left_shin",
                                      "right_shin"}  # fmt: skip
    assert load_spec("hand") == cardboard_hand()


def test_a_registered_builder_is_loaded_by_name(monkeypatch):
    monkeypatch.setattr(spec_module, "_BUILDERS", dict(spec_module._BUILDERS))
    stick = ArticulatedSpec.model_validate(chain())
    register_spec("stick", lambda: stick)
    assert load_spec("stick") is stick
    with pytest.raises(FileNotFoundError, match="stick, figure2d"):
        load_spec("no_such_spec")
    with pytest.raises(TypeError, match="callable"):
        register_spec("x", stick)
    with pytest.raises(ValueError, match="non-empty"):
        register_spec("", lambda: stick)


def test_spec_module_imports_no_object():
    """hand.model.spec knows no object: the hand registers itself (no import cycle)."""
    tree = ast.parse(Path(spec_module.__file__).read_text())
    imported = [node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]
    imported += [a.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                 for a in node.names]  # fmt: skip
    assert not [name for name in imported if name and name.startswith("hand")]


def test_constructed_models_and_helpers():
    link = LinkSpec(name="a", length=5, width_base=2,
                    joints=[JointSpec(name="j", axis=(0, 0, 2), limits=(-1, 1))])  # fmt: skip
    spec = ArticulatedSpec(name="one", links=[link])
    assert spec.link("a").tip_width == 2
    assert spec.joint_limits() == {"j": (-1.0, 1.0)}
    with pytest.raises(KeyError, match="no link 'zz'"):
        spec.link("zz")
