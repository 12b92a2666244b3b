"""Real-time mode: a controller that dies puts the drives into safe damping within the
command timeout, and the runner names it (issue 6). The controller here is the bring-up
gravity_comp on the hanging robot: it keeps up with real time on this machine."""
from __future__ import annotations

import json
import os
import signal
import time

import numpy as np
import pytest

from harness import pid_alive
from thor_wbc.ros.convert import stamp_to_ns
from thor_wbc.ros.runner import cpu_layout

pytestmark = [pytest.mark.ros, pytest.mark.alone]


def _values(arr) -> dict[str, str]:
    st = arr.status[0]
    return {"level": st.level[0] if isinstance(st.level, bytes) else st.level, "message": st.message,
            **{kv.key: kv.value for kv in st.values}}


def test_killed_controller_in_realtime_puts_the_drives_in_safe_damping(stack, probe):
    from diagnostic_msgs.msg import DiagnosticArray

    run = stack("--nodes=sim_bridge,gravity_comp", "--set=sim_bridge:mode=realtime",
                "--set=sim_bridge:fixed_base=true", "--keep-going")
    diags = probe.collect("/drives/diagnostics", DiagnosticArray, "status", depth=100)
    states = probe.collect("/drives/state", DiagnosticArray, "latched", depth=100)
    assert probe.spin_until(lambda: len(diags) >= 10, 30), "no drive diagnostics in real-time mode"
    assert states and _values(states[-1])["level"] == 0, "/drives/state does not say the drives run normally"
    before = _values(diags[-1])
    assert before["level"] == 0, f"drives not in normal operation before the kill: {before}"
    timeouts0 = int(before["command_timeouts"])

    pids = run.pids()
    n_before = len(diags)
    os.kill(pids["gravity_comp"], signal.SIGKILL)
    t_kill = float(before["sim_time"])
    assert probe.spin_until(lambda: _values(diags[-1])["level"] >= 1, 5), _values(diags[-1])
    after = _values(diags[-1])
    assert int(after["command_timeouts"]) > timeouts0
    # detected within the command timeout (0.05 s) plus one diagnostics period (0.1 s) and slack
    # for the last normal sample we saw before the kill
    detect = next(float(_values(d)["sim_time"]) for d in diags[n_before:] if _values(d)["level"] >= 1)
    assert detect - t_kill < 0.05 + 0.1 + 0.3, f"safe damping only {detect - t_kill:.3f} s after the kill"
    # /drives/state says it in the control period it happens, not at the next 10 Hz diagnostics
    assert probe.spin_until(lambda: _values(states[-1])["level"] >= 1, 5), [_values(m) for m in states]
    change = states[-1]
    assert "timeout" in change.status[0].message, _values(change)
    t_change = change.header.stamp.sec + change.header.stamp.nanosec * 1e-9
    assert t_change <= detect + 1e-9 and float(_values(change)["sim_time"]) == pytest.approx(t_change, abs=1e-3)

    assert probe.spin_until(lambda: "node 'gravity_comp'" in "".join(run.output) or _readline(run), 10)
    run.proc.send_signal(signal.SIGTERM)
    assert run.wait(timeout=30) == 3, run.text()
    assert "node 'gravity_comp'" in run.text() and "SIGKILL" in run.text()
    deadline = time.monotonic() + 10
    while any(pid_alive(p) for p in pids.values()) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [n for n, p in pids.items() if pid_alive(p)]


def _readline(run) -> bool:
    """Read one more line of the runner's output without blocking the probe for long."""
    import select
    if select.select([run.proc.stdout], [], [], 0.05)[0]:
        run.output.append(run.proc.stdout.readline())
    return "node 'gravity_comp'" in "".join(run.output)


def test_full_stack_stands_in_real_time(stack, probe):
    """``run_stack.py --realtime``: the sim on the wall clock, every node answering only the
    newest sample, the behaviour and the controller's diagnostics at 100 Hz, each node's process
    pinned to its CPUs (runner.cpu_layout, checked on the running processes). Measured on the
    machine of the README's figures: 250 Hz nearly keeps up (86-88 % answered, bench.py loop)
    and 500 Hz does not (51-57 %); both stand.
    Without skip_stale the latency grew to 0.17 s in 0.3 s and the robot fell, so this is also
    the test of the one-switch configuration.
    A machine slower than that one (its whole-body QP tick, timed first) runs the same loop
    slowed by the ratio (``--time-scale``): on one ~4.5x slower the robot fell at full speed."""
    from geometry_msgs.msg import PointStamped
    from thor_msgs.msg import BehaviorStatus, ControllerDiagnostics, JointCommand

    from benchmarks.loop.stages import README_REFERENCE_US, machine_reference_us

    scale = min(1.0, README_REFERENCE_US / machine_reference_us())
    nodes = ("sim_bridge", "state_estimator", "behavior", "wbc_controller")
    run = stack(f"--nodes={','.join(nodes)}", "--realtime", "--rate-hz=250", f"--time-scale={scale:.3f}")
    pids = json.loads((run.log_dir / "pids.json").read_text())["nodes"]
    layout = cpu_layout(nodes, realtime=True)
    assert {n: frozenset(os.sched_getaffinity(pid)) for n, pid in pids.items()} == \
        {n: layout.get(n, frozenset(os.sched_getaffinity(0))) for n in nodes}, "real time pins the nodes' CPUs"
    com = probe.collect("/ground_truth/com", PointStamped)
    commands = probe.collect("/joint_command", JointCommand)
    diagnostics = probe.collect("/wbc/diagnostics", ControllerDiagnostics)
    statuses = probe.collect("/behavior/status", BehaviorStatus)
    assert probe.spin_until(lambda: len(commands) > 0, 30), "no commands in real-time mode"
    wall = min(30.0, 8.0 / scale)   # 8 s of sim time, or 30 s of wall time on a very slow machine
    probe.spin_for(wall)
    z = [m.point.z for m in com]
    sim_seconds = (com[-1].header.stamp.sec + com[-1].header.stamp.nanosec * 1e-9) - (
        com[0].header.stamp.sec + com[0].header.stamp.nanosec * 1e-9)
    assert sim_seconds > 5.0 / 8.0 * wall * scale, \
        f"the sim ran only {sim_seconds:.1f} s in {wall:.0f} s wall at time scale {scale:.3f}"
    assert sim_seconds < 1.1 * (wall + 1.0) * scale, f"the sim ran {sim_seconds:.1f} s: time scale {scale:.3f} ignored"
    assert min(z) > 0.85, f"CoM dropped to {min(z):.3f} m (start {z[0]:.3f} m): the robot fell in real time"
    assert len(commands) > 100 * sim_seconds, f"{len(commands)} commands in {sim_seconds:.1f} s"
    stamps = sorted({stamp_to_ns(d.sensor_stamp) for d in diagnostics})
    assert len(stamps) > 50 * sim_seconds and min(np.diff(stamps)) >= 10_000_000, \
        "real time: /wbc/diagnostics at most every diagnostics_period (0.01 s of sim time)"
    # the behaviour in real time (step_period 0.01 s): about one step per step_period, each on a
    # newer sample
    steps = [stamp_to_ns(m.sensor_stamp) for m in statuses]
    assert np.all(np.diff(steps) > 0), "behaviour steps in stamp order, each sample once"
    assert 50 * sim_seconds < len(steps) < 110 * (sim_seconds + 1.0), \
        f"{len(steps)} behaviour steps in {sim_seconds:.1f} s of sim time (step_period 0.01 s)"
