"""What a user meets (issue 13): honest reports, safe outputs, checked inputs."""

import json
import warnings

import numpy as np
import pytest

from experiments import sweep as sweep_mod
from experiments.cli import main
from experiments.config import SequenceConfig
from experiments.errors import SequenceError
from experiments.io import format_csv, parse_csv, read_json
from experiments.loading import load_config
from experiments.metrics import (
    is_degenerate,
    on_track_fraction,
    recovered_frames,
    summarise_run,
)
from experiments.records import RunFailure, RunFrames, RunRecord, RunSummary
from experiments.report import describe_outcomes, format_table, plot_per_frame, rank_methods
from experiments.sequences import check_sequence, load_sequence, read_trajectory
from hand.model.joints import JOINT_NAMES

from .conftest import TINY, write_trajectory


def _agg(**kw):
    base = {
        "n_seeds": 1,
        "n_frames": 50,
        "n_lost": 0,
        "lost_frames": [None],
        "measured": True,
        "n_particles": 100,
        "on_track_fraction": 1.0,
        "recovered_frames": 0.0,
        "mean_tip_error_px": 5.0,
        "mean_joint_error_deg": 3.0,
        "tracked_fraction": 1.0,
    }
    return {"aggregate": {**base, **kw}}


# -- metrics and wording --------------------------------------------------------------------
def test_recovery_on_track_fraction_and_no_truth_summary():
    err = np.r_[np.zeros(5), np.full(12, 50.0), np.zeros(8)]
    s = summarise_run(np.ones(25), err, 1.0, 10, 100.0, ess=np.ones(25))
    assert s["lost_at_frame"] == 5 and s["tracked_fraction"] == pytest.approx(0.2)
    assert s["recovered_frames"] == 8  # back within the threshold after the loss
    assert s["on_track_fraction"] == pytest.approx(13 / 25)
    assert s["degenerate_fraction"] == 1.0 and is_degenerate(s)
    assert on_track_fraction(np.full(3, np.nan), 1.0) is None
    assert recovered_frames(err, 10.0, None) == 0
    # no truth: nothing is claimed (not "100 % tracked")
    blind = summarise_run(np.full(5, np.nan), np.full(5, np.nan), 1.0, 10, 100.0)
    assert blind["tracked_fraction"] is None and blind["on_track_fraction"] is None
    row = format_table({"m": {"aggregate": {**_agg()["aggregate"], "tracked_fraction": None,
                                            "on_track_fraction": None, "n_seeds": 1}}})  # fmt: skip
    assert "100.0 %" not in row


def test_ranking_follows_mean_tip_error_not_frames_before_loss():
    # the case: a method that was lost late but sits off the hand at the end
    # (higher mean tip error) must not be called better than one lost early that recovered
    summaries = {
        "late_loss_far_off": _agg(tracked_fraction=0.9, mean_tip_error_px=25.0, n_lost=1),
        "early_loss_close": _agg(tracked_fraction=0.3, mean_tip_error_px=12.0, n_lost=1),
    }
    assert rank_methods(summaries) == ["early_loss_close", "late_loss_far_off"]


def test_outcome_sentences_name_loss_frames_recovery_and_degeneracy():
    lines = describe_outcomes(
        {
            "a": _agg(),
            "b": _agg(
                n_lost=1,
                lost_frames=[24],
                lost_at_frame=24.0,
                recovered_frames=6.0,
                degenerate_fraction=0.98,
                median_ess=1.0,
            ),
        },  # fmt: skip
        {"threshold_px": 16.0},
    )
    text = "\n".join(lines)
    assert "`a` held the track on all 50 frames" in text
    assert "`b` lost the track at frame 24 of 50" in text and "6 frames came back" in text
    assert "greedy search" in text and "98 %" in text
    assert "**Held the track:** a. **Lost it:** b (frame 24)" in text
    lost_all = "\n".join(describe_outcomes({"b": _agg(n_lost=1, lost_frames=[30])}))
    assert "Every method lost the track" in lost_all and "docs/results.md" in lost_all


def test_no_empty_plot_without_truth(tmp_path):
    nan = np.full(6, np.nan)
    frames = RunFrames(
        joint_names=("a",), pose_labels=("tx",), estimate_angles=np.zeros((6, 1)),
        estimate_pose=np.zeros((6, 1)), joint_error=nan, tip_error=nan, ess=np.full(6, 4.0),
        ess_fraction=np.ones(6), resampled=np.zeros(6, bool), log_evidence_increments=nan,
    )  # fmt: skip
    record = RunRecord(
        method="m",
        seed=0,
        state_space="joint",
        weighting="standard",
        n_particles=4,
        sequence={},
        summary=RunSummary(4, 6),
        frames=frames,
    )
    written = plot_per_frame([record], tmp_path, 10.0)
    assert [p.name for p in written] == ["ess_per_frame.png"]


# -- a run end to end -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("user")
    write_trajectory(d / "motion.csv", n_frames=6)
    (d / "tiny.yaml").write_text(TINY.replace("animation_frames: 5", "animation_frames: 50"))
    assert main(["run", str(d / "tiny.yaml"), "--out", str(d / "out"), "--quiet"]) == 0
    return d


def test_report_says_what_happened_and_overlays_show_estimate_over_truth(run_dir, capsys):
    out = run_dir / "out"
    report = (out / "report.md").read_text()
    assert "## What happened" in report and "Ranking, best first" in report
    assert "the track" in report  # held or lost, per method
    summary = read_json(out / "summary.json")
    assert summary["outcome"] and all(line in report for line in summary["outcome"])
    tips = {m: summary["methods"][m]["aggregate"]["mean_tip_error_px"] for m in summary["ranking"]}
    assert list(tips.values()) == sorted(tips.values())  # the one documented criterion
    best, worst = summary["ranking"][0], summary["ranking"][-1]
    assert (out / f"overlay_worst_{worst}.gif").is_file()
    import imageio.v3 as iio

    gif = iio.imread(out / f"overlay_best_{best}.gif")
    # every frame (6 <= animation_frames), one pane (estimate drawn over the truth), a banner
    assert gif.shape[0] == 6 and gif.shape[2] == 120 and gif.shape[1] > 110
    assert "Fill: truth; outline: estimate" in report


def test_estimated_trajectory_reads_back_and_posterior_spread(run_dir, tmp_path):
    out = run_dir / "out"
    traj = out / "cond" / "trajectory_seed0.csv"
    angles = read_trajectory(traj, JOINT_NAMES)
    frames = parse_csv((out / "cond" / "frames.csv").read_text())
    est = np.stack([frames[f"est_{j}"] for j in JOINT_NAMES], axis=1)
    assert np.array_equal(angles, est)
    spread = np.stack([frames[f"std_{j}"] for j in JOINT_NAMES], axis=1)
    assert np.all(spread >= 0) and np.any(spread > 0)
    # usable as a sequence and by `handsmc render`
    cfg = load_config(
        run_dir / "tiny.yaml", ["sequence.source=trajectory", f"sequence.path={traj}"]
    )
    assert "6 frames" in check_sequence(cfg)
    assert main(["render", str(traj), "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "truth.csv").is_file()


def test_joint_spread_is_the_weighted_std():
    from experiments.runner import _joint_spread
    from hand.tracking.state_space import StateSpace
    from smc.particle_set import ParticleSet

    space = StateSpace.joint_space(JOINT_NAMES)
    rng = np.random.default_rng(0)
    states = rng.normal(size=(50, space.dim)) * 3.0
    w = rng.random(50)
    ps = ParticleSet(states, np.log(w))
    angles, _ = space.to_render(states)
    expect = np.sqrt(np.diag(np.cov(angles.T, aweights=w, bias=True)))
    assert np.allclose(_joint_spread(space, ps, 20), expect)


def test_out_with_results_is_refused_unless_overwrite_or_resume(run_dir, capsys, monkeypatch):
    import shutil

    out = run_dir / "again"
    shutil.copytree(run_dir / "out", out)
    before = (out / "cond" / "frames.csv").read_bytes()
    capsys.readouterr()
    assert main(["run", str(run_dir / "tiny.yaml"), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "already holds results" in err and "--overwrite" in err and "--resume" in err

    # resume: the finished runs are kept, nothing runs again
    calls = []
    real = sweep_mod.execute_run
    monkeypatch.setattr(sweep_mod, "execute_run", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert main(["run", str(run_dir / "tiny.yaml"), "--out", str(out), "--quiet", "--resume"]) == 0
    assert calls == [] and (out / "cond" / "frames.csv").read_bytes() == before
    printed = capsys.readouterr().out
    assert "What happened:" in printed and "kept 2 finished runs" in printed
    # resume with another config is refused
    other = ["--set", "seeds=[3]", "--resume"]
    assert main(["run", str(run_dir / "tiny.yaml"), "--out", str(out), "--quiet", *other]) == 2
    assert "another config" in capsys.readouterr().err

    # overwrite: stale method folders and GIFs are gone, a user's own file stays
    (out / "old_method").mkdir()
    (out / "old_method" / "frames.csv").write_text("x\n")
    (out / "overlay_best_old_method.gif").write_bytes(b"GIF")
    (out / "my_notes.txt").write_text("keep")
    code = main(["run", str(run_dir / "tiny.yaml"), "--out", str(out), "--quiet", "--overwrite",
                 "--methods", "cond"])  # fmt: skip
    assert code == 0
    assert not (out / "old_method").exists() and not (out / "man").exists()
    assert not (out / "overlay_best_old_method.gif").exists()
    assert (out / "my_notes.txt").read_text() == "keep"
    assert (out / "cond" / "frames.csv").read_bytes() == before


# -- inputs ---------------------------------------------------------------------------------
def test_trajectory_nan_names_line_and_column(tmp_path):
    p = write_trajectory(tmp_path / "t.csv", n_frames=4)
    lines = p.read_text().splitlines()
    cells = lines[3].split(",")
    cells[JOINT_NAMES.index("ring_pip")] = "nan"
    lines[3] = ",".join(cells)
    p.write_text("\n".join(lines[:2] + [""] + lines[2:]) + "\n")  # a blank line before it
    with pytest.raises(SequenceError, match=r"line 5, column 'ring_pip': 'nan'"):
        read_trajectory(p, JOINT_NAMES)


def _with_angle(path, value, frame=2, joint="index_pip"):
    lines = path.read_text().splitlines()
    cells = lines[frame + 1].split(",")
    cells[JOINT_NAMES.index(joint)] = str(value)
    lines[frame + 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    return path


def test_angles_outside_joint_limits_rejected_or_clipped_and_counted(tiny_dir, capsys):
    _with_angle(tiny_dir / "motion.csv", 720)
    cfg = load_config(tiny_dir / "tiny.yaml")
    with pytest.raises(SequenceError, match=r"'index_pip' at frame 2 is 720 deg.*\[-10, 120\]"):
        check_sequence(cfg)
    assert main(["validate", str(tiny_dir / "tiny.yaml")]) == 2
    assert "clip_to_limits" in capsys.readouterr().err
    clipped = load_config(tiny_dir / "tiny.yaml", ["sequence.clip_to_limits=true"])
    seq = load_sequence(clipped)
    assert seq.n_clipped == 1 and seq.truth_angles[2, JOINT_NAMES.index("index_pip")] == 120
    assert SequenceConfig.model_fields["clip_to_limits"].default is False


def test_validate_checks_the_sequence_and_short_sequences_say_so(tiny_dir, capsys):
    assert main(["validate", str(tiny_dir / "tiny.yaml"), "--set", "sequence.n_frames=8"]) == 0
    out = capsys.readouterr().out
    assert "# sequence: trajectory motion: 5 frames" in out and "asks for 8 frames" in out
    missing = ["--set", f"sequence.path={tiny_dir / 'nope.csv'}"]
    assert main(["validate", str(tiny_dir / "tiny.yaml"), *missing]) == 2
    assert "nope.csv" in capsys.readouterr().err


def test_bracket_index_overrides(tiny_dir):
    cfg = load_config(tiny_dir / "tiny.yaml", ["methods[1].n_particles=10"])
    assert [m.n_particles for m in cfg.methods] == [16, 10]
    cfg = load_config(tiny_dir / "tiny.yaml", ["methods[*].n_particles=7"])
    assert [m.n_particles for m in cfg.methods] == [7, 7]


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.startswith("handsmc ")


# -- sweeps ---------------------------------------------------------------------------------
def test_sweep_survives_a_truncated_result(tiny_dir):
    cfg = load_config(tiny_dir / "tiny.yaml", ["output.plots=false", "output.animation=false"])
    out = tiny_dir / "sw"
    grid = {"n_particles": [4, 5], "method": ["cond"]}
    first = sweep_mod.run_sweep(cfg, out, grid, progress=False)
    damaged = out / "runs" / first.ran[0] / "result.json"
    damaged.write_text(damaged.read_text()[:40])
    with pytest.warns(UserWarning, match="result.json.*running that run again"):
        res = sweep_mod.run_sweep(cfg, out, grid, progress=False)
    assert res.ran == [first.ran[0]] and len(res.skipped) == 1 and not res.failed
    assert json.loads(damaged.read_text())["status"] == "ok"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sweep_mod.run_sweep(cfg, out, grid, progress=False).ran == []


def test_every_run_executes_with_one_blas_thread(tiny_dir, monkeypatch):
    """Dask's nanny starts workers with one BLAS thread; every executor must match it."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    import experiments.runner as runner

    seen = []
    monkeypatch.setattr(
        runner, "run_single",
        lambda *a, **k: seen.append([i["num_threads"] for i in threadpoolctl.threadpool_info()])
        or (_ for _ in ()).throw(RuntimeError("stop")),
    )  # fmt: skip
    cfg = load_config(tiny_dir / "tiny.yaml", ["output.plots=false"])
    spec = sweep_mod.expand_runs(cfg)[0]
    failure = sweep_mod.execute_run(spec)
    assert isinstance(failure, RunFailure) and not failure.ok and "stop" in failure.error
    assert failure.key == spec.key and failure.method == spec.method
    assert seen and seen[0] and all(n == 1 for n in seen[0])


def test_plugins_lists_whole_descriptions():
    from experiments.registry import Registry

    def wrapped(n: int = 1):
        """A summary that is long enough to wrap
        onto a second line of the docstring.

        Details not shown.
        """

    reg = Registry(builtins=False, entry_points=False)
    reg.register("resampler", "wrapped", wrapped)
    (row,) = reg.describe()["resampler"]
    assert row["doc"] == (
        "A summary that is long enough to wrap onto a second line of the docstring."
    )


def test_a_run_does_not_depend_on_the_runs_its_process_ran_before(tiny_dir):
    """Why local pool and Dask differed: a big run left a full edge-response array in the
    shared observations' caches, and later runs in that worker read it instead of summing
    directly (equal values, other bits). Each run now starts from empty caches."""
    cfg = load_config(tiny_dir / "tiny.yaml", ["output.plots=false", "output.animation=false"])
    small = sweep_mod.expand_runs(cfg, {"method": ["cond"], "n_particles": [8]})[0]
    big = sweep_mod.expand_runs(cfg, {"method": ["man"], "n_particles": [400]})[0]

    def frames_csv(spec):
        return format_csv(sweep_mod.execute_run(spec).frames.frames_columns())

    first = frames_csv(small)
    sweep_mod.execute_run(big)  # many queries per frame: the full response array is built
    assert frames_csv(small) == first
