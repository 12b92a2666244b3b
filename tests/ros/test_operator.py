"""The operator interface through the separate node processes (lockstep, SEA drives over CAN):
``/walk_to`` and ``/follow_waypoints`` with feedback, rejections with reasons, cancel, preemption,
and ``scripts/operator.py`` run as a user runs it."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from walk_watch import WalkWatch

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[2]
NODES = "--nodes=sim_bridge,state_estimator,planner,behavior,wbc_controller,operator"
SEA = "--set=sim_bridge:drive_mode=sea"
KEEP_OUT = "--set=planner:keep_out_circles=[3.0, 3.0, 0.4]"
STEP = 1.2        # s per step (WalkTo override), as in scripts/run.sh


class Goals:
    """Action goals sent from the probe, without blocking: feedback collected, results polled."""

    def __init__(self, probe) -> None:
        from thor_wbc.ros.operator_client import OperatorClient

        self.probe = probe
        self.client = OperatorClient(probe.node, say=lambda _l: None, spin=lambda: probe.executor.spin_once(0.05))

    def walk_to(self, x, y, yaw_deg, step_duration=STEP, q=None):
        from thor_msgs.action import WalkTo

        from thor_wbc.ros.operator_client import pose

        goal = WalkTo.Goal(target=pose(x, y, math.radians(yaw_deg)), step_duration=step_duration)
        if q is not None:
            o = goal.target.pose.orientation
            o.x, o.y, o.z, o.w = q
        return self._send(self.client.walk_client, goal)

    def waypoints(self, poses, step_duration=STEP):
        from thor_msgs.action import FollowWaypoints

        from thor_wbc.ros.operator_client import pose

        goal = FollowWaypoints.Goal(waypoints=[pose(x, y, math.radians(a)) for x, y, a in poses],
                                    step_duration=step_duration)
        return self._send(self.client.waypoints_client, goal)

    def _send(self, client, goal):
        feedback: list = []
        handle = self.client.send(client, goal, lambda m: feedback.append(m.feedback), "the action")
        handle.feedback, handle.future = feedback, handle.get_result_async()
        return handle

    def result(self, handle, timeout: float = 1200.0):
        assert self.probe.spin_until(handle.future.done, timeout), "no action result"
        return handle.future.result().result

    def spin_until_step(self, handle, step: int, timeout: float = 300.0) -> None:
        assert self.probe.spin_until(lambda: any(f.step_index >= step and f.state.startswith("walk/swing")
                                                 for f in handle.feedback), timeout), \
            f"never in the swing of step {step}: {[(f.state, f.step_index) for f in handle.feedback][-5:]}"


def _steps_seen(feedback) -> list[int]:
    return sorted({f.step_index for f in feedback if f.state.startswith("walk/swing")})


@pytest.mark.slow(minutes=3)
def test_walk_to_rejects_bad_goals_walks_cancels_and_preempts(stack, probe, capsys):
    stack(NODES, SEA, KEEP_OUT)
    watch = WalkWatch(probe)
    watch.wait_standing()
    goals = Goals(probe)
    t0 = len(watch.status)
    bad = {"NaN": ((math.nan, 0.0, 0.0), None, "non-finite"),
           "zero quaternion": ((1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), "unit quaternion"),
           "100 m away": ((100.0, 0.0, 0.0), None, "too_far"),
           "inside an obstacle": ((3.0, 3.0, 0.0), None, "goal_in_obstacle"),
           "step duration out of range": ((0.5, 0.0, 0.0), None, "bad_override")}
    for name, ((x, y, a), q, why) in bad.items():
        r = goals.result(goals.walk_to(x, y, a, q=q, step_duration=0.3 if "duration" in name else STEP))
        with capsys.disabled():
            print(f"\n[operator] {name}: {r.outcome}: {r.reason}", end="")
        assert r.outcome == "rejected" and why in r.reason and not r.reached, (name, r.outcome, r.reason)
    assert all(f"{m.behavior}/{m.state}" == "stand/double_support" for m in watch.status[t0:]), \
        "the robot moved on a rejected goal"

    h = goals.walk_to(1.0, 0.3, 45.0)
    r = goals.result(h)
    with capsys.disabled():
        print(f"\n[operator] walk_to (1.0, 0.3, 45 deg): {r.outcome} in {r.steps} steps, "
              f"{r.distance_error * 100:.1f} cm, {math.degrees(r.yaw_error):+.1f} deg; feedback steps "
              f"{_steps_seen(h.feedback)}, ETA at start {h.feedback[0].eta:.1f} s")
    assert r.reached and r.outcome == "reached", (r.outcome, r.reason)
    assert _steps_seen(h.feedback) == list(range(1, r.steps + 1)), "feedback missing for some step"
    assert r.distance_error <= 0.05 and abs(math.degrees(r.yaw_error)) <= 3.0

    # cancel in the swing of step 2: ends standing, squared, within one more step
    h = goals.walk_to(2.0, 0.3, 45.0)
    goals.spin_until_step(h, 2)
    n0 = len(watch.status)
    goals.client._until(h.cancel_goal_async(), 5.0, "cancel")
    r = goals.result(h)
    after = {m.step_index for m in watch.status[n0:] if m.behavior == "walk" and m.state.startswith("swing")}
    with capsys.disabled():
        print(f"[operator] cancel in step 2: {r.outcome} after {r.steps} steps ({r.reason}); swings after it {after}")
    assert r.outcome == "canceled" and watch.state == "stand/double_support", (r.outcome, watch.state)
    assert len(after - {2}) <= 1, f"more than one step after the cancel: {after}"

    # preemption: a new goal in the swing of step 2 takes over at the next landing
    h = goals.walk_to(2.5, 0.3, 0.0)
    goals.spin_until_step(h, 2)
    h2 = goals.walk_to(1.5, 0.6, 90.0)
    r, r2 = goals.result(h), goals.result(h2)
    with capsys.disabled():
        print(f"[operator] preempted: {r.outcome} ({r.reason}); then {r2.outcome} in {r2.steps} steps, "
              f"{r2.distance_error * 100:.1f} cm, {math.degrees(r2.yaw_error):+.1f} deg")
    assert r.outcome == "preempted" and r2.reached, (r.outcome, r2.outcome, r2.reason)

    from thor_msgs.srv import SetBehavior
    goals.client.call(SetBehavior, "/behavior/set", SetBehavior.Request(behavior="safe"))
    assert probe.spin_until(lambda: watch.state.endswith("/safe"), 30.0), watch.state
    r = goals.result(goals.walk_to(1.5, 0.6, 90.0))
    assert r.outcome == "rejected" and "safe" in r.reason, (r.outcome, r.reason)


@pytest.mark.slow(minutes=4)
def test_the_operator_cli_and_follow_waypoints(stack, probe, domain_id, capsys):
    stack(NODES, SEA)
    WalkWatch(probe).wait_standing()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    t = time.monotonic()
    cli = subprocess.run([sys.executable, str(ROOT / "scripts" / "operator.py"), "walk-to", "1.0", "0.0", "0",
                          "--step-duration", str(STEP)], env=env, capture_output=True, text=True, timeout=600)
    with capsys.disabled():
        print(f"\n[operator] CLI walk-to 1.0 0.0 0: exit {cli.returncode} after {time.monotonic() - t:.0f} s; "
              f"{cli.stdout.strip().splitlines()[-1] if cli.stdout.strip() else cli.stderr[-300:]}")
    assert cli.returncode == 0, cli.stdout + cli.stderr
    assert "step 1/" in cli.stdout and "reached" in cli.stdout

    goals = Goals(probe)
    h = goals.waypoints([(1.5, 0.0, 0.0), (1.5, 0.0, 90.0), (1.5, 0.5, 90.0)])
    r = goals.result(h)
    seen = sorted({f.current_waypoint for f in h.feedback})
    with capsys.disabled():
        print(f"[operator] waypoints: {r.outcome}, reached {list(r.reached)} {list(r.reasons)}; feedback on {seen}")
    assert r.outcome == "reached" and list(r.reached) == [True] * 3, list(r.reasons)
    assert seen == [0, 1, 2]


@pytest.mark.alone
def test_the_cli_says_when_no_stack_runs(domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    for args in (["walk-to", "1.0", "0.0", "0"], ["stand"], ["status"]):
        t = time.monotonic()
        cli = subprocess.run([sys.executable, str(ROOT / "scripts" / "operator.py"), *args], env=env,
                             capture_output=True, text=True, timeout=30)
        took = time.monotonic() - t
        assert cli.returncode == 1 and "is the stack running" in cli.stderr, (args, cli.stdout, cli.stderr)
        assert took < 5.0, f"{args}: {took:.1f} s to notice"


def test_the_cli_rejects_a_bad_waypoints_file(tmp_path):
    bad = tmp_path / "route.yaml"
    bad.write_text("- [1.0, 0.0]\n")
    cli = subprocess.run([sys.executable, str(ROOT / "scripts" / "operator.py"), "waypoints", str(bad)],
                         capture_output=True, text=True, timeout=30)
    assert cli.returncode == 2 and "waypoint 1 is not [x, y, yaw_deg]" in cli.stderr, cli.stderr
