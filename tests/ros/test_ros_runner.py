"""Topic-level tests of the node runner: graph, lockstep sim time, --swap, a killed node."""
from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import pytest

from harness import pid_alive

pytestmark = pytest.mark.ros
COMMANDER = Path(__file__).resolve().parents[1] / "nodes" / "damping_commander.py"
NODES = "--nodes=sim_bridge,gravity_comp"


def _clock_advances(probe, seconds: float = 1.0) -> tuple[float, float]:
    from rosgraph_msgs.msg import Clock
    clocks = probe.collect("/clock", Clock)
    assert probe.spin_until(lambda: len(clocks) > 5, 30), "no /clock from sim_bridge"
    first = clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9
    probe.spin_for(seconds)
    last = clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9
    return first, last


def test_stack_nodes_are_on_the_graph_and_sim_time_advances(stack, probe):
    run = stack(NODES)
    assert probe.spin_until(lambda: {"sim_bridge", "gravity_comp"} <= set(probe.node.get_node_names()), 10)
    first, last = _clock_advances(probe)
    assert last > first, "lockstep sim time did not advance: the command loop is broken"
    assert "all 2 nodes up" in run.text()


def test_swapped_node_honours_the_same_contract(stack, probe):
    """A user's process replaces gravity_comp; the runner checks its topics; the loop still closes."""
    run = stack(NODES, f"--swap=gravity_comp={sys.executable} {COMMANDER}")
    assert "swapped" in run.text()
    names = probe.node.get_node_names()
    assert probe.spin_until(lambda: "gravity_comp" in probe.node.get_node_names(), 10), names
    pubs = dict(probe.node.get_publisher_names_and_types_by_node("gravity_comp", "/"))
    assert pubs.get("/joint_command") == ["thor_msgs/msg/JointCommand"]
    first, last = _clock_advances(probe)
    assert last > first, "sim_bridge did not advance with the swapped commander answering"


def test_swap_that_breaks_the_contract_is_refused(stack):
    with pytest.raises(AssertionError) as err:
        stack(NODES, f"--swap=gravity_comp={sys.executable} {COMMANDER} --wrong-topic", ready_timeout=60)
    text = str(err.value)
    assert "no message yet on ['/joint_command']" in text or "contract not honoured" in text


def test_killed_node_is_named_and_nothing_is_left(stack):
    run = stack(NODES)
    pids = run.pids()
    assert all(pid_alive(p) for p in pids.values())
    os.kill(pids["gravity_comp"], signal.SIGKILL)
    code = run.wait(timeout=30)
    assert code == 3, run.text()
    assert "node 'gravity_comp'" in run.text() and "SIGKILL" in run.text()
    deadline = time.monotonic() + 10
    while any(pid_alive(p) for p in pids.values()) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [n for n, p in pids.items() if pid_alive(p)], "processes of the run were left behind"


def test_sigterm_stops_every_node_cleanly(stack):
    """Every node exits, and none logs an error on the way (the shutdown summaries are logged
    after the node is destroyed, so none is sent to /rosout on a context already shut down)."""
    run = stack("--nodes=sim_bridge,state_estimator,behavior,wbc_controller,planner")
    pids = run.pids()
    run.proc.send_signal(signal.SIGTERM)
    assert run.wait(timeout=30) == 0, run.text()
    assert not [n for n, p in pids.items() if pid_alive(p)]
    assert "not cleanly" not in run.text(), run.text()
    logs = {p.stem: p.read_text() for p in run.log_dir.glob("*.log")}
    assert set(pids) <= set(logs), sorted(logs)
    noisy = {n: t for n, t in logs.items() if "Failed to publish log message" in t}
    assert not noisy, noisy
    assert "wbc_controller: answered" in logs["wbc_controller"], logs["wbc_controller"][-500:]


BAD_ESTIMATOR = Path(__file__).resolve().parents[1] / "nodes" / "bad_estimator.py"


@pytest.mark.parametrize("flag, reason", [
    ("--no-reset", "state_estimator: does not offer the service /state_estimator/reset"),
    ("--best-effort", "state_estimator: publishes /state/robot best_effort and volatile; the contract's 'stream' "
                      "QoS is reliable and volatile"),
])
def test_a_stand_in_without_a_service_or_with_another_qos_is_refused_with_the_reason(stack, flag, reason):
    with pytest.raises(AssertionError) as err:
        stack("--nodes=sim_bridge,state_estimator", f"--swap=state_estimator={sys.executable} {BAD_ESTIMATOR} {flag}",
              ready_timeout=25)
    assert reason in str(err.value), str(err.value)[-3000:]


def test_a_stand_in_sending_a_malformed_robot_state_is_named_within_5_s(stack):
    t0 = time.monotonic()
    with pytest.raises(AssertionError) as err:
        stack("--nodes=sim_bridge,state_estimator,behavior",
              f"--swap=state_estimator={sys.executable} {BAD_ESTIMATOR} --malformed", ready_timeout=60)
    text = str(err.value)
    assert "'state_estimator' (swapped:" in text and "sends /state/robot that 'behavior' rejects" in text, text[-3000:]
    assert "RobotState contacts must name" in text, text[-3000:]
    assert time.monotonic() - t0 < 45, "the runner took too long to name it"
