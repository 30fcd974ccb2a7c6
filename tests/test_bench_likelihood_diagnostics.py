"""Smoke test of benchmarks/likelihood_diagnostics.py --quick."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_likelihood_diagnostics_quick(tmp_path):
    out = tmp_path / "figs.json"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "likelihood_diagnostics.py"), "--quick",
         "--json", str(out)],
        capture_output=True, text=True, timeout=300, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "ratio+pixels" in proc.stdout
    figs = json.loads(out.read_text())
    assert set(figs) == {"n_frames", "edge_density", "paper", "ratio+area", "ratio+pixels"}
    assert 0.01 < figs["edge_density"] < 0.5  # cluttered frames have plenty of edges
    for kind in ("pert10", "pert20"):
        cur = figs["ratio+pixels"][kind]
        assert cur["n"] > 0 and cur["win_rate"] == 1.0 and cur["median_gap"] > 0
