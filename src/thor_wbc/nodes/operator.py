"""Operator node: the ``/walk_to`` and ``/follow_waypoints`` actions (``thor_msgs/action/WalkTo``,
``FollowWaypoints``), in the pattern of nav2's ``NavigateToPose`` and ``FollowWaypoints``.

Thin shell around :mod:`thor_wbc.operator`: checks a goal, plans it with ``/planner/plan_goal``
and follows the walk on ``/behavior/status``; cancel and preemption send ``stop``. Not in the
lockstep chain. Topics: the ``operator`` rows of docs/interfaces.md; what happens to a goal:
docs/operator.md.
"""
from __future__ import annotations

import math
import threading
import time

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from geometry_msgs.msg import PoseArray
from rclpy.node import Node
from thor_msgs.action import FollowWaypoints, WalkTo
from thor_msgs.msg import BehaviorStatus
from thor_msgs.srv import PlanGoal, SetBehavior

from thor_wbc.operator import GoalError, Outcome, Status, WalkResult, WalkTracker, check_standing, check_target
from thor_wbc.params import NodeParams, ParamDoc
from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.convert import stamp_to_sec
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params
from thor_wbc.ros.qos import qos

PARAMS = NodeParams("operator", ("operator.yaml",), {
    "distance_tolerance": ParamDoc("a walk has reached its target when the stance centre is within this of it", "m",
                                   ge=0),
    "yaw_tolerance_deg": ParamDoc("a walk has reached its target only with its heading within this of the "
                                  "target's too", "deg", ge=0),
    "start_timeout": ParamDoc("sim time for the behaviour to start walking an accepted plan, else the goal fails",
                              "s", ge=0),
    "settle_timeout": ParamDoc("wall time to wait for a preempted walk to stop and the robot to stand (lockstep may "
                               "be slow)", "s", ge=0),
    "service_timeout": ParamDoc("wall time for the planner's and the behaviour's service answers", "s", gt=0),
    "status_timeout": ParamDoc("wall time without /behavior/status before a walk is failed", "s", gt=0),
    "feedback_period": ParamDoc("wall time between feedback messages (also sent on every step and state change)",
                                "s", ge=0),
})
"""Every parameter of the node (read by the node itself)."""


def status_from_msg(m: BehaviorStatus) -> Status:
    return Status(stamp_to_sec(m.header.stamp), m.behavior, m.state, bool(m.ok), m.message, float(m.time_in_state),
                  int(m.step_index), int(m.step_count), float(m.distance_left), float(m.yaw_left), int(m.plan_id))


class OperatorNode(Node):
    def __init__(self) -> None:
        super().__init__("operator")
        p = declare_node_params(self, PARAMS)
        self.p = p
        self.group = ReentrantCallbackGroup()
        self.cond = threading.Condition()
        self.status: Status | None = None
        self.status_wall = 0.0
        self.status_stamp = None                  # header stamp of the last status (sim time)
        self.tracker: WalkTracker | None = None
        self.owner: object | None = None          # the goal that has (or is next to get) the robot
        self.busy = False                         # a goal's walk is running
        self.pub_targets = self.create_publisher(PoseArray, itf.OPERATOR_TARGETS.name, qos(itf.OPERATOR_TARGETS.qos))
        self._targets([])
        self.create_subscription(BehaviorStatus, itf.BEHAVIOR_STATUS.name, self._on_status,
                                 qos(itf.BEHAVIOR_STATUS.qos), callback_group=self.group)
        self.plan_client = self.create_client(PlanGoal, "/planner/plan_goal", callback_group=self.group)
        self.set_client = self.create_client(SetBehavior, "/behavior/set", callback_group=self.group)
        for kind, name, execute in ((WalkTo, "/walk_to", self._execute_walk_to),
                                    (FollowWaypoints, "/follow_waypoints", self._execute_waypoints)):
            ActionServer(self, kind, name, execute_callback=execute, callback_group=self.group,
                         goal_callback=lambda _g: GoalResponse.ACCEPT,
                         cancel_callback=lambda _g: CancelResponse.ACCEPT)

    def _targets(self, poses) -> None:
        """The stance poses still to walk to, for viewers (``/operator/targets``)."""
        msg = PoseArray(poses=[p.pose for p in poses])
        msg.header.frame_id = "world"
        msg.header.stamp = self.status_stamp if self.status is not None else msg.header.stamp
        self.pub_targets.publish(msg)

    # -- inputs ----------------------------------------------------------------------------------
    def _on_status(self, msg: BehaviorStatus) -> None:
        s = status_from_msg(msg)
        self.status_stamp = msg.header.stamp
        with self.cond:
            self.status, self.status_wall = s, time.monotonic()
            if self.tracker is not None:
                self.tracker.update(s)

    # -- actions ---------------------------------------------------------------------------------
    def _execute_walk_to(self, handle) -> WalkTo.Result:
        g = handle.request
        fb = WalkTo.Feedback()

        def feedback(f) -> None:
            fb.state, fb.step_index, fb.step_count = f.state, f.step_index, f.step_count
            fb.distance_left, fb.yaw_left, fb.eta = f.distance_left, f.yaw_left, f.eta
            handle.publish_feedback(fb)

        r = self._walk(handle, g.target, g.step_duration, g.stride, feedback, [g.target])
        self._finish(handle, r)
        out = WalkTo.Result(reached=r.reached, outcome=r.outcome.value, reason=r.reason, steps=r.steps)
        out.distance_error, out.yaw_error = r.distance_error, r.yaw_error
        return out

    def _execute_waypoints(self, handle) -> FollowWaypoints.Result:
        g = handle.request
        fb = FollowWaypoints.Feedback(waypoint_count=len(g.waypoints))
        reached, reasons, last = [], [], WalkResult(Outcome.REJECTED, "no waypoints")
        for i, pose in enumerate(g.waypoints):
            def feedback(f, i=i) -> None:
                fb.current_waypoint, fb.state, fb.step_index, fb.step_count = i, f.state, f.step_index, f.step_count
                fb.distance_left, fb.yaw_left = f.distance_left, f.yaw_left
                handle.publish_feedback(fb)

            last = self._walk(handle, pose, g.step_duration, g.stride, feedback, g.waypoints[i:])
            self.get_logger().info(f"waypoint {i + 1} of {len(g.waypoints)}: {last.outcome.value} {last.reason}")
            reached.append(last.reached)
            reasons.append("" if last.reached else f"{last.outcome.value}: {last.reason}")
            if last.outcome in (Outcome.CANCELED, Outcome.PREEMPTED, Outcome.FAILED):
                break
        reached += [False] * (len(g.waypoints) - len(reached))
        reasons += ["not tried"] * (len(g.waypoints) - len(reasons))
        if last.outcome in (Outcome.CANCELED, Outcome.PREEMPTED, Outcome.FAILED):
            outcome = last
        elif all(reached) and reached:
            outcome = WalkResult(Outcome.REACHED)
        else:
            outcome = WalkResult(Outcome.MISSED if any(reached) else last.outcome, last.reason)
        self._finish(handle, outcome)
        return FollowWaypoints.Result(reached=reached, reasons=reasons, outcome=outcome.outcome.value)

    def _finish(self, handle, r: WalkResult) -> None:
        with self.cond:
            idle = self.owner is handle                  # not preempted: nothing left to walk to
        if idle:
            self._targets([])
        self.get_logger().info(f"goal {bytes(handle.goal_id.uuid).hex()[:8]}: {r.outcome.value}"
                               + (f" ({r.reason})" if r.reason else ""))
        if r.outcome is Outcome.CANCELED and handle.is_cancel_requested:
            handle.canceled()
        elif r.reached:
            handle.succeed()
        else:
            handle.abort()

    # -- one walk --------------------------------------------------------------------------------
    def _walk(self, handle, pose, step_duration: float, stride: float, feedback, targets) -> WalkResult:
        """Check, plan and follow one target pose for ``handle``; preempt whatever walks now.

        ``targets`` (this pose and any after it) go to ``/operator/targets`` once the goal owns
        the robot, so a refused goal never replaces the targets of the walk under way."""
        q = pose.pose.orientation
        try:
            check_target(pose.header.frame_id, pose.pose.position.x, pose.pose.position.y, (q.x, q.y, q.z, q.w),
                         step_duration, stride)
        except GoalError as exc:
            return WalkResult(Outcome.REJECTED, str(exc))
        why = self._take_robot(handle)
        if why:
            return WalkResult(Outcome.PREEMPTED if "newer goal" in why else Outcome.FAILED, why)
        self._targets(targets)
        try:
            return self._plan_and_follow(handle, pose, step_duration, stride, feedback)
        finally:
            with self.cond:
                self.busy, self.tracker = False, None
                self.cond.notify_all()

    def _take_robot(self, handle) -> str:
        """Become the owner; a walking owner is stopped (preempted) and waited for while the stack
        answers. Returns "" once this goal may walk, else why not."""
        with self.cond:
            self.owner = handle
            if self.tracker is not None and self.tracker.stop_reason is None:
                self.tracker.stop(Outcome.PREEMPTED)
            deadline = time.monotonic() + float(self.p["settle_timeout"])
            while self.busy and self.owner is handle:
                if time.monotonic() > deadline or time.monotonic() - self.status_wall > float(self.p["status_timeout"]):
                    return f"the walk it preempts did not stop within {self.p['settle_timeout']} s"
                self.cond.wait(0.05)
            if self.owner is not handle:
                return "preempted by a newer goal before it started"
            self.busy = True
            return ""

    def _plan_and_follow(self, handle, pose, step_duration, stride, feedback) -> WalkResult:
        try:
            self._wait_standing()
            with self.cond:
                check_standing(self.status)
        except GoalError as exc:
            return WalkResult(Outcome.REJECTED, str(exc))
        req = PlanGoal.Request(goal=pose, step_duration=float(step_duration), stride=float(stride))
        answer = self._call(self.plan_client, req, "the planner (/planner/plan_goal)")
        if isinstance(answer, str):
            return WalkResult(Outcome.REJECTED, answer)
        if not answer.accepted:
            return WalkResult(Outcome.REJECTED, answer.reason)
        tracker = WalkTracker(answer.plan_id, answer.step_count, answer.step_duration, answer.duration,
                              float(self.p["distance_tolerance"]), math.radians(float(self.p["yaw_tolerance_deg"])),
                              float(self.p["start_timeout"]))
        with self.cond:
            self.tracker = tracker
        return self._follow(handle, tracker, feedback)

    def _follow(self, handle, tracker: WalkTracker, feedback) -> WalkResult:
        stop_sent, last_fb, last_key = False, 0.0, None
        while True:
            with self.cond:
                if handle.is_cancel_requested and tracker.stop_reason is None:
                    tracker.stop(Outcome.CANCELED)
                if self.owner is not handle and tracker.stop_reason is None:
                    tracker.stop(Outcome.PREEMPTED)
                result, fb, walking, quiet = (tracker.result, tracker.feedback, tracker.walking,
                                              time.monotonic() - self.status_wall)
            if result is not None:
                return result
            if quiet > float(self.p["status_timeout"]):
                return WalkResult(Outcome.FAILED, f"no /behavior/status for {quiet:.0f} s: is the stack running?")
            if tracker.stop_reason is not None and walking and not stop_sent:
                answer = self._call(self.set_client, SetBehavior.Request(behavior="stop"), "the behaviour")
                stop_sent = True
                self.get_logger().info(f"stop ({tracker.stop_reason.value}): "
                                       f"{answer if isinstance(answer, str) else answer.reason}")
            if fb is not None:
                key = (fb.state, fb.step_index)
                if key != last_key or time.monotonic() - last_fb > float(self.p["feedback_period"]):
                    feedback(fb)
                    last_key, last_fb = key, time.monotonic()
            time.sleep(0.01)

    def _wait_standing(self) -> None:
        """After a preempted walk the stop is still landing: wait (wall time) for the stand."""
        deadline = time.monotonic() + float(self.p["settle_timeout"])
        while time.monotonic() < deadline:
            with self.cond:
                s = self.status
            if s is None or s.safe or s.behavior != "walk":
                return
            time.sleep(0.02)

    def _call(self, client, request, who: str):
        """A service answer, or why there is none (str)."""
        timeout = float(self.p["service_timeout"])
        if not client.wait_for_service(timeout_sec=timeout):
            return f"{who} does not answer: is it running?"
        future = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.005)
        return future.result() if future.done() else f"{who} did not answer within {timeout:g} s"


def main() -> None:
    from rclpy.executors import MultiThreadedExecutor

    run_node(OperatorNode, executor=lambda node: MultiThreadedExecutor(num_threads=4, context=node.context))


if __name__ == "__main__":
    main()
