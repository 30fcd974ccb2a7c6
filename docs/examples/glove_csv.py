"""Tutorial 3: learn a configuration space from your own glove CSV.

The script first writes three "recordings" in a foreign format (the kind a glove's logger
produces: its own column names, radians, flexion negative, a millisecond time stamp, rows
repeated when the glove is slower than the logger). With your own files, start at step 2.
``HANDSMC_DOCS_QUICK=1`` uses short recordings and fewer bases.
"""

# ruff: noqa: E402 - each tutorial section imports what it shows, where it shows it

import os
from pathlib import Path

import numpy as np

QUICK = os.environ.get("HANDSMC_DOCS_QUICK") == "1"
SECONDS = 8 if QUICK else 60
N_BASES = 8 if QUICK else 20

# Everything the script writes goes to tutorial-output/glove_csv/ under the current folder.
WORK = Path("tutorial-output") / Path(__file__).stem
WORK.mkdir(parents=True, exist_ok=True)
os.chdir(WORK)

from hand.model.joints import JOINT_NAMES
from hand.motion.natural_motion import NaturalMotionModel
from hand.motion.synthetic import generate_natural_motion

# --8<-- [start:write]
# 1. Three recordings in the glove's own format (stand-ins for your files).
rng = np.random.default_rng(0)
glove_names = {name: "".join(part.title() for part in name.split("_")) for name in JOINT_NAMES}
flexion = [n for n in JOINT_NAMES if not n.endswith("_abd")]  # flexion joints, thumb rotation
paths = []
for k in range(3):
    motion = generate_natural_motion(NaturalMotionModel.default(), SECONDS * 90, rng, rate_hz=90)
    raw = np.radians(motion.angles)
    raw[:, [JOINT_NAMES.index(n) for n in flexion]] *= -1  # this glove: flexion negative
    raw = raw[np.arange(len(raw)) // 3 * 3]  # glove at 30 Hz, logger at 90 Hz: rows repeat
    t_ms = np.arange(len(raw)) * 1000.0 / 90
    header = "t_ms," + ",".join(glove_names[n] for n in JOINT_NAMES)
    paths.append(f"my_glove_{k}.csv")
    np.savetxt(paths[-1], np.c_[t_ms, raw], delimiter=",", header=header, comments="", fmt="%.6f")
print(open(paths[0]).readline()[:80], "...")
# --8<-- [end:write]

# --8<-- [start:learn]
from hand.motion.glove_cleaning import clean_trajectory
from hand.motion.natural_motion import learn
from hand.motion.trajectory import CsvFormat, load_csv_trajectory

# 2. Declare the file format once: column names, units, signs, the time column.
fmt = CsvFormat(
    columns={name: glove_names[name] for name in JOINT_NAMES},  # joint -> CSV header
    units="rad",
    flexion_sign=-1,  # flexion (and thumb rotation) negative in the file
    time_column="t_ms",
    time_scale=1e-3,  # milliseconds -> seconds
)
trajectories = []
for path in paths:
    raw = load_csv_trajectory(path, fmt)  # degrees, flexion positive, JOINT_NAMES order
    # 3. Clean: drop repeated rows, clip to the joint limits, resample at 30 Hz; counted.
    clean, report = clean_trajectory(raw, rate_hz=30.0, limits="clip")
    print(path, raw.angles.shape, "->", clean.angles.shape, f"({report.n_repeated_rows} repeats)")
    trajectories.append(clean)

# 4. Learn: PCA to 95 % explained variance, k-means bases, the graph of observed transitions.
model = learn(trajectories, rng=np.random.default_rng(0), variance=0.95, n_bases=N_BASES)
print(model, "explained variance", model.explained_variance_ratio.sum().round(3))
model.save("my_model.json")
assert NaturalMotionModel.load("my_model.json").n_components == model.n_components
# --8<-- [end:learn]
# The declared format undoes the glove's conventions exactly (the last file, row by row).
every = np.arange(len(motion.angles)) // 3 * 3
assert np.allclose(load_csv_trajectory(paths[-1], fmt).angles, motion.angles[every], atol=1e-3)

# --8<-- [start:use]
# 5. Use it: any experiment takes the file as its configuration-space model.
from pathlib import Path

from experiments.cli import main

config = Path(__file__).with_name("swap_proposal.yaml")
# quick mode (the test suite): few frames and particles, no plots or animation
quick_settings = [
    "sequence.n_frames=5",
    "methods.*.n_particles=20",
    "output.animation=false",
    "output.plots=false",
]
quick = [arg for kv in quick_settings for arg in ("--set", kv)] if QUICK else []
assert (
    main(
        [
            "run",
            str(config),
            "--out",
            "runs/my_model",
            "--quiet",
            "--overwrite",
            "--set",
            "motion_model.source=file",
            "--set",
            "motion_model.path=my_model.json",
            *quick,
        ]
    )
    == 0
)
# --8<-- [end:use]
