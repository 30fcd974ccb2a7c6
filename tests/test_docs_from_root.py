"""Docs commands work as printed from the repository root: relative paths in a config
resolve against the config's folder."""

from pathlib import Path

import pytest

from experiments.cli import main

ROOT = Path(__file__).resolve().parents[1]
QUICK = ["--set", "sequence.n_frames=3", "--set", "methods.*.n_particles=8", "--set",
         "seeds=[0]", "--set", "output.plots=false", "--set", "output.animation=false"]  # fmt: skip


@pytest.mark.parametrize("where", ["root", "elsewhere"])
def test_other_object_config_runs_from_any_folder(where, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT if where == "root" else tmp_path)
    config = (
        "docs/examples/other_object.yaml"
        if where == "root"
        else str(ROOT / "docs/examples/other_object.yaml")
    )
    assert main(["validate", config]) == 0
    assert "# sequence: trajectory figure_motion: 90 frames" in capsys.readouterr().out
    out = tmp_path / "runs" / "figure"
    assert main(["run", config, "--out", str(out), "--quiet", *QUICK]) == 0
    assert (out / "summary.json").is_file()


def test_tutorial_pages_print_root_relative_commands():
    page = (ROOT / "docs/tutorial_other_object.md").read_text()
    assert "handsmc run docs/examples/other_object.yaml" in page
    assert "handsmc run other_object.yaml" not in page
    video = (ROOT / "docs/tutorial_video_frames.md").read_text()
    assert "handsmc run video_frames.yaml" not in video
