import subprocess
import sys

import hand


def test_the_hand_has_20_distinct_joints():
    assert len(hand.JOINT_NAMES) == 20
    assert len(set(hand.JOINT_NAMES)) == 20


def test_smc_knows_nothing_of_hands():
    """The layers: experiments -> hand -> smc; importing smc loads neither of the others."""
    code = (
        "import sys, smc; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'hand', 'experiments'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_cli_help_runs():
    out = subprocess.run(
        [sys.executable, "-m", "experiments.cli", "--help"], capture_output=True, text=True
    )
    assert out.returncode == 0
    assert "handsmc" in out.stdout
