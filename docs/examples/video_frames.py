"""Tutorial 5: run on your own video frames (``sequence.source: frames``).

To have frames with a known truth, the script first renders the shipped test-subject
recording to PNG files with ``handsmc render``; with your own camera you start at step 2.
``HANDSMC_DOCS_QUICK=1`` tracks 5 frames with 20 particles.
"""

# ruff: noqa: E402 - each tutorial section imports what it shows, where it shows it

import os
import shutil
from pathlib import Path

QUICK = os.environ.get("HANDSMC_DOCS_QUICK") == "1"
N_FRAMES = 5 if QUICK else 60

# Everything the script writes goes to tutorial-output/video_frames/ under the current folder.
WORK = Path("tutorial-output") / Path(__file__).stem
WORK.mkdir(parents=True, exist_ok=True)
os.chdir(WORK)

from experiments.cli import main
from experiments.loading import resolve_package_path

# --8<-- [start:frames]
# 1. Frames to track. Here: `handsmc render` of a recorded trajectory, one PNG per frame.
trajectory = resolve_package_path("package://hand/data/trajectories/s6_harness_tied_t1.csv")
assert (
    main(
        [
            "render",
            str(trajectory),
            "--out",
            "rendered",
            "--png",
            "--set",
            f"sequence.n_frames={N_FRAMES}",
            "--set",
            "sequence.render.drift_px=0",
        ]
    )
    == 0
)
Path("frames").mkdir(exist_ok=True)
for png in sorted(Path("rendered").glob("frame_*.png")):
    shutil.copy(png, Path("frames") / png.name)  # only the frames: no other images there
# --8<-- [end:frames]

# --8<-- [start:run]
# 2. The experiment file names the folder, the first frame's state and (optionally) the truth.
shutil.copy(Path(__file__).with_name("video_frames.yaml"), "video_frames.yaml")
# quick mode (the test suite): few frames and particles, no plots or animation
quick_settings = [
    f"sequence.n_frames={N_FRAMES}",
    "methods.*.n_particles=20",
    "output.animation=false",
    "output.plots=false",
]
quick = [arg for kv in quick_settings for arg in ("--set", kv)] if QUICK else []
assert (
    main(["run", "video_frames.yaml", "--out", "runs/video", "--quiet", "--overwrite", *quick]) == 0
)

# 3. The estimate, frame by frame (joint angles in degrees, translation in pixels).
header, *rows = Path("runs/video/manifold_is/frames.csv").read_text().splitlines()
columns = header.split(",")
first = dict(zip(columns, rows[0].split(","), strict=True))
print(
    len(rows),
    "frames; first frame: tx",
    first["est_tx"],
    "index_mcp",
    first["est_index_mcp"],
    "joint error",
    first["joint_error_deg"],
)
# --8<-- [end:run]
assert len(rows) == N_FRAMES
