"""Shared data is found relative to the repository or through HANDSMC_SHARED_DATA, a missing
folder skips locally and fails on CI, and generated pages name it without machine paths."""

from pathlib import Path

import pytest

from experiments.shared_data import display_path, in_ci, repository_root, shared_data_dir
from tests.shared_data import require_shared_data

ROOT = Path(__file__).resolve().parents[1]


def test_default_is_beside_the_clone_and_the_variable_wins(monkeypatch, tmp_path):
    monkeypatch.delenv("HANDSMC_SHARED_DATA", raising=False)
    assert repository_root() == ROOT
    want = ROOT.parent / "shared" / "data" / "real_glove"
    assert shared_data_dir() == want and not any(p == ".." for p in shared_data_dir().parts)
    monkeypatch.setenv("HANDSMC_SHARED_DATA", str(tmp_path))
    assert shared_data_dir() == tmp_path


def test_missing_data_skips_locally_and_fails_on_ci(monkeypatch, tmp_path):
    monkeypatch.setenv("HANDSMC_SHARED_DATA", str(tmp_path / "nowhere"))
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="nowhere"):
        require_shared_data()
    monkeypatch.setenv("CI", "true")
    assert in_ci()
    with pytest.raises(pytest.fail.Exception, match="CI=true"):
        require_shared_data()
    (tmp_path / "nowhere" / "west_hogan_cyberglove").mkdir(parents=True)
    assert require_shared_data() == tmp_path / "nowhere"


#: Where the benchmarks write their runs (git-ignored), not sources.
OUTPUTS = ROOT / "benchmarks" / "out"


def test_nothing_hard_codes_this_machines_shared_folder():
    # the absolute path of the shared folder on the machine running the test, whatever it is
    machine_path = str((ROOT.parent / "shared").resolve())
    offenders = []
    for folder in ("tests", "benchmarks", "experiments", "hand", "smc", "docs"):
        for path in (ROOT / folder).rglob("*"):
            if OUTPUTS in path.parents:  # what a benchmark wrote here records where it ran
                continue
            if path.suffix in (".py", ".md", ".yaml") and machine_path in path.read_text(
                encoding="utf-8"
            ):
                offenders.append(str(path.relative_to(ROOT)))
    assert not offenders, offenders


def test_display_path_has_no_machine_part(monkeypatch, tmp_path):
    monkeypatch.delenv("HANDSMC_SHARED_DATA", raising=False)
    assert display_path(ROOT.parent / "shared" / "data" / "real_glove") == (
        "../shared/data/real_glove"
    )
    assert display_path(ROOT / "benchmarks" / "out") == "benchmarks/out"
    # the folder the variable names (the test's own temporary folder, wherever it lies)
    somewhere = tmp_path / "somewhere" / "real_glove"
    monkeypatch.setenv("HANDSMC_SHARED_DATA", str(somewhere))
    assert display_path(somewhere) == "$HANDSMC_SHARED_DATA"
    # a folder away from the clone and its parent: beside the clone's top-level folder
    away = Path(ROOT.anchor) / f"not-{ROOT.parts[1]}" / "x" / "y"
    assert display_path(away) == ".../x/y"
