"""The shared data for tests (the CyberGlove recordings, the real video): found beside the
clone or through ``$HANDSMC_SHARED_DATA`` / ``$HANDSMC_REAL_VIDEO``; missing, it skips the
test, or fails it when ``CI=true``."""

from __future__ import annotations

from pathlib import Path

import pytest

from experiments.shared_data import (
    REAL_VIDEO_ENV,
    SHARED_DATA_ENV,
    in_ci,
    real_video_dir,
    shared_data_dir,
)

#: The file every test that reads the raw recordings needs.
RAW_MARKER = "west_hogan_cyberglove"


def _missing(msg: str) -> None:
    """Skip the test, or fail it when ``CI=true``."""
    if in_ci():
        pytest.fail(f"{msg}; CI=true, so missing data fails instead of skipping", False)
    pytest.skip(msg)


def require_shared_data(needs: str = RAW_MARKER) -> Path:
    """The shared data folder; skips (or, on CI, fails) when ``<folder>/<needs>`` is missing.

    Parameters
    ----------
    needs
        A path inside the folder that must exist.
    """
    path = shared_data_dir()
    if not (path / needs).exists():
        _missing(
            f"shared CyberGlove data not found: {path / needs} does not exist (set "
            f"{SHARED_DATA_ENV}, or put the shared folder beside the clone: ../shared/data/"
            "real_glove)"
        )
    return path


def require_real_video() -> Path:
    """The shared real-video folder; skips (or, on CI, fails) when its files are missing."""
    path = real_video_dir()
    if not (path / "frames" / "00000.jpg").is_file() or not (path / "keypoints_2d.csv").is_file():
        _missing(
            f"shared real video not found: {path} has no frames/00000.jpg and keypoints_2d.csv "
            f"(set {REAL_VIDEO_ENV}, or put the shared folder beside the clone: "
            "../shared/data/real_video/ge2019_realworld)"
        )
    return path
