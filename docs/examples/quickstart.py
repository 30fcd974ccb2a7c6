"""Quickstart: run ``handsmc demo`` and read its report from Python.

``python docs/examples/quickstart.py`` runs the full demo (a few minutes on 2 cores); with
``HANDSMC_DOCS_QUICK=1`` it runs 6 frames with 20 particles per method (the test suite does).
"""

import json
import os
from pathlib import Path

from experiments.cli import main

QUICK = os.environ.get("HANDSMC_DOCS_QUICK") == "1"
quick = ["--set", "sequence.n_frames=6", "--set", "methods.*.n_particles=20"] if QUICK else []

# Everything the script writes goes to tutorial-output/quickstart/ under the current folder.
WORK = Path("tutorial-output") / Path(__file__).stem
WORK.mkdir(parents=True, exist_ok=True)
os.chdir(WORK)

# --8<-- [start:demo]
# The same as `handsmc demo --out handsmc-demo --overwrite` (--overwrite: running again
# replaces the results; without it a folder that already holds results is refused).
status = main(["demo", "--out", "handsmc-demo", "--quiet", "--overwrite", *quick])
assert status == 0

out = Path("handsmc-demo")
summary = json.loads((out / "summary.json").read_text())
for name, method in summary["methods"].items():
    agg = method["aggregate"]  # over the seeds; method["per_seed"]["0"] has one seed's figures
    print(
        f"{name:18s} N={agg['n_particles']:5d}  tracked {agg['tracked_fraction']:6.1%}  "
        f"joint error {agg['mean_joint_error_deg']:5.2f} deg  {agg['fps']:6.1f} frames/s"
    )

# Per-frame figures of one method: a CSV with a header.
header, *rows = (out / "manifold_is" / "frames.csv").read_text().splitlines()
print(header.split(",")[:8], len(rows), "frames")
# --8<-- [end:demo]

assert (out / "report.md").is_file() and (out / "config.yaml").is_file()
assert set(summary["methods"]) == {
    "random_search_20d",
    "random_search_kd",
    "condensation_20d",
    "condensation_kd",
    "manifold_is",
    "recommended",
}
