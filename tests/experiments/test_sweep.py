"""Sweeps: grid expansion, failures recorded, resume, local == Dask bit for bit."""

import json

import pytest

from experiments import sweep as sweep_mod
from experiments.cli import main
from experiments.errors import ConfigError
from experiments.io import read_json
from experiments.loading import load_config
from experiments.sweep import expand_runs, parse_grid, run_sweep

from .conftest import write_trajectory

GRID = ["n_particles=6,9"]


def _cfg(tiny_dir, *extra):
    return load_config(
        tiny_dir / "tiny.yaml",
        ["seeds=[0, 1]", "output.animation=false", "output.plots=false", *extra],
    )


def _results(out):
    """Every finished run's deterministic content: frames.csv bytes and summary sans fps."""
    res = {}
    for d in sorted((out / "runs").iterdir()):
        r = read_json(d / "result.json")
        summary = {k: v for k, v in r["summary"].items() if k != "fps"}
        res[d.name] = ((d / "frames.csv").read_bytes(), json.dumps(summary, sort_keys=True))
    return res


def test_grid_parsing_and_expansion(tiny_dir):
    assert parse_grid(["n_particles=6,9", "sequence.render.start=[50, 60]"]) == {
        "n_particles": [6, 9],
        "sequence.render.start": [[50, 60]],
    }
    with pytest.raises(ConfigError, match="expected key=v1,v2"):
        parse_grid(["n_particles"])
    cfg = _cfg(tiny_dir)
    specs = expand_runs(cfg, parse_grid(GRID))
    # 2 methods x 2 N x 2 seeds, each a single-method single-seed config with its own hash
    assert len(specs) == 8 and len({s.key for s in specs}) == 8
    assert {(s.method, s.config["methods"][0]["n_particles"], s.seed) for s in specs} == {
        (m, n, seed) for m in ("cond", "man") for n in (6, 9) for seed in (0, 1)
    }
    assert all(len(s.config["methods"]) == 1 and len(s.config["seeds"]) == 1 for s in specs)
    # selecting a method through the grid
    only = expand_runs(cfg, {"method": ["man"], "seed": [5]})
    assert [(s.method, s.seed) for s in only] == [("man", 5)]
    with pytest.raises(ConfigError, match="n_particles"):
        expand_runs(cfg, {"n_particles": [0]})


def test_failing_run_is_recorded_and_others_continue(tiny_dir):
    bad = tiny_dir / "bad.csv"
    bad.write_text("not,a,trajectory\n1,2,3\n")
    cfg = _cfg(tiny_dir)
    out = tiny_dir / "sweep"
    res = run_sweep(
        cfg, out, {"sequence.path": [str(tiny_dir / "motion.csv"), str(bad)], "method": ["man"]},
        progress=False,
    )  # fmt: skip
    assert len(res.records) == 4 and len(res.failed) == 2
    for f in res.failed:
        err = read_json(out / "runs" / f.key / "error.json")
        assert "bad.csv" in err["error"] and "SequenceError" in err["error"]
        assert err["error"] == f.error and "Traceback" in err["traceback"]
        assert not (out / "runs" / f.key / "result.json").exists()
    ok = [r for r in res.records if r.ok]
    assert len(ok) == 2 and all((out / "runs" / r.key / "result.json").exists() for r in ok)
    report = (out / "report.md").read_text()
    assert "2 failed" in report and "bad.csv" in report
    assert (out / "results.csv").read_text().count("\n") == 5


def test_interrupted_sweep_resumes_without_redoing_finished_runs(tiny_dir, monkeypatch):
    cfg = _cfg(tiny_dir, "seeds=[0]")
    out = tiny_dir / "resume"
    grid = parse_grid(GRID)
    real = sweep_mod.execute_run
    calls = []

    def interrupted(spec, progress=False):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(spec.key)
        return real(spec, progress)

    monkeypatch.setattr(sweep_mod, "execute_run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cfg, out, grid, progress=False)
    finished = sorted(p.parent.name for p in (out / "runs").glob("*/result.json"))
    assert finished == sorted(calls)
    # no temporary file is left behind or read back as a result
    assert not list(out.rglob("*.tmp*"))

    redo = []
    monkeypatch.setattr(sweep_mod, "execute_run", lambda s, progress=False: (
        redo.append(s.key), real(s, progress))[1])  # fmt: skip
    res = run_sweep(cfg, out, grid, progress=False)
    assert sorted(res.skipped) == sorted(calls)
    assert len(redo) == 2 and not set(redo) & set(calls)
    assert len(res.records) == 4 and not res.failed
    # a third call does nothing at all
    res = run_sweep(cfg, out, grid, progress=False)
    assert res.ran == [] and len(res.skipped) == 4


def test_local_and_dask_give_bit_identical_results(tiny_dir):
    cfg = _cfg(tiny_dir, "seeds=[0]")
    grid = parse_grid(GRID)
    local, dask = tiny_dir / "local", tiny_dir / "dask"
    # Dask first: its in-process workers warm the imports the forked pool workers inherit
    run_sweep(
        cfg, dask, grid, executor="dask", workers=2, progress=False, dask_processes=False
    )  # fmt: skip
    run_sweep(cfg, local, grid, executor="local", workers=2, progress=False)  # process pool
    a, b = _results(local), _results(dask)
    assert len(a) == 4 and a == b


def test_sweep_command(tiny_dir, capsys):
    out = tiny_dir / "cli_sweep"
    code = main([
        "sweep", str(tiny_dir / "tiny.yaml"), "--grid", "n_particles=5", "--methods", "cond",
        "--set", "output.plots=false", "--out", str(out), "--quiet",
    ])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "cond (N=5)" in printed and "1 runs: 1 ran, 0 already done, 0 failed" in printed
    code = main(["sweep", str(tiny_dir / "tiny.yaml"), "--grid", "n_particles=5", "--methods",
                 "cond", "--out", str(out), "--quiet"])  # fmt: skip
    assert code == 0 and "0 ran, 1 already done" in capsys.readouterr().out


def test_trajectory_grid_over_files(tiny_dir):
    write_trajectory(tiny_dir / "short.csv", n_frames=3)
    cfg = _cfg(tiny_dir, "seeds=[0]")
    specs = expand_runs(cfg, {"sequence.path": [str(tiny_dir / "short.csv")], "method": ["cond"]})
    assert specs[0].config["sequence"]["path"] == str(tiny_dir / "short.csv")


def test_a_grid_over_another_axis_keeps_its_values_apart(tiny_dir):
    """Two runs that differ only in a grid axis other than N (here the motion model) are two
    rows of the sweep's table, not one collision."""
    out = tiny_dir / "mm_sweep"
    cfg = _cfg(tiny_dir, "seeds=[0]", "methods[1].n_particles=4")
    grid = {"motion_model.name": ["default", "k12"], "method": ["man"]}
    run_sweep(cfg, out, grid, progress=False)
    summary = read_json(out / "summary.json")
    assert summary["failed"] == 0
    assert sorted(summary["groups"]) == ["man (N=4, motion_model.name=default)",
                                         "man (N=4, motion_model.name=k12)"]  # fmt: skip


def test_progress_messages_name_their_run(tiny_dir):
    """The parent's progress bars get each run's label with every frame count (a label that
    arrived as None killed the bar thread with a TypeError)."""
    import queue as queue_mod

    cfg = _cfg(tiny_dir, "seeds=[0]")
    spec = expand_runs(cfg, {"method": ["cond"]})[0]
    q: queue_mod.Queue = queue_mod.Queue()
    sweep_mod.execute_run(spec, progress=False, queue=q)
    msgs = [q.get_nowait() for _ in range(q.qsize())]
    assert msgs and all(m[:2] == (spec.key, spec.label()) for m in msgs)
    assert msgs[-1][2] == msgs[-1][3] == 5


def test_seeds_aggregate_and_same_named_files_stay_apart(tiny_dir):
    """``seeds`` (an alias the grid accepts) is aggregated like ``seed``; on another axis, two
    files of the same name in different folders are labelled in full, apart."""
    out = tiny_dir / "seeds_alias"
    run_sweep(_cfg(tiny_dir), out, {"seeds": [0, 1], "method": ["cond"]}, progress=False)
    assert list(read_json(out / "summary.json")["groups"]) == ["cond (N=16)"]
    from experiments.report import _axis_values

    paths = [str(tiny_dir / sub / "m.json") for sub in ("a", "b")]
    shown = _axis_values([{"grid.motion_model.path": p} for p in paths])
    assert sorted(shown["grid.motion_model.path"].values()) == sorted(paths)
    one = _axis_values([{"grid.motion_model.path": paths[0]}])
    assert one["grid.motion_model.path"][paths[0]] == "m.json"
