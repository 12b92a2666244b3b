"""The demo's operator: its ROS side (sim-time clock, behaviour status, goal and hand publishers,
service clients) and the timeline it plays (:mod:`demo_scenarios`).

On a gated lockstep simulator (``sim_bridge`` ``lockstep.gated``, the demo's default) the operator
holds the simulation while it acts (:class:`thor_wbc.ros.sim_gate.SimGate`): each request is taken
at the same sample in every run, so two runs of a scenario record the same messages
(``scripts/compare_bags.py``). Otherwise it acts on the running simulation, as soon as it can.
"""
from __future__ import annotations

import math
import time

from demo_scenarios import Step

class Operator:
    """The demo's ROS side: sim-time clock, behaviour status, service clients."""

    def __init__(self, period_ns: int | None = None, check=lambda: None) -> None:
        """``period_ns``: the simulator's control period when it is gated (None: not gated);
        ``check``: called while waiting on the gate (the runner's dead-node check)."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rosgraph_msgs.msg import Clock
        from thor_msgs.msg import BehaviorStatus
        from thor_msgs.srv import Push, SetBehavior

        from thor_wbc.ros.qos import qos

        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # main() handles SIGINT/SIGTERM
        self.rclpy = rclpy
        self.node = rclpy.create_node("demo_operator")
        self.node.set_parameters([Parameter("use_sim_time", value=True)])
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.sim_time = 0.0
        self.state = ""
        self.behavior = ""
        self.node.create_subscription(Clock, "/clock", self._on_clock, qos("stream"))
        if period_ns is None:
            self.node.create_subscription(BehaviorStatus, "/behavior/status", self._on_status, qos("stream"))
        self.set_behavior = self.node.create_client(SetBehavior, "/behavior/set")
        self.push = self.node.create_client(Push, "/sim/push")
        self.Push, self.SetBehavior = Push, SetBehavior
        from geometry_msgs.msg import PoseStamped
        self.goal = self.node.create_publisher(PoseStamped, "/goal_pose", qos("status"))
        self.hand = {side: self.node.create_publisher(PoseStamped, f"/operator/hand_target/{side}", qos("status"))
                     for side in ("left", "right")}
        self.PoseStamped = PoseStamped
        from thor_msgs.msg import FootstepPlan
        self.plan_id = -1
        self.node.create_subscription(FootstepPlan, "/planner/footsteps", self._on_plan, qos("plans"))
        self.gate = None
        if period_ns is not None:
            from thor_wbc.ros.sim_gate import SimGate
            self.gate = SimGate(self.node, self.spin, period_ns, check, on_status=self._on_status)

    def _on_plan(self, msg) -> None:
        self.plan_id = max(self.plan_id, int(msg.plan_id))
    def _on_clock(self, msg) -> None:
        self.sim_time = msg.clock.sec + msg.clock.nanosec * 1e-9

    def _on_status(self, msg) -> None:
        self.state, self.behavior = msg.state, msg.behavior

    def in_state(self, until: str) -> bool:
        """``until`` is a state ("double_support") or a behaviour's state ("walk/double_support")."""
        return until in (self.state, f"{self.behavior}/{self.state}")

    def spin(self, seconds: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def call(self, action: tuple) -> str:
        from geometry_msgs.msg import Point, Vector3

        from thor_wbc.ros.recovery import ResetError, reset_robot
        kind = action[0]
        if kind == "goal":
            _, x, y, yaw = action
            msg = self.PoseStamped()
            msg.header.frame_id = "world"
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(self.sim_time * 1e9), 1_000_000_000)
            msg.pose.position.x, msg.pose.position.y = float(x), float(y)
            msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
            before = self.plan_id
            self.goal.publish(msg)
            if self.gate is not None:
                self._settle(lambda: self.plan_id > before, "the planner's plan")
            return f"goal ({x:.2f}, {y:.2f}, yaw {math.degrees(yaw):.0f} deg) sent"
        if kind == "hand":
            _, side, (x, y, z) = action
            msg = self.PoseStamped()
            msg.header.frame_id = "pelvis"
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), float(z)
            msg.pose.orientation.w = 0.0                      # all zeros: keep the palm's orientation
            self.hand[side].publish(msg)
            if self.gate is not None:
                self._settle(lambda: False, "")
            return f"{side} palm target ({x:.2f}, {y:.2f}, {z:.2f}) m, pelvis frame, sent"
        if kind == "reset":
            try:
                return reset_robot(self.node, self.spin, say=lambda line: print(f"[demo]     {line}", flush=True))
            except ResetError as exc:
                raise RuntimeError(str(exc)) from None
        if kind == "behavior":
            client, req = self.set_behavior, self.SetBehavior.Request(behavior=action[1])
        else:
            _, body, point, force, duration = action
            client, req = self.push, self.Push.Request(body=body, point=Point(x=point[0], y=point[1], z=point[2]),
                                                       force=Vector3(x=force[0], y=force[1], z=force[2]),
                                                       duration=duration)
        if not client.wait_for_service(timeout_sec=10.0):
            raise RuntimeError(f"service {client.srv_name} is not available")
        future = client.call_async(req)
        deadline = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < deadline:
            self.spin()
        if not future.done():
            raise RuntimeError(f"{client.srv_name} did not answer")
        res = future.result()
        if not res.accepted:
            raise RuntimeError(f"{client.srv_name} rejected {action[1:]}: {res.reason}")
        return res.reason

    def _settle(self, arrived, what: str, timeout: float = 10.0, margin: float = 0.2) -> None:
        """Gated: wait (spinning) until ``arrived()``, then ``margin`` more wall seconds for the
        message to reach the other nodes too, before the sim is let on."""
        deadline = time.monotonic() + timeout
        while not arrived():
            self.spin()
            if time.monotonic() > deadline:
                raise RuntimeError(f"{what} did not come within {timeout:g} s")
        end = time.monotonic() + margin
        while time.monotonic() < end:
            self.spin(0.02)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()



def run_timeline(op: Operator, runner, steps: tuple[Step, ...]) -> tuple[dict[str, float], float]:
    """Play the steps on sim time; print progress; return the time of each step from the start
    (events) and the sim time of the start [s]."""
    if op.gate is not None:
        return _run_gated(op, steps)
    events: dict[str, float] = {}
    t_wall0, next_report = time.monotonic(), 0.0
    while op.sim_time <= 0.0:
        op.spin()
        runner.check()
    t0 = op.sim_time
    print(f"[demo] the timeline starts at sim time {t0:.3f} s; t and sim t below count from there "
          "(the nodes' replies quote the sim time itself)", flush=True)
    for k, step in enumerate(steps, 1):
        start = op.sim_time
        if step.action:
            reply = op.call(step.action)
            print(f"[demo] t = {op.sim_time - t0:6.2f} s  {step.label}: {reply}", flush=True)
        else:
            print(f"[demo] t = {op.sim_time - t0:6.2f} s  {step.label} ({step.after:.1f} s)", flush=True)
        events[f"{k}: {step.label.split(' (')[0]}"] = op.sim_time - t0   # listed in full above the plot
        while True:
            now = time.monotonic()
            op.spin()
            runner.check()
            if now >= next_report:
                rtf = (op.sim_time - t0) / max(1e-9, now - t_wall0)
                print(f"[demo]   sim t = {op.sim_time - t0:6.2f} s   behaviour: {op.state:<22} real-time factor "
                      f"{rtf:4.2f}", flush=True)
                next_report = now + 3.0
            waited = op.sim_time - start
            if step.until is not None:
                if op.in_state(step.until) and waited >= step.after:
                    break
                if waited > step.timeout:
                    raise RuntimeError(f"'{step.label}': behaviour still '{op.state}' after {step.timeout:.0f} s")
            elif waited >= step.after:
                break
    return events, t0




UNTIL_QUANTUM_NS = 20_000_000
"""Gated: a step that waits for a behaviour state checks it every this much sim time [ns]."""


def _run_gated(op: Operator, steps: tuple[Step, ...]) -> tuple[dict[str, float], float]:
    """:func:`run_timeline` on a gated simulator: the sim is held whenever the operator looks or acts."""
    gate = op.gate
    t0 = gate.wait_first()
    op.sim_time = t0 * 1e-9
    print(f"[demo] the timeline starts at sim time {t0 * 1e-9:.3f} s on a gated simulator: every request is taken "
          "at the same sample in every run", flush=True)
    events: dict[str, float] = {}
    t_wall0, next_report = time.monotonic(), 0.0
    for k, step in enumerate(steps, 1):
        start = gate.t_ns
        at = (start - t0) * 1e-9
        if step.action:
            print(f"[demo] t = {at:6.2f} s  {step.label}: {op.call(step.action)}", flush=True)
        else:
            print(f"[demo] t = {at:6.2f} s  {step.label} ({step.after:.1f} s)", flush=True)
        events[f"{k}: {step.label.split(' (')[0]}"] = at
        after_ns = round(step.after * 1e9)
        while True:
            waited = gate.t_ns - start
            if waited >= after_ns and (step.until is None or op.in_state(step.until)):
                break
            if step.until is not None and waited > step.timeout * 1e9:
                raise RuntimeError(f"'{step.label}': behaviour still '{op.state}' after {step.timeout:.0f} s")
            gate.advance(min(start + after_ns, gate.t_ns + 1_000_000_000) if waited < after_ns
                         else gate.t_ns + UNTIL_QUANTUM_NS)
            op.sim_time = gate.t_ns * 1e-9
            now = time.monotonic()
            if now >= next_report:
                rtf = (gate.t_ns - t0) * 1e-9 / max(1e-9, now - t_wall0)
                print(f"[demo]   sim t = {(gate.t_ns - t0) * 1e-9:6.2f} s   behaviour: {op.state:<22} real-time "
                      f"factor {rtf:4.2f}", flush=True)
                next_report = now + 3.0
    return events, t0 * 1e-9
