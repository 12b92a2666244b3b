"""``run_stack.py --restart``: a killed estimator and a killed behaviour come back and the robot,
standing in lockstep, keeps standing (issue 23)."""
from __future__ import annotations

import os
import signal

import pytest

pytestmark = pytest.mark.ros


def _sim_time(msgs) -> float:
    return msgs[-1].header.stamp.sec + msgs[-1].header.stamp.nanosec * 1e-9 if msgs else 0.0


@pytest.mark.slow(minutes=3)
def test_a_killed_estimator_and_behaviour_are_restarted_and_the_robot_keeps_standing(stack, probe):
    from geometry_msgs.msg import PointStamped
    from thor_msgs.msg import BehaviorStatus

    run = stack("--nodes=sim_bridge,state_estimator,behavior,wbc_controller", "--restart=state_estimator,behavior")
    com = probe.collect("/ground_truth/com", PointStamped, depth=5000)
    status = probe.collect("/behavior/status", BehaviorStatus, depth=5000)
    assert probe.spin_until(lambda: _sim_time(com) > 2.0, 120), "the stack did not run 2 s of sim time"
    for name in ("state_estimator", "behavior"):
        pid = run.pids()[name]
        os.kill(pid, signal.SIGKILL)
        killed_at = _sim_time(com)
        assert probe.spin_until(lambda: run.pids()[name] != pid, 120), f"{name} was not restarted:\n{run.text()}"
        assert probe.spin_until(lambda: _sim_time(com) > killed_at + 2.0, 120), \
            f"the loop did not go on after {name} was restarted:\n{run.text()}"
    z = [m.point.z for m in com]
    assert min(z) > 0.85, f"the CoM dropped to {min(z):.3f} m: the robot fell"
    assert status[-1].ok and status[-1].state == "double_support", status[-1]
    run.stop()
    text = run.text()
    for name in ("state_estimator", "behavior"):
        assert f"{name} (pid" in text and "restarting it (--restart)" in text and f"restarted {name}" in text, text
    assert "exited with" not in text.split("restarted behavior")[-1], "a node died after the restarts"
