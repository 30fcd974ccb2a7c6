"""The paper-comparison driver's smoke run (--quick): a table, the curves and the JSON."""

import importlib.util
import json
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "paper_comparison.py"


def test_quick_run_writes_the_figures(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("paper_comparison_bench", BENCH)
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
    assert figures["speed_ratio_vs_condensation_20d"]["condensation_20d"] == 1.0
    assert set(figures["tracked_fraction_vs_n"]) == {"manifold_is", "condensation_kd"}
    assert all(len(v) == 2 for v in figures["tracked_fraction_vs_n"].values())
    # resumable: a second run finds every run finished
    assert mod.main(["--quick", "--out", str(tmp_path / "sweep")]) == 0
    assert "0 runs executed now" in capsys.readouterr().out
