"""Smoke test: benchmarks/smc_core.py --quick runs and writes the documented JSON keys."""

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "smc_core.py"


def test_quick_benchmark_writes_the_issue_keys(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "ours/particles" in proc.stdout and "filterpy/ours" in proc.stdout
    figures = json.loads(out.read_text())
    assert set(figures["resampler_speedup_vs_filterpy"]) == {
        "multinomial",
        "stratified",
        "systematic",
        "residual",
    }
    for by_n in figures["resampler_speedup_vs_filterpy"].values():
        assert all(v > 0 for v in by_n.values())
    ratios = figures["step_ratio_vs_particles"]
    assert list(ratios) == ["2000"]
    if figures["particles_available"]:
        assert ratios["2000"] > 0
