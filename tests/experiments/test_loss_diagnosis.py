"""experiments.loss_diagnosis: the target at the truth against a lost run's estimate."""

import numpy as np
import pytest

from experiments.cli import main
from experiments.errors import ExperimentError
from experiments.experiment import run_experiment
from experiments.loading import load_config
from experiments.loss_diagnosis import diagnose_folder, diagnose_loss, format_diagnoses, verdict
from experiments.scene import build_scene
from experiments.sweep import run_sweep

QUIET = ["output.plots=false", "output.animation=false", "metrics.lost_run=3"]


def _truth(scene):
    return scene.sequence.truth_angles.copy(), scene.sequence.truth_pose.copy()


def test_the_truth_against_itself_has_no_gap(tiny_dir):
    cfg = load_config(tiny_dir / "tiny.yaml", QUIET)
    scene = build_scene(cfg)
    d = diagnose_loss(cfg, "cond", 0, *_truth(scene), lost_at=1, scene=scene)
    assert d.frames.tolist() == [1, 2, 3]
    for gap in (d.target_gap, d.image_gap, d.exact_image_gap, d.prior_gap):
        np.testing.assert_array_equal(gap, 0.0)


def test_an_estimate_shifted_off_the_hand_is_a_search_failure(tiny_dir):
    cfg = load_config(tiny_dir / "tiny.yaml", QUIET)
    scene = build_scene(cfg)
    angles, pose = _truth(scene)
    pose[:, 0] += 25.0  # the whole hand a third of its length to the side
    d = diagnose_loss(cfg, "cond", 0, angles, pose, lost_at=0, scene=scene)
    assert np.all(d.target_gap > 0) and d.verdict == "search"
    # joint space, no potentials: the image terms are the whole target, exactly
    np.testing.assert_array_equal(d.image_gap, d.target_gap)
    np.testing.assert_array_equal(d.exact_image_gap, d.image_gap)


def test_the_prior_moves_the_target_and_not_the_image_terms(tiny_dir):
    base = load_config(tiny_dir / "tiny.yaml", QUIET)
    scene = build_scene(base)
    angles, pose = _truth(scene)
    angles[:, 4] += 30.0  # index MCP: a different, still anatomical-looking finger
    plain = diagnose_loss(base, "cond", 0, angles, pose, lost_at=0, scene=scene)
    cfg = load_config(
        tiny_dir / "tiny.yaml", [*QUIET, "methods.cond.likelihood.params.natural_prior=50"]
    )
    strong = diagnose_loss(cfg, "cond", 0, angles, pose, lost_at=0, scene=scene)
    np.testing.assert_allclose(strong.image_gap, plain.image_gap, rtol=1e-12)
    np.testing.assert_array_equal(plain.prior_gap, 0.0)
    assert np.all(strong.prior_gap != 0.0)
    np.testing.assert_allclose(strong.target_gap, strong.image_gap + strong.prior_gap)


def test_an_adaptive_prior_is_replayed_on_the_run_s_estimates(tiny_dir):
    # the adaptive prior of frame t has seen the estimates of frames 0..t-1: diagnose must
    # score frame t with that prior, not the shared one
    sets = [*QUIET, "methods.cond.likelihood.params.natural_prior=50"]
    cfg = load_config(tiny_dir / "tiny.yaml", sets)
    adapt = load_config(
        tiny_dir / "tiny.yaml",
        [*sets, "methods.cond.likelihood.params.natural_prior_adapt=0.5",
         "methods.cond.likelihood.params.natural_prior_adapt_frames=1"],
    )  # fmt: skip
    scene = build_scene(cfg)
    angles, pose = _truth(scene)
    angles[:, 4] += 30.0
    shared = diagnose_loss(cfg, "cond", 0, angles, pose, lost_at=2, scene=scene)
    adapted = diagnose_loss(adapt, "cond", 0, angles, pose, lost_at=2, scene=scene)
    np.testing.assert_allclose(adapted.image_gap, shared.image_gap, rtol=1e-12)
    # by hand: after m frames the mean moves s of the way to the estimates' mean, the
    # covariance scales by c; the prior gap is 50 (log N(truth) - log N(estimate))
    from hand.tracking.adaptive_prior import adaptation_factors
    from hand.tracking.natural_prior import ppca_covariance

    mu, cov = ppca_covariance(scene.motion_model)
    for i, t in enumerate(adapted.frames):
        s, c = adaptation_factors(0.5, float(t))
        mean = mu + s * (angles[:t].mean(0) - mu) if t else mu
        prec = np.linalg.inv(c * cov)
        quad = [(x - mean) @ prec @ (x - mean) for x in (scene.sequence.truth_angles[t], angles[t])]
        np.testing.assert_allclose(adapted.prior_gap[i], -25.0 * (quad[0] - quad[1]), rtol=1e-8)
    assert not np.allclose(adapted.prior_gap, shared.prior_gap)


def test_the_configuration_space_scores_the_projected_truth(tiny_dir):
    cfg = load_config(tiny_dir / "tiny.yaml", QUIET)
    scene = build_scene(cfg)
    angles, pose = _truth(scene)
    angles[:, 8] += 20.0
    d = diagnose_loss(cfg, "man", 0, angles, pose, lost_at=0, scene=scene)
    # the estimate is projected too, but the truth's projection is not the exact truth
    assert not np.allclose(d.image_gap, d.exact_image_gap)


def test_verdicts_follow_the_medians():
    pos, neg = np.array([2.0, 3.0, -1.0]), np.array([-2.0, -3.0, 1.0])
    assert verdict(pos, neg, neg) == "search"
    assert verdict(neg, pos, neg) == "prior"
    assert verdict(neg, neg, pos) == "representation"
    assert verdict(neg, neg, neg) == "image"
    assert verdict(np.zeros(2), np.zeros(2), np.zeros(2)) == "image"  # ties are not wins


def test_bad_input_is_named(tiny_dir, tmp_path):
    cfg = load_config(tiny_dir / "tiny.yaml", QUIET)
    scene = build_scene(cfg)
    with pytest.raises(ExperimentError, match="no method 'nope'"):
        diagnose_loss(cfg, "nope", 0, *_truth(scene), lost_at=0, scene=scene)
    with pytest.raises(ExperimentError, match="lost_at 9 outside the 5 frames"):
        diagnose_loss(cfg, "cond", 0, *_truth(scene), lost_at=9, scene=scene)
    with pytest.raises(ExperimentError, match="config.yaml does not exist"):
        diagnose_folder(tmp_path / "missing")


# a loss threshold no estimate meets: every run is lost at frame 0
LOSE = [*QUIET, "metrics.lost_fraction=0.0001", "metrics.lost_run=2", "seeds=[0, 1]"]


def test_a_run_folder_is_diagnosed_per_method_and_seed(tiny_dir, tmp_path, capsys):
    cfg = load_config(tiny_dir / "tiny.yaml", LOSE)
    res = run_experiment(cfg, tmp_path / "out", progress=False)
    found = diagnose_folder(tmp_path / "out")
    assert [(d.method, d.seed, d.lost_at) for d in found] == [
        ("cond", 0, 0), ("cond", 1, 0), ("man", 0, 0), ("man", 1, 0),
    ]  # fmt: skip
    # the estimate read back from frames.csv is the run's own
    (rec,) = [r for r in res.records if (r.method, r.seed) == ("man", 1)]
    f = rec.frames
    direct = diagnose_loss(cfg, "man", 1, f.estimate_angles, f.estimate_pose, 0)
    np.testing.assert_allclose(found[3].target_gap, direct.target_gap, rtol=1e-9)
    assert [d.method for d in diagnose_folder(tmp_path / "out", ["cond"])] == ["cond", "cond"]
    assert main(["diagnose", str(tmp_path / "out"), "--methods", "man"]) == 0
    printed = capsys.readouterr().out
    assert printed.count("| man | motion |") == 2 and "Verdicts:" in printed
    assert printed.count("\n| ") == 3  # the header and the two runs
    with pytest.raises(ExperimentError, match="no method 'nope'"):
        diagnose_folder(tmp_path / "out", ["nope"])
    cond = tmp_path / "out" / "cond" / "frames.csv"
    header, *rows = cond.read_text().splitlines()
    cut = header.split(",").index("tip_error_px")
    cond.write_text("\n".join(",".join(r.split(",")[:cut] + r.split(",")[cut + 1 :])
                              for r in [header, *rows]) + "\n")  # fmt: skip
    with pytest.raises(ExperimentError, match="cond/frames.csv lacks the column 'tip_error_px'"):
        diagnose_folder(tmp_path / "out", ["cond"])
    (tmp_path / "out" / "man" / "frames.csv").unlink()
    assert main(["diagnose", str(tmp_path / "out"), "--methods", "man"]) == 2
    assert "man/frames.csv does not exist" in capsys.readouterr().err


def test_a_run_that_holds_has_nothing_to_diagnose(tiny_dir, tmp_path, capsys):
    # 5 frames cannot hold the 10 bad frames in a row that a loss needs
    cfg = load_config(tiny_dir / "tiny.yaml", [*QUIET, "metrics.lost_run=10"])
    run_experiment(cfg, tmp_path / "out", progress=False)
    assert diagnose_folder(tmp_path / "out") == []
    assert main(["diagnose", str(tmp_path / "out")]) == 0
    assert "no lost runs" in capsys.readouterr().out


def test_a_sweep_run_folder_is_diagnosed_from_its_files(tiny_dir, tmp_path):
    cfg = load_config(tiny_dir / "tiny.yaml", LOSE)
    res = run_sweep(cfg, tmp_path / "sw", [{"method": ["cond"]}], workers=1, progress=False)
    found = []
    for record in res.records:
        (d,) = diagnose_folder(tmp_path / "sw" / "runs" / record.key)
        assert (d.method, d.seed, d.sequence) == ("cond", record.seed, "motion")
        found.append(d)
    # the whole sweep folder: its runs in key order
    keys = sorted(r.key for r in res.records)
    whole = diagnose_folder(tmp_path / "sw")
    assert [d.seed for d in whole] == [r.seed for k in keys for r in res.records if r.key == k]
    with pytest.raises(ExperimentError, match="no run of method 'man'"):
        diagnose_folder(tmp_path / "sw", ["man"])
    table = format_diagnoses(found)  # LossDiagnosis objects or their summaries alike
    assert table == format_diagnoses([d.summary() for d in found])
    assert "| cond | motion | 0 | 0 |" in table and "| cond | motion | 1 | 0 |" in table


def test_overrides_rescore_the_recorded_estimates_under_another_model(tiny_dir, tmp_path, capsys):
    cfg = load_config(tiny_dir / "tiny.yaml", LOSE)
    run_experiment(cfg, tmp_path / "out", progress=False)
    plain = diagnose_folder(tmp_path / "out", ["cond"])
    prior = "methods.cond.likelihood.params.natural_prior=50"
    strong = diagnose_folder(tmp_path / "out", ["cond"], [prior])
    # the same losses, the same image terms; only the potentials' share moves
    assert [(d.seed, d.lost_at) for d in strong] == [(d.seed, d.lost_at) for d in plain]
    for a, b in zip(plain, strong, strict=True):
        np.testing.assert_allclose(b.image_gap, a.image_gap, rtol=1e-12)
        np.testing.assert_array_equal(a.prior_gap, 0.0)
        assert np.all(b.prior_gap != 0.0)
    # the edge term's exclusion principle changes the image terms themselves
    excl = diagnose_folder(
        tmp_path / "out", ["cond"], ["methods.*.likelihood.params.edge.exclusion=2"]
    )
    assert any(np.any(a.image_gap != b.image_gap) for a, b in zip(plain, excl, strict=True))
    assert main(["diagnose", str(tmp_path / "out"), "--methods", "cond", "--set", prior]) == 0
    assert "| cond | motion |" in capsys.readouterr().out
    bad = "methods.cond.likelihood.params.edge.exclusion=-1"
    assert main(["diagnose", str(tmp_path / "out"), "--set", bad]) == 2
    assert "exclusion" in capsys.readouterr().err
