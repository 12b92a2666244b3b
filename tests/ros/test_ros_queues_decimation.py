"""Decimated outputs (issue 6, real time): the behaviour's ``step_period``, the controller's
``diagnostics_period``, the estimator's ``odometry_period`` and sim_bridge's ``clock_period``
and ``ground_truth_period``.

The gate itself needs no ROS; the topic-level test runs the standing stack in lockstep (every
sample ticked, so the spacing of a decimated topic is exact) with all three set, and checks
that the decimated topics arrive at 1 / period while the loop itself still answers every
sample and the robot stands (the nodes compute from the samples' stamps, not their clocks).
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from thor_wbc.ros.queues import PeriodGate
from thor_wbc.params import load_params
from thor_wbc.ros.convert import stamp_to_ns

PERIOD_NS = round(1e9 / load_params("sim_bridge")["control_rate_hz"])   # 2 ms: sim_bridge's control period
DECIMATION = 0.02              # [s] the three periods in the topic-level test: every 10th sample


def test_period_gate_lets_through_one_sample_per_period():
    stamps = [k * PERIOD_NS for k in range(1, 31)]
    assert [s for s in stamps if PeriodGate(0.0).due(s)] == stamps, "period 0: every sample"
    gate = PeriodGate(0.01)
    assert [s for s in stamps if gate.due(s)] == stamps[::round(0.01e9 / PERIOD_NS)], "the first and every 5th"
    assert gate.last_ns == stamps[25]
    assert not gate.due(stamps[25]), "the same sample again is not due"
    assert gate.due(PERIOD_NS), "time went back (a restarted simulator): due at once"
    skipping, ms = PeriodGate(0.01), 1_000_000          # real time: samples skipped as stale in between
    assert [t for t in (2 * ms, 5 * ms, 9 * ms, 13 * ms, 14 * ms, 24 * ms) if skipping.due(t)] == [2 * ms, 13 * ms,
                                                                                                  24 * ms]


def test_period_gate_refuses_a_negative_or_non_finite_period():
    from thor_wbc.ros.queues import period_gate

    assert period_gate("clock_period", 0.01).period_ns == 10_000_000
    for bad in (-0.01, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="clock_period must be a finite period"):
            period_gate("clock_period", bad)


def _spacing(msgs, stamp=lambda m: m.header.stamp) -> np.ndarray:
    return np.diff(np.array(sorted({stamp_to_ns(stamp(m)) for m in msgs})))


@pytest.mark.ros
def test_decimated_topics_at_their_period_while_every_sample_is_answered(stack, probe):
    from geometry_msgs.msg import PointStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from thor_msgs.msg import BehaviorStatus, ControllerDiagnostics, JointCommand, RobotState

    period = repr(DECIMATION)
    run = stack("--nodes=sim_bridge,state_estimator,behavior,wbc_controller",
                f"--set=wbc_controller:diagnostics_period={period}", f"--set=state_estimator:odometry_period={period}",
                f"--set=behavior:step_period={period}", "--set=wbc_controller:wait_for_behavior=false",
                f"--set=sim_bridge:clock_period={period}", f"--set=sim_bridge:ground_truth_period={period}")
    depth = 2000
    topics = {"/joint_command": JointCommand, "/state/robot": RobotState, "/wbc/diagnostics": ControllerDiagnostics,
              "/behavior/status": BehaviorStatus, "/state/odom": Odometry, "/ground_truth/com": PointStamped,
              "/clock": Clock}
    got = {t: probe.collect(t, ty, depth=depth) for t, ty in topics.items()}
    commands, com = got["/joint_command"], got["/ground_truth/com"]
    assert probe.spin_until(lambda: len(commands) > 10, 60), "no joint commands"
    start = stamp_to_ns(commands[-1].sensor_stamp)
    assert probe.spin_until(lambda: stamp_to_ns(commands[-1].sensor_stamp) - start >= 1.5e9, 120), \
        "the lockstep loop did not run 1.5 s of sim time"
    probe.spin_for(0.5)

    command_gaps = _spacing(commands, lambda m: m.sensor_stamp)
    assert np.all(command_gaps == PERIOD_NS), f"a sample without a command: gaps {set(command_gaps.tolist())}"
    assert np.all(_spacing(got["/state/robot"], lambda m: m.sensor_stamp) == PERIOD_NS), "/state/robot: every sample"
    expected = round(DECIMATION * 1e9)
    for topic, stamp in (("/wbc/diagnostics", lambda m: m.sensor_stamp), ("/behavior/status", lambda m: m.sensor_stamp),
                         ("/state/odom", lambda m: m.header.stamp), ("/clock", lambda m: m.clock),
                         ("/ground_truth/com", lambda m: m.header.stamp)):
        gaps = _spacing(got[topic], stamp)
        assert len(gaps) >= 50 and np.all(gaps == expected), \
            f"{topic}: {len(gaps) + 1} messages, gaps {sorted(set(gaps.tolist()))} ns, expected {expected}"
    z = np.array([m.point.z for m in com])
    assert z.min() > 0.85 and z[-1] > 0.85 * z[0], f"CoM dropped to {z.min():.3f} m: the robot fell"
    diag = got["/wbc/diagnostics"][-1]
    assert len(diag.qdd_admissible) == 36, "the estimator's Kalman input is still sent"

    run.stop()
    log = (run.log_dir / "behavior.log").read_text(errors="replace")
    m = re.search(r"answered (\d+) samples, skipped (\d+) stale, (\d+) decimated", log)
    assert m, log[-2000:]
    answered, skipped, decimated = map(int, m.groups())
    assert skipped == 0 and decimated >= 8 * answered, f"behaviour: {m[0]} (1 in 10 samples stepped)"
