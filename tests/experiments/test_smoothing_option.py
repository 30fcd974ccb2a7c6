"""methods[i].smoother: smoothed joint angles beside the filtered ones, off by default."""

import numpy as np
import pytest

from experiments.config import ExperimentConfig
from experiments.errors import ExperimentError
from experiments.experiment import run_experiment
from experiments.io import parse_csv, read_json
from experiments.loading import config_hash, load_config
from experiments.runner import run_single
from experiments.sequences import read_trajectory
from experiments.sweep import expand_runs
from hand.model.joints import JOINT_NAMES

QUIET = ["output.plots=false", "output.animation=false", "methods[1].n_particles=4"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from .conftest import TINY, write_trajectory

    d = tmp_path_factory.mktemp("smooth")
    write_trajectory(d / "motion.csv", n_frames=6)
    (d / "tiny.yaml").write_text(TINY)
    plain = load_config(d / "tiny.yaml", QUIET)
    smooth = load_config(d / "tiny.yaml", [*QUIET, "methods[0].smoother.n_trajectories=16"])
    a = run_experiment(plain, d / "plain", progress=False)
    b = run_experiment(smooth, d / "smooth", progress=False)
    return d, plain, smooth, a, b


def test_off_by_default_and_the_hash_of_old_configs_is_kept(runs):
    _, plain, smooth, _, _ = runs
    assert all(m.smoother is None for m in plain.methods)
    assert smooth.methods[0].smoother.n_trajectories == 16
    assert smooth.methods[0].smoother.lag is None
    data = plain.model_dump(mode="json")
    for m in data["methods"]:
        del m["smoother"]  # a config written before the option existed
    assert config_hash(data) == config_hash(plain)
    assert config_hash(smooth) != config_hash(plain)


def test_smoothed_estimates_are_written_beside_the_filtered_ones(runs):
    d, _, _, _, _ = runs
    plain = parse_csv((d / "plain" / "cond" / "frames.csv").read_text())
    smooth = parse_csv((d / "smooth" / "cond" / "frames.csv").read_text())
    # the filtered results do not change
    for key, col in plain.items():
        np.testing.assert_array_equal(smooth[key], col, err_msg=key)
    assert {"smoothed_joint_error_deg", "smoothed_tip_error_px", "smoothed_thumb_mcp"} <= set(
        smooth
    )
    assert not any(k.startswith("smoothed_") for k in plain)
    assert np.isfinite(smooth["smoothed_tip_error_px"]).all()
    assert not np.array_equal(smooth["smoothed_thumb_mcp"], smooth["est_thumb_mcp"])
    # the smoothed trajectory reads back as a trajectory
    angles = read_trajectory(d / "smooth" / "cond" / "smoothed_trajectory_seed0.csv",
                             JOINT_NAMES)  # fmt: skip
    np.testing.assert_array_equal(
        angles, np.stack([smooth[f"smoothed_{j}"] for j in JOINT_NAMES], axis=1)
    )
    assert not (d / "smooth" / "man" / "smoothed_trajectory_seed0.csv").exists()
    assert not (d / "plain" / "cond" / "smoothed_trajectory_seed0.csv").exists()


def test_the_report_shows_both_errors(runs):
    d, _, _, _, b = runs
    report = (d / "smooth" / "report.md").read_text()
    assert "Smoothed estimates" in report and "joint err smoothed (deg)" in report
    assert "| cond | backward simulation, M = 16 |" in report
    assert "Smoothed estimates" in b.table
    agg = read_json(d / "smooth" / "summary.json")["methods"]["cond"]["aggregate"]
    assert agg["smoothed_mean_tip_error_px"] is not None and agg["mean_tip_error_px"] is not None
    assert "Smoothed" not in (d / "plain" / "report.md").read_text()


def test_fixed_lag_and_a_prior_that_cannot_be_smoothed(runs):
    d, _, _, _, _ = runs
    cfg = load_config(d / "tiny.yaml", [*QUIET, "methods[0].smoother.lag=1",
                                        "methods[0].smoother.n_trajectories=8"])  # fmt: skip
    one = expand_runs(cfg)[0].config
    res = run_single(ExperimentConfig.model_validate(one))
    smoothed = res.frames.smoothed
    assert smoothed is not None and smoothed.description == "fixed lag L = 1, M = 8"
    assert smoothed.angles.shape == res.frames.estimate_angles.shape
    bad = load_config(d / "tiny.yaml", [*QUIET, "methods[0].prior=random_search",
                                        "methods[0].smoother.n_trajectories=8"])  # fmt: skip
    with pytest.raises(ExperimentError, match="method 'cond': smoother: prior 'random_search'"):
        run_single(ExperimentConfig.model_validate(expand_runs(bad)[0].config))


def test_smoother_settings_are_checked(runs):
    from experiments.errors import ConfigError

    d = runs[0]
    with pytest.raises(ConfigError, match=r"methods\[0\]\.smoother\.lag"):
        load_config(d / "tiny.yaml", ["methods[0].smoother.lag=-1"])
    with pytest.raises(ConfigError, match=r"methods\[0\]\.smoother\.n_trajectoriez"):
        load_config(d / "tiny.yaml", ["methods[0].smoother.n_trajectoriez=3"])
