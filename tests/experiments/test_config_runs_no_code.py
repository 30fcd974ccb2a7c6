"""A config must not run code: import-path plug-ins resolve to classes of the role's
interface, checked before anything is called (issue 13). Every attempt below has a
harmless side effect (a marker file) that proves nothing ran."""

import sys
import textwrap

import pytest

from experiments.cli import main
from experiments.errors import ConfigError, RegistryError
from experiments.loading import load_config
from experiments.registry import ROLE_METHODS, ROLES, Registry

from .conftest import TINY

SIDE_EFFECTS = '''
import os

MARKER = os.environ["HANDSMC_TEST_MARKER"]


def touch(path: str = MARKER):
    """A function: calling it writes the marker."""
    open(path, "w").close()


class Touching:
    """A class without the proposal interface whose construction writes the marker."""

    def __init__(self, path: str = MARKER):
        open(path, "w").close()


class CallableThing:
    """A class with __call__ only: fine for a resampler, nothing else."""

    def __init__(self, path: str = MARKER):
        open(path, "w").close()

    def __call__(self, weights, rng):
        return weights.argsort()


class GoodProposal:
    """Implements smc.Proposal; constructing it writes the marker (only when built)."""

    def __init__(self, path: str = MARKER):
        open(path, "w").close()

    def propose(self, parents, observation, rng, prior):
        return prior.sample(parents, rng)

    def log_density_paired(self, new, parents, observation, prior):
        return prior.log_density_paired(new, parents)


class Inherited(GoodProposal):
    """Inherits propose: implements the interface too."""


instance = GoodProposal.__new__(GoodProposal)
'''


@pytest.fixture
def side_module(tmp_path, monkeypatch):
    marker = tmp_path / "marker"
    monkeypatch.setenv("HANDSMC_TEST_MARKER", str(marker))
    (tmp_path / "side_effect_plugins.py").write_text(SIDE_EFFECTS)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    sys.modules.pop("side_effect_plugins", None)
    yield marker
    sys.modules.pop("side_effect_plugins", None)


def test_every_role_has_an_interface():
    assert set(ROLE_METHODS) == set(ROLES)
    assert ROLE_METHODS["update"] == ("update",)


@pytest.mark.parametrize(
    "role,name,why",
    [
        ("proposal", "side_effect_plugins:touch", "resolves to a function, not a class"),
        ("proposal", "side_effect_plugins:Touching", "has no method propose"),
        ("proposal", "side_effect_plugins:CallableThing", "has no method propose"),
        ("update", "side_effect_plugins:GoodProposal", "has no method update"),
        ("resampler", "side_effect_plugins:GoodProposal", "has no method __call__"),
        ("proposal", "side_effect_plugins:instance", "resolves to a GoodProposal, not a class"),
        ("proposal", "side_effect_plugins:", "must look like 'package.module:Object'"),
        ("proposal", "os:system", "standard-library module 'os'"),
        ("resampler", "subprocess:Popen", "standard-library module 'subprocess'"),
    ],
)
def test_import_paths_that_are_not_role_classes_are_refused(side_module, role, name, why):
    reg = Registry(builtins=False, entry_points=False)
    with pytest.raises(RegistryError, match=why) as err:
        reg.validate_params(role, name, {})
    assert repr(name) in str(err.value)
    assert not side_module.exists()


def test_classes_of_the_interface_are_accepted_and_only_built_when_asked(side_module):
    reg = Registry(builtins=False, entry_points=False)
    for name in ("side_effect_plugins:GoodProposal", "side_effect_plugins:Inherited"):
        assert reg.validate_params("proposal", name, {}) == {"path": str(side_module)}
    assert reg.validate_params("resampler", "side_effect_plugins:CallableThing", {})
    assert not side_module.exists()  # validation calls nothing
    reg.build("proposal", "side_effect_plugins:GoodProposal", {}, {})
    assert side_module.exists()


def test_entry_point_factories_stay_trusted():
    reg = Registry(builtins=False, entry_points=False)
    reg.register("proposal", "factory", lambda: object(), origin="entry point x:y")
    assert reg.validate_params("proposal", "factory", {}) == {}


def _config_with(tmp_path, proposal_yaml):
    from .conftest import write_trajectory

    write_trajectory(tmp_path / "motion.csv")
    text = TINY.replace(
        "proposal: {name: manifold, params: {sigma: 0.1}}", f"proposal: {proposal_yaml}"
    )
    assert proposal_yaml in text
    (tmp_path / "evil.yaml").write_text(text)
    return tmp_path / "evil.yaml"


@pytest.mark.parametrize(
    "proposal",
    [
        '{name: "os:system", params: {command: "touch marker"}}',
        '{name: "side_effect_plugins:touch", params: {path: "marker"}}',
        '{name: "side_effect_plugins:Touching", params: {path: "marker"}}',
    ],
)
def test_validate_and_run_refuse_a_config_that_would_run_code(side_module, capsys, proposal):
    path = _config_with(side_module.parent, proposal)
    with pytest.raises(ConfigError, match=r"methods\[1\]|methods.1.proposal"):
        load_config(path)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "proposal" in err and ("not a class" in err or "no method propose" in err
                                  or "standard-library" in err)  # fmt: skip
    assert main(["run", str(path), "--out", str(side_module.parent / "out"), "--quiet"]) == 2
    assert not side_module.exists()
    assert not (side_module.parent / "marker").exists()
    assert not (side_module.parent / "out").exists()


def test_the_shipped_plugin_example_is_still_accepted():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    text = textwrap.dedent((root / "docs/examples/custom_plugin.yaml").read_text())
    assert "my_plugins:StudentTProposal" in text
