"""Client side of the operator interface: the ``/walk_to`` and ``/follow_waypoints`` actions with
progress lines, and the behaviour and simulation services (``scripts/operator.py``).

Every call gives up with :class:`OperatorError` (a sentence saying what is missing) instead of
hanging when the stack is not running.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable

from geometry_msgs.msg import PoseStamped

SERVER_TIMEOUT = 3.0
"""Wall seconds to wait for an action server or service to appear."""


class OperatorError(RuntimeError):
    pass


def pose(x: float, y: float, yaw: float) -> PoseStamped:
    """A stance pose in the world frame (``yaw`` in rad)."""
    m = PoseStamped()
    m.header.frame_id = "world"
    m.pose.position.x, m.pose.position.y = float(x), float(y)
    m.pose.orientation.z, m.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    return m


class OperatorClient:
    """Action and service clients on ``node``; ``spin()`` (default: ``rclpy.spin_once`` of ``node``)
    spins it once for at most 0.05 s."""

    def __init__(self, node, say: Callable[[str], None] = print, spin: Callable[[], None] | None = None) -> None:
        from rclpy.action import ActionClient
        from thor_msgs.action import FollowWaypoints, WalkTo

        self.node, self.say = node, say
        self.walk_client = ActionClient(node, WalkTo, "/walk_to")
        self.waypoints_client = ActionClient(node, FollowWaypoints, "/follow_waypoints")
        self._spin = spin

    def spin(self) -> None:
        if self._spin is not None:
            self._spin()
            return
        import rclpy
        rclpy.spin_once(self.node, timeout_sec=0.05)

    def _until(self, future, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise OperatorError(f"no answer from {what} within {timeout:g} s")
            self.spin()
        return future.result()

    def send(self, client, goal, feedback, name: str):
        """Send ``goal`` to ``client`` (the server must be up); the accepted goal handle."""
        if not self._server_up(client):
            raise OperatorError(f"no {name} action server: is the stack running with the operator node "
                                "(run_stack.py --nodes=...,operator)?")
        handle = self._until(client.send_goal_async(goal, feedback_callback=feedback), SERVER_TIMEOUT, name)
        if not handle.accepted:
            raise OperatorError(f"{name} refused the goal")
        return handle

    def _server_up(self, client) -> bool:
        deadline = time.monotonic() + SERVER_TIMEOUT
        while not client.server_is_ready():
            if time.monotonic() > deadline:
                return False
            self.spin()
        return True

    def run(self, handle, timeout: float):
        """Wait for the result of ``handle`` (wall ``timeout``); Ctrl-C cancels the goal first."""
        future = handle.get_result_async()
        try:
            result = self._until(future, timeout, "the action's result")
        except KeyboardInterrupt:
            self.say("cancelling: the walk stops at the next landing with the feet squared")
            self._until(handle.cancel_goal_async(), SERVER_TIMEOUT, "the cancel request")
            result = self._until(future, timeout, "the action's result")
        return result.result

    def walk_to(self, x: float, y: float, yaw: float, step_duration: float = 0.0, stride: float = 0.0,
                timeout: float = 600.0):
        """Send a ``WalkTo`` goal, print a line per step and state, return its result."""
        from thor_msgs.action import WalkTo

        goal = WalkTo.Goal(target=pose(x, y, yaw), step_duration=float(step_duration), stride=float(stride))
        last = [None]

        def feedback(msg) -> None:
            f = msg.feedback
            if (f.state, f.step_index) != last[0]:
                last[0] = (f.state, f.step_index)
                self.say(f"{f.state:<26} step {f.step_index}/{f.step_count}  {f.distance_left:5.2f} m "
                         f"{math.degrees(f.yaw_left):+6.1f} deg left  ETA {f.eta:5.1f} s")

        return self.run(self.send(self.walk_client, goal, feedback, "/walk_to"), timeout)

    def follow(self, poses: list[tuple[float, float, float]], step_duration: float = 0.0, stride: float = 0.0,
               timeout: float = 1800.0):
        """Send a ``FollowWaypoints`` goal, print progress, return its result."""
        from thor_msgs.action import FollowWaypoints

        goal = FollowWaypoints.Goal(waypoints=[pose(*p) for p in poses], step_duration=float(step_duration),
                                    stride=float(stride))
        last = [None]

        def feedback(msg) -> None:
            f = msg.feedback
            if (f.current_waypoint, f.state, f.step_index) != last[0]:
                last[0] = (f.current_waypoint, f.state, f.step_index)
                self.say(f"waypoint {f.current_waypoint + 1}/{f.waypoint_count}  {f.state:<26} step "
                         f"{f.step_index}/{f.step_count}  {f.distance_left:5.2f} m left")

        return self.run(self.send(self.waypoints_client, goal, feedback, "/follow_waypoints"), timeout)

    def call(self, srv_type, name: str, request, timeout: float = SERVER_TIMEOUT):
        """One service call; :class:`OperatorError` when nobody answers."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=SERVER_TIMEOUT):
                raise OperatorError(f"no service {name}: is the stack running?")
            return self._until(client.call_async(request), timeout, name)
        finally:
            self.node.destroy_client(client)

    def hand_target(self, side: str, frame: str, position, quat_xyzw) -> None:
        """Publish a hand pose target on ``/operator/hand_target/<side>`` once the behaviour listens
        (its answer is in behavior.log and /behavior/status); :class:`OperatorError` when nobody does."""
        from geometry_msgs.msg import PoseStamped

        from thor_wbc.ros.qos import qos
        pub = self.node.create_publisher(PoseStamped, f"/operator/hand_target/{side}", qos("status"))
        try:
            deadline = time.monotonic() + SERVER_TIMEOUT
            while pub.get_subscription_count() == 0:
                if time.monotonic() > deadline:
                    raise OperatorError(f"nobody subscribes to /operator/hand_target/{side}: is the stack running?")
                self.spin()
            msg = PoseStamped()
            msg.header.frame_id = frame
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
            o = msg.pose.orientation
            o.x, o.y, o.z, o.w = (float(v) for v in quat_xyzw)
            pub.publish(msg)
            for _ in range(5):
                self.spin()
        finally:
            self.node.destroy_publisher(pub)

    def latest(self, msg_type, topic: str, qos_name: str, timeout: float = SERVER_TIMEOUT):
        """The next message on ``topic`` (a latched one at once)."""
        from thor_wbc.ros.qos import qos

        got = []
        sub = self.node.create_subscription(msg_type, topic, got.append, qos(qos_name))
        try:
            deadline = time.monotonic() + timeout
            while not got and time.monotonic() < deadline:
                self.spin()
            if not got:
                raise OperatorError(f"nothing on {topic} within {timeout:g} s: is the stack running?")
            return got[-1]
        finally:
            self.node.destroy_subscription(sub)
