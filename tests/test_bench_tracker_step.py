"""Smoke test of benchmarks/tracker_step.py --quick."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_tracker_step_benchmark_quick(tmp_path):
    out = tmp_path / "figs.json"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "tracker_step.py"), "--quick", "--json",
         str(out)],
        capture_output=True, text=True, timeout=300, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "steps/s" in proc.stdout
    figs = json.loads(out.read_text())
    assert set(figs["steps_per_s"]) == {"100", "300"}
    assert all(v > 0 for v in figs["steps_per_s"].values())
    assert all(v > 1 for v in figs["speedup_vs_reference"].values())
    assert figs["max_abs_loglik_diff"] < 1e-9
    assert set(figs["hypotheses_per_s"]) == {"100", "300"}
    assert all(v > 0 for v in figs["hypotheses_per_s"].values())
