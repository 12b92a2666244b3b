"""A node of a running stack is swapped (``scripts/swap_node.py``) while the robot stands in lockstep."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
SWAP = Path(__file__).resolve().parents[2] / "scripts" / "swap_node.py"


def _sim_time(msgs) -> float:
    return msgs[-1].header.stamp.sec + msgs[-1].header.stamp.nanosec * 1e-9 if msgs else 0.0


@pytest.mark.slow(minutes=3)
def test_the_estimator_swapped_for_a_copy_of_itself_while_standing_in_lockstep_nothing_falls(stack, probe):
    from geometry_msgs.msg import PointStamped

    run = stack("--nodes=sim_bridge,state_estimator,behavior,wbc_controller")
    com = probe.collect("/ground_truth/com", PointStamped, depth=5000)
    assert probe.spin_until(lambda: _sim_time(com) > 2.0, 120), "the stack did not run 2 s of sim time"
    before = _sim_time(com)
    res = subprocess.run([sys.executable, str(SWAP), "--run", str(run.log_dir), "state_estimator"],
                         capture_output=True, text=True, timeout=240)
    print(res.stdout, res.stderr)
    assert res.returncode == 0, res.stdout + res.stderr + run.text()
    assert "[swap] done: swapped state_estimator" in res.stdout and "honours the contract" in res.stdout
    swapped_at = _sim_time(com)
    assert swapped_at - before < 0.5, "the simulator ran on without an estimator"
    assert probe.spin_until(lambda: _sim_time(com) > swapped_at + 3.0, 120), \
        "the loop did not go on after the swap:\n" + run.text()
    z = [m.point.z for m in com]
    assert min(z) > 0.85, f"the CoM dropped to {min(z):.3f} m: the robot fell"
    bad = subprocess.run([sys.executable, str(SWAP), "--run", str(run.log_dir), "no_such_node"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "unknown node 'no_such_node'" in bad.stderr
    run.stop()                                         # collects the runner's output
    text = run.text()
    assert "swap requested: state_estimator" in text and "swapped state_estimator" in text, text
    assert (run.log_dir / "state_estimator.swap1.log").is_file()
