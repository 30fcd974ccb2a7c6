"""Shared fixtures: a tiny trajectory and a tiny experiment file (fast to run)."""

import textwrap

import numpy as np
import pytest

from hand.model.cardboard import named_pose
from hand.model.joints import JOINT_NAMES


def write_trajectory(path, n_frames=5, columns=JOINT_NAMES):
    """Open hand closing half-way to a fist, as a trajectory CSV."""
    a, b = named_pose("open"), named_pose("fist")
    s = np.linspace(0.0, 0.5, n_frames)[:, None]
    angles = (1 - s) * a + s * b
    lines = [",".join(columns)] + [",".join(f"{v:.3f}" for v in row) for row in angles]
    path.write_text("\n".join(lines) + "\n")
    return path


TINY = textwrap.dedent(
    """\
    name: tiny
    object: {kind: hand, hand_length: 80}
    sequence:
      source: trajectory
      path: motion.csv
      render: {width: 120, height: 110, clutter: 10, drift_px: 0.5, supersample: 1}
    seeds: [0]
    output: {animation_frames: 5}
    methods:
      - name: cond
        state_space: joint
        prior: {name: gaussian_ax, params: {sigma_deg: 2.0, sigma_translation_px: 1.0}}
        likelihood: {name: edge_silhouette, params: {edge_weight: 0.2, silhouette_weight: 0.2}}
        n_particles: 16
        ess_threshold: 1.0
      - name: man
        state_space: config
        prior: gaussian_ax
        proposal: {name: manifold, params: {sigma: 0.1}}
        likelihood: {name: edge_silhouette, params: {edge_weight: 0.2, silhouette_weight: 0.2}}
        weighting: marginal
        n_particles: 8
    """
)


@pytest.fixture
def tiny_dir(tmp_path):
    """A folder with motion.csv (5 frames) and tiny.yaml (two methods, few particles)."""
    write_trajectory(tmp_path / "motion.csv")
    (tmp_path / "tiny.yaml").write_text(TINY)
    return tmp_path
