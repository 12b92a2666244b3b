"""Issue 6, topic level: the standing stack as separate processes in lockstep (ideal drives and
SEA drives on the CAN bus) stands 30 s on two feet, 30 s on one, and survives a 25 N s push.

Ground truth is read by the test for evaluation only. The figures are printed (CoM drift,
estimator errors against ground truth) so CI logs show them.
"""
from __future__ import annotations

import math

import pytest

from stack_eval import StackEvaluator

pytestmark = pytest.mark.ros
NODES = "--nodes=sim_bridge,state_estimator,behavior,wbc_controller"


def _run(probe, ev: StackEvaluator, seconds: float, wall_timeout: float):
    start = ev.sim_time
    assert probe.spin_until(lambda: ev.sim_time - start >= seconds, wall_timeout), \
        f"sim time advanced only {ev.sim_time - start:.2f} s of {seconds} s"
    return ev.window()


def _set_behavior(probe, behavior: str):
    """The ``/behavior/set`` response to ``behavior``."""
    from thor_msgs.srv import SetBehavior
    client = probe.node.create_client(SetBehavior, "/behavior/set")
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(SetBehavior.Request(behavior=behavior))
    assert probe.spin_until(future.done, 10)
    return future.result()


def _request(probe, behavior: str) -> str:
    res = _set_behavior(probe, behavior)
    assert res.accepted, res.reason
    return res.reason


def _push(probe, force_x: float, duration: float, force_y: float = 0.0) -> None:
    """A push at the pelvis side it comes from (0.1 m from the origin)."""
    from geometry_msgs.msg import Point, Vector3
    from thor_msgs.srv import Push
    client = probe.node.create_client(Push, "/sim/push")
    assert client.wait_for_service(timeout_sec=10)
    norm = max(math.hypot(force_x, force_y), 1e-9)
    future = client.call_async(Push.Request(body="pelvis", point=Point(x=-0.1 * force_x / norm, y=-0.1 * force_y / norm),
                                            force=Vector3(x=force_x, y=force_y), duration=duration))
    assert probe.spin_until(future.done, 10)
    assert future.result().accepted, future.result().reason


@pytest.mark.slow(minutes=5)
@pytest.mark.parametrize("drive_mode", ["ideal", "sea"])
def test_stands_30s_on_two_feet_30s_on_one_and_survives_a_25Ns_push(stack, probe, capsys, drive_mode):
    from thor_msgs.msg import ControllerDiagnostics
    stack(NODES, f"--set=sim_bridge:drive_mode={drive_mode}")
    ev = StackEvaluator(probe)
    diag = probe.collect("/wbc/diagnostics", ControllerDiagnostics, depth=5000)
    assert probe.spin_until(lambda: ev.behavior_state == "double_support", 60)
    ev.window()
    rows = []

    w = _run(probe, ev, 30.0, 400)
    rows.append(w.line("double support 30 s"))
    assert not w.fell, w.line("fell in double support")
    assert w.com_drift_xy < 0.02 and w.pelvis_pos_err_max < 0.02, w.line("double support")

    _request(probe, "stand_left")
    assert probe.spin_until(lambda: ev.behavior_state == "single_support_left", 120), ev.behavior_state
    ev.window()
    del diag[:]
    w = _run(probe, ev, 30.0, 400)
    fallbacks = [d.status_text for d in diag if d.status != ControllerDiagnostics.STATUS_OK]
    counted = diag[-1].fallback_count - diag[0].fallback_count       # the controller's own count: no sample missed
    rows.append(w.line("single support 30 s") + f"  QP fallbacks {counted} in 30 s")
    assert not w.fell and ev.behavior_state == "single_support_left", w.line("single support")
    assert counted == 0 and not fallbacks, f"{counted} QP fallback ticks on one foot: {fallbacks[:3]}"

    _push(probe, 250.0, 0.1)                       # 25 N s at the back of the pelvis (paper Sec. 6.1)
    w = _run(probe, ev, 4.0, 120)
    rows.append(w.line("25 N s push, 4 s after"))
    assert not w.fell and ev.behavior_state == "single_support_left", w.line("push")
    with capsys.disabled():
        print(f"\n[{drive_mode} drives, lockstep, 4 processes]\n  " + "\n  ".join(rows))


@pytest.mark.slow
def test_a_sideways_push_on_one_foot_is_caught_by_a_capture_step(stack, probe, capsys):
    """30 N s to the side of the lifted foot (SEA drives on CAN): more than standing on one foot
    survives (12.5-15 N s); the behaviour steps with the lifted foot and ends in double support."""
    stack(NODES, "--set=sim_bridge:drive_mode=sea")
    ev = StackEvaluator(probe)
    assert probe.spin_until(lambda: ev.behavior_state == "double_support", 60)
    _request(probe, "stand_left")
    assert probe.spin_until(lambda: ev.behavior_state == "single_support_left", 120), ev.behavior_state
    _run(probe, ev, 0.3, 30)
    del ev.status[:]
    _push(probe, 0.0, 0.1, force_y=-300.0)
    w = _run(probe, ev, 3.0, 120)
    states = [m.state for m in ev.status]
    assert not w.fell, w.line("fell after the sideways push")
    assert "capture_step_right" in states, sorted(set(states))
    assert ev.behavior_state in ("shifting_to_center", "double_support") and ev.status[-1].ok, ev.status[-1]
    with capsys.disabled():
        print(f"\n[sea drives, lockstep] {w.line('30 N s sideways push on one foot, 3 s after')}")



def _refused(probe, behavior: str) -> str:
    res = _set_behavior(probe, behavior)
    assert not res.accepted, f"{behavior} accepted: {res.reason}"
    return res.reason


@pytest.mark.slow
def test_after_safe_mode_reset_robot_gets_the_robot_standing_again(stack, probe, capsys):
    """Safe damping drops the robot; the lockstep loop runs on while it lies there (the estimator
    answers with no DCM); stand_double is refused with the reason; scripts/reset_robot.py
    (/sim/reset, /state_estimator/reset, stand_double) gets the same processes standing again."""
    import re
    import subprocess
    import sys

    from thor_wbc.params import REPO_ROOT

    run = stack(NODES)
    ev = StackEvaluator(probe)
    assert probe.spin_until(lambda: ev.behavior_state == "double_support", 60)
    _request(probe, "safe")
    ev.window()
    w = _run(probe, ev, 3.0, 60)
    assert w.min_pelvis_height < 0.5 and ev.behavior_state == "safe", w.line("not down in safe damping")
    assert "answered with no DCM (NaN)" in run.node_logs(), "the estimator has the robot down"
    reason = _refused(probe, "stand_double")
    assert ev.behavior_state == "safe" and "/sim/reset" in reason, reason
    out = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "reset_robot.py")], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "/behavior/set: ok: standing again" in out.stdout, out.stdout
    t_reset = float(re.search(r"/sim/reset: ok: reset to the standing keyframe at t=([0-9.]+) s", out.stdout)[1])
    # the probe took nothing while the script ran: first its backlog up to 0.5 s after the reset
    # (the estimator's filters settle on the new start meanwhile)
    assert probe.spin_until(lambda: ev.sim_time >= t_reset + 0.5, 60), ev.sim_time
    ev.window()
    w = _run(probe, ev, 5.0, 120)
    assert not w.fell and ev.behavior_state == "double_support", w.line("after the reset")
    assert w.com_drift_xy < 0.02, w.line("after the reset")
    assert w.pelvis_vel_rms < 0.01 and w.dcm_rms < 0.01, w.line("the estimate did not start afresh")
    with capsys.disabled():
        print(f"\n[ideal drives, lockstep] safe, fallen, scripts/reset_robot.py: {w.line('5 s after')}")
