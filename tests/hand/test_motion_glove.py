"""Glove loaders, conversion, cleaning and CSV trajectories (hand.motion.glove,
hand.motion.glove_cleaning, hand.motion.trajectory, hand.motion.fixtures)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io

from hand.model.joints import JOINT_NAMES, limits_array
from hand.motion.fixtures import (
    DEMO_FIXTURE,
    FIXTURE_TRIALS,
    list_fixture_trajectories,
    load_fixture_trajectory,
)
from hand.motion.glove import (
    GLOVE_COLUMNS,
    RAW_R2G_ANGLES,
    RAW_R2G_TIMES,
    TEST_SUBJECTS,
    TRAIN_SUBJECTS,
    export_test_trajectories,
    glove_to_joint_angles,
    load_preprocessed,
    load_r2g,
    load_r2g_raw,
)
from hand.motion.glove_cleaning import (
    CleaningReport,
    apply_limits,
    clean_trajectory,
    drop_repeated_rows,
    resample,
)
from hand.motion.trajectory import (
    CsvFormat,
    GloveDataError,
    JointTrajectory,
    load_csv_trajectory,
    read_trajectory_csv,
    write_trajectory_csv,
)
from tests.shared_data import require_shared_data


@pytest.fixture(scope="module")
def glove_dir() -> Path:
    return require_shared_data(f"west_hogan_cyberglove/{RAW_R2G_ANGLES}")


def _idx(name: str) -> int:
    return JOINT_NAMES.index(name)


# ---------------------------------------------------------------- conversion
def test_conversion_maps_each_glove_column_to_its_joint_with_sign():
    for c, col in enumerate(GLOVE_COLUMNS[:20]):
        row = np.zeros((1, 23))
        row[0, c] = -0.5  # glove flexion is negative
        out = glove_to_joint_angles(row, calibrate=False)[0]  # signs and units only
        nz = np.flatnonzero(out)
        assert nz.size == 1, col
        name = JOINT_NAMES[nz[0]]
        expected_sign = 1.0 if col.endswith("ABD") else -1.0
        assert out[nz[0]] == pytest.approx(expected_sign * np.degrees(-0.5)), col
        short = {"T": "thumb", "I": "index", "M": "middle", "R": "ring", "L": "little"}
        assert name.startswith(short[col[0]]), (col, name)
    # specific pairs that are easy to get wrong (the orders differ)
    row = np.zeros((1, 23))
    row[0, GLOVE_COLUMNS.index("T_ABD")] = 0.1
    row[0, GLOVE_COLUMNS.index("I_PIP")] = -0.2
    out = glove_to_joint_angles(row)[0]
    assert out[_idx("thumb_cmc_abd")] == pytest.approx(np.degrees(0.1))
    assert out[_idx("index_pip")] == pytest.approx(np.degrees(0.2))
    # the thumb rotation is calibrated on top: 0.55 * (-T_Rot - 8.5 deg)
    row[0, GLOVE_COLUMNS.index("T_Rot")] = -0.5
    out = glove_to_joint_angles(row)[0]
    assert out[_idx("thumb_cmc_rot")] == pytest.approx(0.55 * (np.degrees(0.5) - 8.5))


def test_conversion_rejects_too_few_columns_and_degrees():
    with pytest.raises(GloveDataError, match=r"mine\.mat.*column 19 \(L_ABD\)"):
        glove_to_joint_angles(np.zeros((3, 19)), source="mine.mat")
    bad = np.zeros((3, 23))
    bad[1, 5] = 80.0  # degrees in a radian file
    with pytest.raises(GloveDataError, match=r"mine\.mat.*column 5 \(I_PIP\).*radians"):
        glove_to_joint_angles(bad, source="mine.mat")
    bad[1, 5] = np.nan
    with pytest.raises(GloveDataError, match=r"column 5 \(I_PIP\).*non-finite"):
        glove_to_joint_angles(bad, source="mine.mat")


# ---------------------------------------------------------------- .mat loaders
def _write_raw(folder: Path, cells_x, cells_t, xname="X_R2G_SUBJECTbyOBJECT",
               tname="t_R2G_SUBJECTbyOBJECT") -> None:  # fmt: skip
    cx = np.empty((len(cells_x), len(cells_x[0])), dtype=object)
    ct = np.empty_like(cx)
    for i, row in enumerate(cells_x):
        for j, v in enumerate(row):
            cx[i, j] = v
            ct[i, j] = cells_t[i][j]
    scipy.io.savemat(folder / RAW_R2G_ANGLES, {xname: cx})
    scipy.io.savemat(folder / RAW_R2G_TIMES, {tname: ct})


def _trial(n: int, rng: np.random.Generator, t0: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    x = -np.abs(rng.normal(0.3, 0.1, size=(n, 23)))
    t = t0 + 0.01 * np.arange(n)
    return x, t[:, None]


def test_raw_loader_splits_repetitions_at_time_resets(tmp_path):
    rng = np.random.default_rng(0)
    x1, t1 = _trial(50, rng)
    x2, t2 = _trial(40, rng)
    x = np.concatenate([x1, x2])
    t = np.concatenate([t1, t2])  # second repetition restarts at 4.0 s
    _write_raw(tmp_path, [[x]], [[t]])
    trials = load_r2g_raw(tmp_path)
    assert [(tr.subject, tr.obj, tr.trial, tr.glove.shape[0]) for tr in trials] == [
        (1, "scissors", 1, 50),
        (1, "scissors", 2, 40),
    ]
    np.testing.assert_array_equal(trials[1].glove, x2)
    traj = trials[0].to_trajectory()
    np.testing.assert_allclose(traj.angles[:, _idx("index_mcp")], -np.degrees(x1[:, 4]))


def test_raw_loader_errors_name_file_cell_and_column(tmp_path):
    rng = np.random.default_rng(1)
    x, t = _trial(30, rng)
    short = x[:, :12]
    _write_raw(tmp_path, [[short]], [[t]])
    with pytest.raises(GloveDataError) as err:
        load_r2g_raw(tmp_path)
    msg = str(err.value)
    assert RAW_R2G_ANGLES in msg and "subject 1" in msg and "column 12 (R_MCP)" in msg

    _write_raw(tmp_path, [[x]], [[t[:-3]]])
    with pytest.raises(GloveDataError, match=rf"{RAW_R2G_TIMES}.*27 time stamps for 30 rows"):
        load_r2g_raw(tmp_path)

    deg = x.copy()
    deg[:, 9] = np.degrees(deg[:, 9]) * 3
    _write_raw(tmp_path, [[deg]], [[t]])
    with pytest.raises(GloveDataError, match=rf"{RAW_R2G_ANGLES}.*column 9 \(M_PIP\)"):
        load_r2g_raw(tmp_path)


def test_mislabelled_file_is_reported_with_its_name(tmp_path):
    rng = np.random.default_rng(2)
    x, t = _trial(30, rng)
    # angles and time files swapped: the variable names do not match the file names
    _write_raw(tmp_path, [[x]], [[t]], xname="t_R2G_SUBJECTbyOBJECT", tname="X_R2G_SUBJECTbyOBJECT")
    with pytest.raises(GloveDataError, match=rf"{RAW_R2G_ANGLES}.*'X_R2G_SUBJECTbyOBJECT'"):
        load_r2g_raw(tmp_path)
    _write_raw(tmp_path, [[x]], [[t]])
    (tmp_path / RAW_R2G_TIMES).write_bytes(b"not a mat file at all")
    with pytest.raises(GloveDataError, match=rf"{RAW_R2G_TIMES}: not a readable MATLAB file"):
        load_r2g_raw(tmp_path)


def test_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match=RAW_R2G_ANGLES):
        load_r2g_raw(tmp_path / "nowhere")


def test_preprocessed_loader_layouts(tmp_path):
    rng = np.random.default_rng(3)
    arr = -np.abs(rng.normal(0.3, 0.1, size=(10, 23, 2)))
    scipy.io.savemat(tmp_path / "X_R2G_bySubject.mat", {"X_R2G_bySubject": arr})
    out = load_preprocessed(tmp_path / "X_R2G_bySubject.mat")
    assert sorted(out) == [(1, None), (2, None)]
    np.testing.assert_allclose(out[(2, None)], glove_to_joint_angles(arr[:, :, 1]))
    with pytest.raises(GloveDataError, match="raw file"):
        load_preprocessed(tmp_path / RAW_R2G_ANGLES)


# ---------------------------------------------------------------- cleaning
def test_drop_repeated_rows_counts_and_keeps_last_row():
    t = np.arange(8) * 0.1
    a = np.array([[1.0], [1.0], [1.0], [2.0], [2.0], [3.0], [3.0], [3.0]])
    tk, ak, n_rep, n_non = drop_repeated_rows(t, a)
    assert n_rep == 4 and n_non == 0
    np.testing.assert_array_equal(tk, t[[0, 3, 5, 7]])
    np.testing.assert_array_equal(ak[:, 0], [1.0, 2.0, 3.0, 3.0])
    # a row is a repeat only when all compared columns repeat
    cmp = np.concatenate([a, np.arange(8.0)[:, None]], axis=1)
    assert drop_repeated_rows(t, a, cmp)[2] == 0


def test_drop_repeated_rows_drops_non_increasing_times():
    t = np.array([0.0, 0.1, 0.1, 0.05, 0.3])
    a = np.arange(5.0)[:, None]
    tk, ak, n_rep, n_non = drop_repeated_rows(t, a)
    assert (n_rep, n_non) == (0, 2)
    np.testing.assert_array_equal(tk, t[[0, 1, 4]])


def test_apply_limits_counts_per_joint_and_policies():
    lo, hi = limits_array()
    a = np.tile((lo + hi) / 2, (4, 1))
    a[0, _idx("ring_mcp")] = hi[_idx("ring_mcp")] + 5
    a[1, _idx("ring_mcp")] = hi[_idx("ring_mcp")] + 1
    a[1, _idx("index_abd")] = lo[_idx("index_abd")] - 2
    clipped, kept, below, above = apply_limits(a, "clip")
    assert above["ring_mcp"] == 2 and below["index_abd"] == 1
    assert sum(above.values()) + sum(below.values()) == 3
    assert kept.all() and clipped[0, _idx("ring_mcp")] == hi[_idx("ring_mcp")]
    dropped, kept, _, _ = apply_limits(a, "drop")
    assert dropped.shape[0] == 2 and kept.tolist() == [False, False, True, True]
    same, _, _, _ = apply_limits(a, "keep")
    np.testing.assert_array_equal(same, a)
    with pytest.raises(ValueError, match="policy"):
        apply_limits(a, "ignore")


def test_resample_linear_and_grid():
    t = np.array([0.0, 0.5, 1.0])
    a = np.array([[0.0], [10.0], [0.0]])
    out = resample(t, a, 4.0)
    np.testing.assert_allclose(out[:, 0], [0.0, 5.0, 10.0, 5.0, 0.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        resample(np.array([0.0, 0.0]), np.zeros((2, 1)), 10.0)


def test_clean_trajectory_report_counts_on_hand_made_data():
    lo, hi = limits_array()
    base = (lo + hi) / 2
    rows = [base, base, base + 1, base + 1, base + 1, base + 2]
    rows[2] = rows[2].copy()
    rows[2][_idx("ring_mcp")] = hi[_idx("ring_mcp")] + 10  # out of limits (repeated 3x)
    rows[3], rows[4] = rows[2].copy(), rows[2].copy()
    angles = np.array(rows)
    times = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    traj = JointTrajectory(angles=angles, times=times)
    out, rep = clean_trajectory(traj, rate_hz=10.0, limits="clip")
    assert rep.n_rows_in == 6
    assert rep.n_repeated_rows == 3  # rows 1, 3, 4
    assert rep.n_rows_out_of_limits == 1  # counted once, after de-duplication
    assert rep.above_limit["ring_mcp"] == 1 and sum(rep.below_limit.values()) == 0
    assert rep.n_frames_out == out.n_frames == 6 and out.rate_hz == 10.0
    assert out.angles[:, _idx("ring_mcp")].max() <= hi[_idx("ring_mcp")]
    # kept samples at 0.0, 0.2, 0.5 -> linear in between
    np.testing.assert_allclose(out.angles[1, 0], base[0] + 0.5)
    _, rep_drop = clean_trajectory(traj, rate_hz=None, limits="drop")
    assert rep_drop.n_rows_dropped_out_of_limits == 1 and rep_drop.n_frames_out == 2
    total = CleaningReport.combine([rep, rep])
    assert total.n_repeated_rows == 6 and total.above_limit["ring_mcp"] == 2
    assert "ring_mcp: 0 below, 2 above" in total.summary()


# ---------------------------------------------------------------- CSV
def test_csv_round_trip(tmp_path):
    rng = np.random.default_rng(4)
    a = rng.uniform(0, 50, size=(7, 20))
    path = write_trajectory_csv(tmp_path / "t.csv", a)
    assert path.read_text().splitlines()[0] == ",".join(JOINT_NAMES)
    back = read_trajectory_csv(path)
    np.testing.assert_allclose(back.angles, a, atol=5e-5)
    assert back.rate_hz == 30.0


def test_generic_csv_mapping_units_and_signs(tmp_path):
    headers = [f"c_{n}" for n in JOINT_NAMES]
    vals = np.full(20, -0.5)  # radians, flexion negative
    text = "time_ms," + ",".join(headers) + "\n"
    for k in range(3):
        text += f"{k * 10}," + ",".join(str(v) for v in vals) + "\n"
    (tmp_path / "g.csv").write_text(text)
    fmt = CsvFormat(
        columns={n: f"c_{n}" for n in JOINT_NAMES},
        units="rad",
        flexion_sign=-1,
        abduction_sign=1,
        time_column="time_ms",
        time_scale=1e-3,
    )
    traj = load_csv_trajectory(tmp_path / "g.csv", fmt)
    np.testing.assert_allclose(traj.times, [0.0, 0.01, 0.02])
    deg = np.degrees(0.5)
    assert traj.angles[0, _idx("index_mcp")] == pytest.approx(deg)
    assert traj.angles[0, _idx("index_abd")] == pytest.approx(-deg)


def test_csv_errors_name_file_and_column(tmp_path):
    path = tmp_path / "bad.csv"
    names = list(JOINT_NAMES)
    names[6] = "index_PIP"  # mislabelled column
    path.write_text(",".join(names) + "\n" + ",".join(["1"] * 20) + "\n")
    with pytest.raises(GloveDataError, match=r"bad\.csv.*'index_pip'"):
        read_trajectory_csv(path)
    row = ["1"] * 20
    row[3] = "x1"
    path.write_text(",".join(JOINT_NAMES) + "\n" + ",".join(row) + "\n")
    with pytest.raises(GloveDataError, match=r"bad\.csv: column 'thumb_ip', line 2"):
        read_trajectory_csv(path)
    path.write_text(",".join(JOINT_NAMES) + "\n" + ",".join(["1"] * 12) + "\n")
    with pytest.raises(GloveDataError, match=r"bad\.csv: line 2.*'ring_mcp' is missing"):
        read_trajectory_csv(path)
    path.write_text(",".join(JOINT_NAMES) + "\n" + ",".join(["45"] * 20) + "\n")
    with pytest.raises(GloveDataError, match=r"bad\.csv: column 'thumb_cmc_rot' declared in rad"):
        load_csv_trajectory(path, CsvFormat(units="rad"), rate_hz=30)
    with pytest.raises(ValueError, match="unknown joint"):
        CsvFormat(columns={"index_mcpp": "x"})


# ---------------------------------------------------------------- fixtures and real data
def test_fixtures_ship_and_load():
    names = list_fixture_trajectories()
    assert DEMO_FIXTURE in names
    assert len(names) == len(FIXTURE_TRIALS)
    for name in names:
        t = load_fixture_trajectory(name)
        assert t.angles.shape == (300, 20) and t.rate_hz == 30.0
        assert t.subject in TEST_SUBJECTS and t.name == name
        lo, hi = limits_array()
        assert np.all(t.angles >= lo - 1e-4) and np.all(t.angles <= hi + 1e-4)
    with pytest.raises(KeyError, match="available"):
        load_fixture_trajectory("s1_nothing_t1")


def test_real_split_and_export(glove_dir, tmp_path):
    assert set(TRAIN_SUBJECTS).isdisjoint(TEST_SUBJECTS)
    trajs, rep = load_r2g(glove_dir, (7,), ["zip_tie"], rate_hz=30.0)
    assert len(trajs) == 4 and all(t.subject == 7 for t in trajs)
    assert rep.n_repeated_rows > 0.5 * rep.n_rows_in  # the glove is slower than its logger
    paths = export_test_trajectories(tmp_path, glove_dir, subjects=(7,))
    assert len(paths) == 20 and (tmp_path / "cleaning_report.json").is_file()
    back = read_trajectory_csv(tmp_path / "s7_zip_tie_t2.csv")
    np.testing.assert_allclose(back.angles, trajs[1].angles, atol=5e-5)
    # the shipped fixture is the start of the same cleaned repetition
    fixture = load_fixture_trajectory("s7_zip_tie_t1")
    np.testing.assert_allclose(fixture.angles, trajs[0].angles[:300], atol=5e-5)
