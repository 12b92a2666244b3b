"""Watching a walk from the test process: goals on ``/goal_pose``, the walk's progress from
``/behavior/status``, DCM tracking and QP fallbacks from ``/wbc/diagnostics``, pushes through
``/sim/push``. Used by the topic-level walking tests (the nodes run as separate processes)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from thor_wbc.behavior.walk import HEEL_STRIKE_MESSAGE as HEEL_STRIKE, WALK_DONE_MESSAGE as WALK_DONE
from thor_wbc.evaluation import rms_from_squares
from thor_wbc.ros.convert import stamp_to_ns


@dataclass
class WalkResult:
    """One walk as seen on the topics (SI units unless named)."""

    done: bool = False
    steps: int = 0
    heel_strikes: list = field(default_factory=list)     # (side, x, y, error [m]) in order
    goal_distance: float = math.nan                        # final stance centre to goal [m]
    goal_yaw: float = math.nan                             # [deg]
    dcm_rms: float = math.nan
    qp_fallbacks: int = 0
    ticks: int = 0
    states: list = field(default_factory=list)             # (sim time, behaviour/state) transitions
    messages: list = field(default_factory=list)
    adjustments: int = 0
    toe_offs: int = 0
    final_state: str = ""
    swings: list = field(default_factory=list)             # (side, duration [s]) of every swing, in order

    @property
    def foothold_error_max(self) -> float:
        return max((e for *_, e in self.heel_strikes), default=math.nan)

    def line(self, name: str) -> str:
        return (f"{name}: {'done' if self.done else 'NOT done'} in {self.steps} steps, {len(self.heel_strikes)} heel "
                f"strikes, footholds within {self.foothold_error_max * 100:.1f} cm of their targets, stance centre "
                f"{self.goal_distance * 100:.1f} cm and {self.goal_yaw:+.1f} deg from the goal, DCM RMS error "
                f"{self.dcm_rms * 1e3:.1f} mm, QP fallbacks {self.qp_fallbacks} of {self.ticks} ticks, "
                f"{self.adjustments} adjusted landings, {self.toe_offs} toe-offs; final state {self.final_state}")


class WalkWatch:
    """Subscribes the probe to the behaviour status and the controller diagnostics."""

    def __init__(self, probe) -> None:
        from geometry_msgs.msg import PoseStamped
        from thor_msgs.msg import BehaviorStatus, ControllerDiagnostics

        from thor_wbc.ros.qos import qos
        self.probe = probe
        self.status = probe.collect("/behavior/status", BehaviorStatus, depth=5000)
        self.diag = probe.collect("/wbc/diagnostics", ControllerDiagnostics, depth=5000)
        self.goal_pub = probe.node.create_publisher(PoseStamped, "/goal_pose", qos("status"))
        self.PoseStamped = PoseStamped

    @property
    def state(self) -> str:
        return f"{self.status[-1].behavior}/{self.status[-1].state}" if self.status else ""

    @property
    def sim_time(self) -> float:
        return stamp_to_ns(self.status[-1].header.stamp) * 1e-9 if self.status else 0.0

    def wait_standing(self, timeout: float = 90.0) -> None:
        assert self.probe.spin_until(lambda: self.state == "stand/double_support" and self.sim_time > 1.0, timeout), \
            f"the robot does not stand: {self.state}"

    def send_goal(self, x: float, y: float, yaw: float) -> None:
        msg = self.PoseStamped()
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y = float(x), float(y)
        msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
        self.goal_pub.publish(msg)

    def walk(self, goal: tuple[float, float, float], wall_timeout: float, during=None) -> WalkResult:
        """Send ``goal``, spin until the walk ends (back in the stand behaviour, or safe);
        ``during(watch)`` is called on every spin (e.g. to push mid-swing)."""
        self.status.clear()
        self.diag.clear()
        self.send_goal(*goal)
        started = self.probe.spin_until(lambda: self.state.startswith("walk/"), 30.0)
        assert started, f"the walk did not start: {self.state} {self.status[-1].message if self.status else ''}"

        def finished() -> bool:
            if during is not None:
                during(self)
            s = self.state
            return s.startswith("stand/") or s.endswith("/safe")

        self.probe.spin_until(finished, wall_timeout)
        self.probe.spin_for(0.5)
        return self.result()

    def result(self) -> WalkResult:
        r = WalkResult(final_state=self.state)
        last_state, last_msg, last_heel = "", "", ""
        walk_stamps = []
        for m in self.status:
            state = f"{m.behavior}/{m.state}"
            if state != last_state:
                t = stamp_to_ns(m.header.stamp) * 1e-9
                if r.states and r.states[-1][1].startswith("walk/swing_"):
                    r.swings.append((r.states[-1][1].split("_")[-1], t - r.states[-1][0]))
                r.states.append((t, state))
                last_state = state
            if m.behavior == "walk":
                walk_stamps.append(stamp_to_ns(m.header.stamp))
            if m.message != last_msg:
                last_msg = m.message
                r.messages.append(m.message)
                h = HEEL_STRIKE.search(m.message)
                if h is not None and h[0] != last_heel:       # reported again with the plan that answers it
                    last_heel = h[0]
                    r.heel_strikes.append((h[1], float(h[2]), float(h[3]), float(h[4]) * 0.01))
                if (d := WALK_DONE.search(m.message)) is not None:
                    r.done, r.steps = True, int(d[1])
                    r.goal_distance, r.goal_yaw = float(d[2]) * 0.01, float(d[3])
                elif "landing point moved" in m.message:
                    r.adjustments += 1
                elif m.message.startswith("toe-off"):
                    r.toe_offs += 1
        if walk_stamps:
            lo, hi = min(walk_stamps), max(walk_stamps)
            err, fallbacks = [], 0
            for d in self.diag:
                t = stamp_to_ns(d.header.stamp)
                if lo <= t <= hi:
                    err.append((d.dcm.x - d.dcm_reference.x) ** 2 + (d.dcm.y - d.dcm_reference.y) ** 2)
                    fallbacks += d.status != 0
            r.ticks, r.qp_fallbacks = len(err), fallbacks
            r.dcm_rms = rms_from_squares(err)
        return r


def push(probe, force: tuple[float, float, float], duration: float, body: str = "pelvis",
         point: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str:
    """``/sim/push`` (world-frame force [N] for ``duration`` [s] at ``point`` of ``body``); its reply."""
    from geometry_msgs.msg import Point, Vector3
    from thor_msgs.srv import Push
    client = probe.node.create_client(Push, "/sim/push")
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(Push.Request(body=body, point=Point(x=point[0], y=point[1], z=point[2]),
                                            force=Vector3(x=force[0], y=force[1], z=force[2]), duration=duration))
    assert probe.spin_until(future.done, 10)
    assert future.result().accepted, future.result().reason
    return future.result().reason
