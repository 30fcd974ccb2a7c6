import subprocess
import sys

import hand
import smc


def test_packages_import_and_layout_is_20_joints():
    assert len(hand.JOINT_NAMES) == 20
    assert len(set(hand.JOINT_NAMES)) == 20
    assert hasattr(smc, "Proposal")


def test_cli_help_runs():
    out = subprocess.run(
        [sys.executable, "-m", "experiments.cli", "--help"], capture_output=True, text=True
    )
    assert out.returncode == 0
    assert "handsmc" in out.stdout
