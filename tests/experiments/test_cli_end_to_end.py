"""A tiny experiment through the command line, with the real hand plug-ins."""

import json

import numpy as np
import pytest

from experiments.cli import main
from experiments.io import parse_csv
from experiments.metrics import SUMMARY_KEYS
from hand.model.joints import JOINT_NAMES

from .conftest import write_trajectory


def test_run_writes_everything_and_reproduces_from_its_config(tiny_dir, capsys):
    out = tiny_dir / "out"
    assert main(["run", str(tiny_dir / "tiny.yaml"), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "| cond | joint | 16 |" in printed and "| man | configuration | 8 |" in printed

    for name in ("config.yaml", "summary.json", "report.md", "error_vs_frame.png",
                 "ess_per_frame.png", "cond/frames.csv", "man/frames.csv"):  # fmt: skip
        assert (out / name).is_file(), name
    assert len(list(out.glob("overlay_best_*.gif"))) == 1
    assert len(list(out.glob("overlay_worst_*.gif"))) == 1

    summary = json.loads((out / "summary.json").read_text())
    for method, n in (("cond", 16), ("man", 8)):
        m = summary["methods"][method]
        for block in (m["per_seed"]["0"], m["aggregate"]):
            assert set(SUMMARY_KEYS) <= set(block)
            assert block["n_particles"] == n
            assert 0.0 <= block["tracked_fraction"] <= 1.0
    frames = parse_csv((out / "cond" / "frames.csv").read_text())
    assert len(frames["frame"]) == 5
    assert {"seed", "joint_error_deg", "tip_error_px", "ess", "est_tx", "est_ty"} <= set(frames)
    assert all(f"est_{j}" in frames for j in JOINT_NAMES)
    assert np.all(frames["ess"] >= 1.0 - 1e-9) and np.all(frames["ess"] <= 16 + 1e-9)
    # the frame-0 estimate starts near the truth (initialised around it)
    assert frames["tip_error_px"][0] < 8.0
    report = (out / "report.md").read_text()
    assert "| method |" in report and "error_vs_frame.png" in report

    # the saved, resolved config alone reproduces the run bit for bit
    again = tiny_dir / "again"
    assert main(["run", str(out / "config.yaml"), "--out", str(again), "--quiet"]) == 0
    for m in ("cond", "man"):
        assert (again / m / "frames.csv").read_bytes() == (out / m / "frames.csv").read_bytes()


def test_methods_subset_and_trajectory_override(tiny_dir, tmp_path, capsys, monkeypatch):
    other = write_trajectory(tmp_path / "other.csv", n_frames=3)
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "sub"
    code = main([
        "run", str(tiny_dir / "tiny.yaml"), "--out", str(out), "--quiet", "--methods", "man",
        "--set", "sequence.source=trajectory", "--set", "sequence.path=other.csv",
        "--set", "output.animation=false", "--set", "output.plots=false",
    ])  # fmt: skip
    assert code == 0
    assert not (out / "cond").exists()
    frames = parse_csv((out / "man" / "frames.csv").read_text())
    assert len(frames["frame"]) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sequence"]["name"] == other.stem and list(summary["methods"]) == ["man"]


def test_unreadable_sequence_fails_once_before_any_folder_is_written(tiny_dir, tmp_path, capsys):
    bad = write_trajectory(tmp_path / "bad.csv", columns=("index_mcp_typo", *JOINT_NAMES[1:]))
    code = main([
        "run", str(tiny_dir / "tiny.yaml"), "--out", str(tmp_path / "o"), "--quiet",
        "--set", f"sequence.path={bad}",
    ])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    assert not (tmp_path / "o").exists()  # nothing half-written
    assert err.count("error:") == 1 and "Traceback" not in err  # once, not per method/seed
    assert str(bad) in err and "missing columns: ['thumb_cmc_rot']" in err
    assert "unknown columns: ['index_mcp_typo']" in err


def test_config_errors_exit_2_with_message(tiny_dir, capsys):
    code = main(["run", str(tiny_dir / "tiny.yaml"), "--set", "methods.cond.n_particles=0"])
    err = capsys.readouterr().err
    assert code == 2
    assert "tiny.yaml" in err and "methods[0].n_particles" in err and "Traceback" not in err


@pytest.mark.parametrize("cmd", [["validate"], ["plugins"]])
def test_validate_and_plugins_commands(tiny_dir, capsys, cmd):
    args = [*cmd, str(tiny_dir / "tiny.yaml")] if cmd == ["validate"] else cmd
    assert main(args) == 0
    out = capsys.readouterr().out
    assert ("config hash" in out) if cmd == ["validate"] else ("manifold(" in out)
