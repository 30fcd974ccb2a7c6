"""Atomic writes and the exact CSV format of results."""

import json
import os

import numpy as np
import pytest

from experiments.io import atomic_path, atomic_write_text, format_csv, parse_csv, write_json


def test_atomic_write_replaces_whole_file_with_normal_mode(tmp_path):
    p = tmp_path / "sub" / "a.txt"
    atomic_write_text(p, "first")
    atomic_write_text(p, "second")
    assert p.read_text() == "second"
    mask = os.umask(0)
    os.umask(mask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~mask
    assert [q.name for q in p.parent.iterdir()] == ["a.txt"]


def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    p = tmp_path / "r.json"
    atomic_write_text(p, "old")
    with pytest.raises(RuntimeError):
        with atomic_path(p) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert p.read_text() == "old"
    assert [q.name for q in tmp_path.iterdir()] == ["r.json"]


def test_csv_round_trip_is_exact():
    x = np.array([0.1, 1 / 3, -2.5e-300, np.nan])
    text = format_csv({"frame": np.arange(4), "x": x, "flag": np.array([True, False] * 2)})
    back = parse_csv(text)
    np.testing.assert_array_equal(back["x"], x)  # repr floats: bit-exact
    assert back["flag"].tolist() == [1.0, 0.0, 1.0, 0.0]
    with pytest.raises(ValueError, match="differ in length"):
        format_csv({"a": [1, 2], "b": [1]})


def test_json_is_strict(tmp_path):
    p = write_json(tmp_path / "s.json", {"a": np.float64(np.nan), "b": np.int64(3), "c": (1, 2)})
    assert json.loads(p.read_text()) == {"a": None, "b": 3, "c": [1, 2]}
