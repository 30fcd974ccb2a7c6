"""Memory of ``handsmc demo`` and of one run as the number of frames grows.

(a) ``handsmc demo`` (5 methods x 300 frames, 2 worker processes) under a sampler that reads
    every 0.25 s the resident memory of the whole process tree (psutil): the peak of
    the summed PSS (proportional set size: pages shared by the forked workers, such as the
    sequence they inherit, count once) and, for comparison, of the summed RSS (shared pages
    counted in every process), and the largest single process.
(b) One run (``manifold_is`` of the demo, in this process): resident memory after each
    frame. The sequence (frames, observations) is loaded before the first frame; what a run
    adds per frame is its outputs (a few numbers) only, because each frame's memo
    (``observation.cache``) is dropped after its step and the edge term's per-frame table
    is scratch space re-used from frame to frame. Reported: RSS after frame 10 and after
    the last frame, and the slope over the last 200 frames (kB per frame).

Usage::

    python benchmarks/demo_memory.py [--skip-demo] [--json PATH]

Measured on 2 shared cores (numpy 2.4, numba 0.68), the same day: before = commit 4737929
(the numpy likelihood: a full ``(n_orient, H, W)`` response table, 9.8 MB, memoised in
every observation a run touched, plus float64 grey frames), after = this version::

    python benchmarks/demo_memory.py           # after
    mkdir before && git archive 4737929 | tar -x -C before
    cp benchmarks/demo_memory.py before/benchmarks/
    (cd before && PYTHONPATH=. python benchmarks/demo_memory.py)        # before

=================================================  =========  =========
figure                                             before     after
=================================================  =========  =========
demo: peak summed PSS of the process tree          6914 MiB   552 MiB
demo: peak summed RSS (shared pages repeated)      7704 MiB   1185 MiB
demo: largest process (parent or a worker)         3638 MiB   626 MiB
demo: wall time                                    135 s      54 s
one run (manifold_is, N = 100): RSS after frame 10  446 MiB    451 MiB
one run: RSS after frame 300                       812 MiB    454 MiB
one run: growth per frame over the last 200        1294 kB    0.2 kB
=================================================  =========  =========

What is left is the sequence (a 300-frame 320x240 sequence holds 66 MB of RGB frames, 44 MB
of edge and silhouette maps and 88 MB of float32 grey frames; forked workers share the
parent's copy) and each process's libraries (numpy, scipy, scikit-image, matplotlib and
numba's compiled kernels, ~250 MB).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil


def _tree(pid: int) -> list[psutil.Process]:
    """The process and its descendants (psutil), those still alive."""
    try:
        root = psutil.Process(pid)
        return [root, *root.children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _memory(procs: list[psutil.Process]) -> tuple[list[int], list[int]]:
    """Resident and proportional set sizes (bytes) of the processes still alive."""
    rss, pss = [], []
    for p in procs:
        try:
            full = p.memory_full_info()
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
        rss.append(full.rss)
        pss.append(getattr(full, "pss", full.rss))
    return rss, pss


def demo_memory(out_dir: Path) -> dict:
    """Run ``handsmc demo`` and sample its process tree's memory."""
    cmd = [sys.executable, "-m", "experiments.cli", "demo", "--out", str(out_dir), "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    pss = rss = single = 0
    while proc.poll() is None:
        r, ps = _memory(_tree(proc.pid))
        if r:
            pss, rss, single = max(pss, sum(ps)), max(rss, sum(r)), max(single, max(r))
        time.sleep(0.25)
    if proc.returncode:
        raise SystemExit(f"handsmc demo failed ({proc.returncode})")
    mib = 1.0 / 2**20
    return {"peak_pss_mib": pss * mib, "peak_rss_sum_mib": rss * mib,
            "largest_process_mib": single * mib, "wall_s": time.perf_counter() - t0}  # fmt: skip


def run_growth() -> dict:
    """Resident memory after every frame of one demo run (in this process)."""
    from experiments.loading import load_config, select_methods
    from experiments.runner import run_single

    cfg = select_methods(load_config("demo", []), ["manifold_is"])
    rss = []
    me = psutil.Process()
    run_single(cfg, on_frame=lambda t, n: rss.append(me.memory_info().rss / 1024))
    tail = rss[-200:]
    slope = (tail[-1] - tail[0]) / max(len(tail) - 1, 1)
    return {"frames": len(rss), "rss_after_10_mib": rss[9] / 1024,
            "rss_after_last_mib": rss[-1] / 1024, "growth_kb_per_frame": slope}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--skip-demo", action="store_true", help="only the one-run growth")
    ap.add_argument("--json", type=Path, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    figs: dict = {}
    if not args.skip_demo:
        with tempfile.TemporaryDirectory() as tmp:
            figs["demo"] = demo_memory(Path(tmp) / "demo")
        d = figs["demo"]
        print(f"handsmc demo: peak PSS {d['peak_pss_mib']:.0f} MiB (summed RSS "
              f"{d['peak_rss_sum_mib']:.0f}, largest process {d['largest_process_mib']:.0f}), "
              f"{d['wall_s']:.0f} s")  # fmt: skip
    figs["run"] = g = run_growth()
    print(f"one run, {g['frames']} frames: RSS {g['rss_after_10_mib']:.0f} MiB after frame 10, "
          f"{g['rss_after_last_mib']:.0f} MiB after the last; "
          f"{g['growth_kb_per_frame']:.1f} kB per frame over the last 200")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps(figs, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
