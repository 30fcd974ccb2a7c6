"""Smoke test: the hand-model benchmark runs (--quick) and writes the documented JSON keys."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_hand_model_benchmark_quick(tmp_path):
    out = tmp_path / "bench.json"
    res = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "hand_model.py"), "--quick", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert "speedup" in res.stdout
    data = json.loads(out.read_text())
    for key in ("speedup_vs_reference", "poses_per_s"):
        assert set(data[key]) == {"20", "100"}
        assert all(v > 0 for v in data[key].values())
    # even the smoke run must show the vectorised path ahead of the per-pose loop
    assert data["speedup_vs_reference"]["100"] > 2
