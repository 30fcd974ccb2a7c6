"""Every benchmark's smoke run (``--quick``): it runs and writes the documented figures.

Speed is the benchmarks' business, not the tests': nothing here asserts a timing, only that
each script finishes, prints its table and writes the JSON keys the docs read, plus the
correctness figures a benchmark measures on the way (reference agreement, coverage order).
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

from tests.shared_data import require_real_video, require_shared_data

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"


def _run(script: str, *args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    """Run ``benchmarks/<script>`` with ``args`` from the repository root; it must succeed."""
    proc = subprocess.run(
        [sys.executable, str(BENCHMARKS / script), *args],
        capture_output=True, text=True, timeout=timeout, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return proc


def test_hand_model_quick(tmp_path):
    out = tmp_path / "bench.json"
    proc = _run("hand_model.py", "--quick", "--json", str(out), timeout=120)
    assert "speedup" in proc.stdout
    data = json.loads(out.read_text())
    for key in ("speedup_vs_reference", "poses_per_s"):
        assert set(data[key]) == {"20", "100"}


def test_likelihood_diagnostics_quick(tmp_path):
    out = tmp_path / "figs.json"
    proc = _run("likelihood_diagnostics.py", "--quick", "--json", str(out))
    assert "ratio+pixels" in proc.stdout
    figs = json.loads(out.read_text())
    assert set(figs) == {"n_frames", "edge_density", "paper", "ratio+area", "ratio+pixels"}
    assert 0.01 < figs["edge_density"] < 0.5  # cluttered frames have plenty of edges
    for kind in ("pert10", "pert20"):
        cur = figs["ratio+pixels"][kind]
        assert cur["n"] > 0 and cur["win_rate"] == 1.0 and cur["median_gap"] > 0


def test_manifold_coverage_quick(tmp_path):
    shared = require_shared_data()
    out = tmp_path / "coverage.json"
    docs = tmp_path / "docs"
    proc = _run("manifold_coverage.py", "--quick", "--shared", str(shared), "--json", str(out),
                "--docs", str(docs))  # fmt: skip
    assert "to manifold (learned graph)" in proc.stdout
    res = json.loads(out.read_text())
    assert res["k"] == 8 and res["k_for_90"] == 6 and res["k_for_95"] == 8
    assert {r["method"] for r in res["rows"]} == {"kmeans", "finger_state"}
    for r in res["rows"]:
        t = r["test"]
        for key in ("basis", "manifold_learned", "manifold_complete", "subspace"):
            assert set(t[key]) == {"median", "within_5", "within_10"}
        # the union of segments is never farther than the bases, and the subspace is the floor
        assert t["subspace"]["median"] <= t["manifold_complete"]["median"]
        assert t["manifold_complete"]["median"] <= t["manifold_learned"]["median"] + 1e-12
        assert t["manifold_learned"]["median"] <= t["basis"]["median"]
    assert "speedup_vs_loop" in res["speed"]  # read by benchmarks/natural_motion_docs.py
    page = (docs / "natural_motion.md").read_text()
    assert "| k-means | 8 |" in page
    for name in ("explained_variance.png", "manifold_graph.png", "basis_configurations.png"):
        assert (docs / "images" / name).stat().st_size > 1000


def test_smc_core_quick(tmp_path):
    out = tmp_path / "bench.json"
    proc = _run("smc_core.py", "--quick", "--json", str(out))
    assert "ours/particles" in proc.stdout and "filterpy/ours" in proc.stdout
    figures = json.loads(out.read_text())
    resamplers = {"multinomial", "stratified", "systematic", "residual"}
    assert set(figures["resampler_speedup_vs_filterpy"]) == resamplers
    assert list(figures["step_ratio_vs_particles"]) == ["2000"]


def test_tracker_step_quick(tmp_path):
    out = tmp_path / "figs.json"
    proc = _run("tracker_step.py", "--quick", "--json", str(out))
    assert "steps/s" in proc.stdout
    figs = json.loads(out.read_text())
    assert set(figs["steps_per_s"]) == {"100", "300"}
    assert set(figs["speedup_vs_reference"]) == {"100", "300"}
    assert set(figs["hypotheses_per_s"]) == {"100", "300"}
    # the compiled likelihoods agree with the per-hypothesis reference
    assert figs["max_abs_loglik_diff"] < 1e-9


def test_paper_comparison_quick(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location(
        "paper_comparison_bench", BENCHMARKS / "paper_comparison.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "figures.json"
    code = mod.main(["--quick", "--json", str(out), "--out", str(tmp_path / "sweep")])
    assert code == 0
    printed = capsys.readouterr().out
    for name in mod.METHODS:
        assert f"| {name} |" in printed
    figures = json.loads(out.read_text())
    assert set(figures["table"]) == set(mod.METHODS)
    assert set(figures["speed_ratio_vs_condensation_20d"]) == set(mod.METHODS)
    assert set(figures["tracked_fraction_vs_n"]) == {"manifold_is", "condensation_kd"}
    assert all(len(v) == 2 for v in figures["tracked_fraction_vs_n"].values())
    # resumable: a second run finds every run finished
    assert mod.main(["--quick", "--out", str(tmp_path / "sweep")]) == 0
    assert "0 runs executed now" in capsys.readouterr().out


def test_real_video_quick(tmp_path):
    data = require_real_video()
    out = tmp_path / "real.json"
    proc = _run("real_video.py", "--data", str(data), "--frames", "4", "--seeds", "1",
                "--methods", "edges", "--no-docs", "--no-step", "--json", str(out),
                "--out", str(tmp_path / "runs"))  # fmt: skip
    assert "| edges |" in proc.stdout and "target edges.fps >= 5" in proc.stdout
    figs = json.loads(out.read_text())
    assert figs["frames"] == 4 and 150 < figs["hand_length_px"] < 250
    assert 0 <= figs["edges.tracked_fraction"] <= 1 and figs["edges.keypoint_error_px"] > 0
    assert figs["threshold_px"] == 0.1 * figs["hand_length_px"]


def test_robust_tracking_quick_diagnoses_lost_runs(tmp_path):
    # a loss threshold no estimate meets: every run is lost at frame 0 and diagnosed
    out = tmp_path / "robust.json"
    proc = _run("robust_tracking.py", "--quick", "--allow-fixtures", "--methods",
                "recommended,condensation_kd", "--set", "metrics.lost_run=2", "--set",
                "metrics.lost_fraction=0.001", "--json", str(out),
                "--out", str(tmp_path / "sweep"))  # fmt: skip
    assert "| recommended |" in proc.stdout and "Verdicts:" in proc.stdout
    figs = json.loads(out.read_text())
    (diag,) = figs["loss_diagnosis"]  # only recommended's lost run, the default --diagnose
    assert (diag["method"], diag["lost_at"], diag["frames"]) == ("recommended", 0, [0, 1])
    assert diag["verdict"] in ("search", "prior", "representation", "image")
    # over two frames a median is the mean, so the image and prior shares add up to the target
    gaps = diag["median_image_gap"] + diag["median_prior_gap"] - diag["median_target_gap"]
    assert abs(gaps) < 1e-6 * max(1.0, abs(diag["median_target_gap"]))
