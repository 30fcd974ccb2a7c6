"""The plug-in registry: built-ins, a user's plug-in by import path and by entry point."""

import textwrap

import pytest
from pydantic import BaseModel, ConfigDict

import smc
from experiments.errors import RegistryError
from experiments.registry import ROLES, Registry

USER_MODULE = '''
import numpy as np


class ShiftProposal:
    """Propose from the prior, then shift every state by `shift`."""

    def __init__(self, state_space, shift: float = 0.0, scale: int = 1):
        self.state_space = state_space
        self.shift = shift
        self.scale = scale

    def propose(self, parents, observation, rng, prior):
        return prior.sample(parents, rng) + self.shift

    def log_density(self, new, parents, observation, prior):
        return prior.log_density(new - self.shift, parents)

    def log_density_paired(self, new, parents, observation, prior):
        return prior.log_density_paired(new - self.shift, parents)
'''


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    (tmp_path / "my_handsmc_plugins.py").write_text(USER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    return "my_handsmc_plugins"


def test_builtin_names_are_listed_for_every_role():
    reg = Registry()
    for role in ROLES:
        assert reg.names(role), role
    assert {"multinomial", "stratified", "systematic", "residual"} <= set(reg.names("resampler"))
    assert {"bootstrap", "manifold", "random_search"} <= set(reg.names("proposal"))


def test_unknown_name_lists_the_registered_ones():
    reg = Registry()
    with pytest.raises(RegistryError) as exc:
        reg.get("resampler", "systematik")
    msg = str(exc.value)
    assert "unknown resampler 'systematik'" in msg
    assert "systematic" in msg and "multinomial" in msg


def test_user_plugin_by_import_path_params_from_signature(user_module):
    reg = Registry(builtins=False, entry_points=False)
    path = f"{user_module}:ShiftProposal"
    params = reg.validate_params("proposal", path, {"shift": 2})
    assert params == {"shift": 2.0, "scale": 1}  # defaults filled, types coerced
    entry = reg.get("proposal", path)
    assert entry.inject == ("state_space",)
    obj = reg.build("proposal", path, params, {"state_space": "SPACE"})
    assert obj.shift == 2.0 and obj.state_space == "SPACE"
    with pytest.raises(ValueError, match="shiftt"):
        reg.validate_params("proposal", path, {"shiftt": 1})
    with pytest.raises(ValueError, match="shift"):
        reg.validate_params("proposal", path, {"shift": "a lot"})


def test_import_path_errors_name_module_and_attribute(user_module):
    reg = Registry(builtins=False, entry_points=False)
    with pytest.raises(RegistryError, match="cannot import module 'no_such_mod_xyz'"):
        reg.get("proposal", "no_such_mod_xyz:Thing")
    with pytest.raises(RegistryError, match="has no attribute 'Nope'"):
        reg.get("proposal", f"{user_module}:Nope")


def test_params_model_attribute_wins_over_signature():
    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        gain: float = 1.5

    class Thing:
        def __init__(self, gain, state_space=None):
            self.gain = gain

    Thing.Params = Params
    reg = Registry(builtins=False, entry_points=False)
    reg.register("likelihood", "thing", Thing)
    assert reg.validate_params("likelihood", "thing", {}) == {"gain": 1.5}
    assert reg.build("likelihood", "thing", {"gain": 3}, {"state_space": 0}).gain == 3.0


def test_missing_context_is_a_clear_error(user_module):
    reg = Registry(builtins=False, entry_points=False)
    with pytest.raises(RegistryError, match="needs 'state_space'"):
        reg.build("proposal", f"{user_module}:ShiftProposal", {}, {})


def test_entry_point_group(tmp_path, monkeypatch, user_module):
    dist = tmp_path / "my_handsmc_plugins-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: my-handsmc-plugins\nVersion: 0.1\n"
    )
    (dist / "entry_points.txt").write_text(
        textwrap.dedent(
            f"""\
            [handsmc.plugins]
            proposal.shifty = {user_module}:ShiftProposal
            """
        )
    )
    reg = Registry(builtins=False, entry_points=True)
    assert "shifty" in reg.names("proposal")
    assert reg.validate_params("proposal", "shifty", {"scale": 3}) == {"shift": 0.0, "scale": 3}


def test_unknown_role_and_duplicate_registration():
    reg = Registry(builtins=False, entry_points=False)
    with pytest.raises(RegistryError, match="unknown plug-in role 'dynamics'"):
        reg.names("dynamics")
    reg.register("resampler", "r", lambda: None)
    with pytest.raises(RegistryError, match="already registered"):
        reg.register("resampler", "r", lambda: None)


def test_tempered_update_mixes_in_independent_proposals_when_asked():
    reg = Registry()
    plain = reg.build("update", "tempered", {"n_moves": 3}, {})
    assert plain.move is smc.random_walk_metropolis
    mixed = reg.build(
        "update", "tempered", {"independent_fraction": 0.4, "independent_inflation": 2.0}, {}
    )
    assert isinstance(mixed.move, smc.IndependentMetropolis)
    assert (mixed.move.fraction, mixed.move.inflation) == (0.4, 2.0)


def test_tempered_update_is_waste_free_when_given_a_chain_length():
    reg = Registry()
    assert reg.build("update", "tempered", {}, {}).chain_length is None
    wf = reg.build("update", "tempered", {"chain_length": 8}, {})
    assert (wf.chain_length, wf.moves_per_stage) == (8, 7)
    groups = {"partitions": [[0], [1]], "tempered": {"chain_length": 4}}
    inner = reg.build("update", "partitioned", groups, {"model": None, "state_space": None})
    assert inner.tempered.chain_length == 4
    with pytest.raises(ValueError, match="chain_length"):
        reg.build("update", "tempered", {"chain_length": 1}, {})
