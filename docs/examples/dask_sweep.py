"""Tutorial 6: a sweep on a Dask cluster.

The sweep is the product of methods x grid values x seeds of an experiment file. Here: the
two trackers of tutorial 1 at several N on a local Dask cluster of two worker processes
(``--executor dask`` without ``--address`` starts a LocalCluster). ``HANDSMC_DOCS_QUICK=1``
sweeps a few frames at small N.
"""

import json
import os
from pathlib import Path

from experiments.cli import main

QUICK = os.environ.get("HANDSMC_DOCS_QUICK") == "1"
CONFIG = str(Path(__file__).with_name("swap_proposal.yaml"))
FRAMES = ["--set", "sequence.n_frames=4"] if QUICK else ["--set", "sequence.n_frames=60"]
GRID_N = "n_particles=10,20" if QUICK else "n_particles=50,100,200,400"


# --8<-- [start:sweep]
def sweep_on_dask() -> list[str]:
    """The sweep on a 2-worker LocalCluster; returns the command line it ran."""
    # handsmc sweep docs/examples/swap_proposal.yaml --grid n_particles=50,100,200,400 \
    #     --grid seed=0,1 --executor dask --workers 2 --out sweeps/n_particles
    sweep = ["sweep", CONFIG, "--grid", GRID_N, "--grid", "seed=0,1", "--quiet", *FRAMES]
    dask = ["--out", "sweeps/n_particles", "--executor", "dask", "--workers", "2"]
    assert main([*sweep, *dask]) == 0

    summary = json.loads(Path("sweeps/n_particles/summary.json").read_text())
    print(summary["runs"], "runs,", summary["failed"], "failed:", sorted(summary["groups"]))

    # Again: every run is found finished (keyed by its resolved config's hash) and skipped.
    assert main([*sweep, *dask]) == 0
    return sweep


# --8<-- [end:sweep]


# --8<-- [start:same]
def same_on_local_pool(sweep: list[str]) -> None:
    """The local process pool gives bit-identical results: a run depends on its config alone."""
    assert main([*sweep, "--out", "sweeps/local", "--executor", "local", "--workers", "2"]) == 0
    on_dask = sorted(Path("sweeps/n_particles/runs").glob("*/frames.csv"))
    on_pool = sorted(Path("sweeps/local/runs").glob("*/frames.csv"))
    assert [p.parent.name for p in on_dask] == [p.parent.name for p in on_pool]
    assert all(a.read_bytes() == b.read_bytes() for a, b in zip(on_dask, on_pool, strict=True))
    print(len(on_dask), "runs, identical on Dask and on the local pool")


if __name__ == "__main__":  # required: Dask and process pools start fresh interpreters
    work = Path("tutorial-output") / "dask_sweep"  # everything written goes there
    work.mkdir(parents=True, exist_ok=True)
    os.chdir(work)
    same_on_local_pool(sweep_on_dask())
# --8<-- [end:same]
