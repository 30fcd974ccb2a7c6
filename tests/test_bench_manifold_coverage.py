"""Smoke run of benchmarks/manifold_coverage.py --quick (needs the shared glove data)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from tests.shared_data import require_shared_data

ROOT = Path(__file__).resolve().parents[1]


def test_manifold_coverage_quick(tmp_path):
    shared = require_shared_data()
    out = tmp_path / "coverage.json"
    docs = tmp_path / "docs"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "manifold_coverage.py"), "--quick",
         "--shared", str(shared), "--json", str(out), "--docs", str(docs)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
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
    assert res["speed"]["speedup_vs_loop"] > 0
    page = (docs / "natural_motion.md").read_text()
    assert "| k-means | 8 |" in page
    for name in ("explained_variance.png", "manifold_graph.png", "basis_configurations.png"):
        assert (docs / "images" / name).stat().st_size > 1000
