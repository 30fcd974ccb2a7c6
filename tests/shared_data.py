"""The shared CyberGlove data for tests: found beside the clone or through
``$HANDSMC_SHARED_DATA``; missing, it skips the test, or fails it when ``CI=true``."""

from __future__ import annotations

from pathlib import Path

import pytest

from experiments.shared_data import SHARED_DATA_ENV, in_ci, shared_data_dir

#: The file every test that reads the raw recordings needs.
RAW_MARKER = "west_hogan_cyberglove"


def require_shared_data(needs: str = RAW_MARKER) -> Path:
    """The shared data folder; skips (or, on CI, fails) when ``<folder>/<needs>`` is missing.

    Parameters
    ----------
    needs
        A path inside the folder that must exist.
    """
    path = shared_data_dir()
    if not (path / needs).exists():
        msg = (
            f"shared CyberGlove data not found: {path / needs} does not exist (set "
            f"{SHARED_DATA_ENV}, or put the shared folder beside the clone: ../shared/data/"
            "real_glove)"
        )
        if in_ci():
            pytest.fail(f"{msg}; CI=true, so missing data fails instead of skipping", False)
        pytest.skip(msg)
    return path
