"""The README's main command brings the stack up on the graph, records a bag and reports."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from thor_wbc.ros.runner import stop_processes

pytestmark = pytest.mark.ros
DEMO = Path(__file__).resolve().parents[2] / "scripts" / "demo.py"


@pytest.mark.alone
def test_demo_brings_nodes_up_on_the_graph_and_records_without_loss(domain_id, tmp_path):
    proc = subprocess.Popen([sys.executable, str(DEMO), "--scenario", "hang", "--out", str(tmp_path),
                             "--domain-id", str(domain_id)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        stop_processes([proc])  # SIGTERM: the demo stops its nodes and recorder; SIGKILL after 10 s
        out, _ = proc.communicate()
        pytest.fail("the demo did not finish in 300 s:\n" + out)
    assert proc.returncode == 0, out
    graph = next(line for line in out.splitlines() if "on the ROS graph:" in line)
    for node in ("sim_bridge", "state_estimator", "planner", "gravity_comp"):
        assert node in graph, graph
    # proven by the publishers' sequence numbers, per topic; a topic that cannot show it is named
    bag_line = next(line for line in out.splitlines() if line.startswith("[demo] bag:"))
    assert "(no loss" in bag_line and "LOST" not in bag_line, out
    for line in out.splitlines():
        if line.startswith(("/state/robot ", "/joint_states ", "/joint_command ", "/clock ")):
            assert line.split()[-1] == "0", line
    assert (tmp_path / "bag" / "metadata.yaml").exists()
    assert "sim t =" in out, "no progress was shown"
    assert "[demo] the timeline starts at sim time" in out, out   # the origin of the printed times
    assert "[demo] video:" in out or "[demo] no video: off-screen rendering unavailable" in out, out
    assert "[demo] done" in out


def test_sigterm_stops_the_demo_its_nodes_and_its_recorder(domain_id, tmp_path):
    import json
    import signal
    import time

    from harness import pid_alive

    proc = subprocess.Popen([sys.executable, str(DEMO), "--scenario", "hang", "--out", str(tmp_path),
                             "--domain-id", str(domain_id), "--no-video"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        lines = []
        for line in proc.stdout:          # until the timeline runs: nodes and recorder are up
            lines.append(line)
            if "sim t =" in line:
                break
        assert "sim t =" in "".join(lines), "".join(lines)
        pids = list(json.loads((tmp_path / "logs" / "pids.json").read_text())["nodes"].values())
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=60)
    finally:
        stop_processes([proc])
    assert proc.returncode == 130, "".join(lines) + out
    assert "[demo] interrupted" in out and "[record] bag" in out, out   # the recorder was stopped and reported
    deadline = time.monotonic() + 10
    while any(pid_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [p for p in pids if pid_alive(p)], "node processes left running after SIGTERM"


def test_every_scenario_step_is_one_the_operator_can_play(monkeypatch):
    """Actions are ones ``Operator.call`` handles, waits are for states the behaviour has, and a
    scenario's nodes are ones the runner knows (a typo would only show when that scenario runs)."""
    import importlib.util

    from thor_wbc.behavior.stand import SETTLED_STATES
    from thor_wbc.behavior.supervisor import REQUESTS
    from thor_wbc.behavior.walk import WalkPhase
    from thor_wbc.ros.interfaces import NODES

    spec = importlib.util.spec_from_file_location("demo", DEMO)
    demo = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "demo", demo)        # its dataclasses look their module up there
    spec.loader.exec_module(demo)
    stand = {*SETTLED_STATES, "safe"}
    walk = {phase.label(side) for phase in WalkPhase for side in ("left", "right")}
    states = stand | {f"stand/{s}" for s in stand} | {f"walk/{s}" for s in walk}
    for name, scenario in demo.SCENARIOS.items():
        assert set(scenario["nodes"]) <= set(NODES), name
        for step in scenario["steps"]:
            assert not step.action or step.action[0] in ("behavior", "push", "reset", "goal", "hand"), (name, step)
            assert step.action[:1] != ("behavior",) or step.action[1] in REQUESTS, (name, step)
            assert step.until is None or step.until in states, (name, step)
    assert any(s.action == ("reset",) for s in demo.SCENARIOS["fall_reset"]["steps"])
