"""ROS 2 node ``gravity_comp``: fixed-base gravity compensation + joint damping (bring-up).

Answers every sensor sample (``/joint_states`` + ``/imu`` of one stamp, in any order) with one
``/joint_command`` stamped with it: the gravity part of Eq. (1) from
:class:`thor_wbc.control.gravity_comp.GravityCompensator`, gains in ``params/gravity_comp.yaml``.
Topics: the ``gravity_comp`` rows of docs/interfaces.md; docs/sim_bridge.md ("gravity_comp").
"""
from __future__ import annotations

import array

import numpy as np

from thor_wbc.control.gravity_comp import PARAM_DOCS as GAIN_DOCS, GravityCompensator, GravityCompError
from thor_wbc.params import NodeParams
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros.convert import stamp_to_ns
from thor_wbc.ros.interfaces import GRAVITY_COMP
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params

from rclpy.node import Node  # noqa: E402
from thor_wbc.ros.qos import qos  # noqa: E402
from thor_wbc.ros.throttled_log import ThrottledLog  # noqa: E402

PARAMS = NodeParams("gravity_comp", ("gravity_comp.yaml",), GAIN_DOCS)
"""Every parameter of section ``gravity_comp`` (:data:`thor_wbc.control.gravity_comp.PARAM_DOCS`)."""


class GravityCompNode(Node):
    """Answers each (JointState, Imu) sample pair with a gravity-compensation command."""

    def __init__(self) -> None:
        super().__init__("gravity_comp")
        self._log = ThrottledLog(self.get_logger(), period=2.0)
        from sensor_msgs.msg import Imu, JointState
        from thor_msgs.msg import JointCommand

        params = declare_node_params(self, PARAMS)
        self.ctrl = GravityCompensator.from_params(params)
        topics = {t.name: t for t in (*GRAVITY_COMP.publishes, *GRAVITY_COMP.subscribes)}
        self._pub = self.create_publisher(JointCommand, "/joint_command", qos(topics["/joint_command"].qos))
        self.create_subscription(JointState, "/joint_states", self._on_joints, qos(topics["/joint_states"].qos))
        self.create_subscription(Imu, "/imu", self._on_imu, qos(topics["/imu"].qos))
        self._cmd = JointCommand()
        self._cmd.mode = JointCommand.MODE_IMPEDANCE
        self._cmd.joint_names = list(JOINT_NAMES)
        self._perm: np.ndarray | None = None
        self._names: list[str] | None = None
        self._js = None
        self._quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._imu_stamp = -1
        self._answered = -1
        # A Python-level SIGTERM handler only runs when the executor returns from its wait; with
        # sim time and a dead clock source nothing would wake it, so a steady timer does.
        from rclpy.clock import Clock, ClockType
        self.create_timer(0.5, lambda: None, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info("gravity_comp up")

    def _on_joints(self, msg) -> None:
        if stamp_to_ns(msg.header.stamp) == self._answered:
            # sim_bridge republishes a sample nobody has answered yet (lockstep start-up): our
            # command may have gone out before its subscription matched ours, so send it again
            self._publish(self._cmd)
            return
        self._js = msg
        self._maybe_answer()

    def _on_imu(self, msg) -> None:
        o = msg.orientation
        self._quat[:] = (o.w, o.x, o.y, o.z)
        self._imu_stamp = stamp_to_ns(msg.header.stamp)
        self._maybe_answer()

    def _maybe_answer(self) -> None:
        js = self._js
        if js is None:
            return
        stamp = stamp_to_ns(js.header.stamp)
        if stamp != self._imu_stamp or stamp == self._answered:
            return
        if self._names != list(js.name):
            index = {j: i for i, j in enumerate(js.name)}
            missing = [j for j in JOINT_NAMES if j not in index]
            if missing:
                self._log.error("joints", f"/joint_states lacks joints {missing}")
                return
            self._names = list(js.name)
            self._perm = np.array([index[j] for j in JOINT_NAMES])
        q = np.asarray(js.position)[self._perm]
        try:
            c = self.ctrl.compute(q, self._quat)
        except GravityCompError as exc:
            self._log.error("command", f"no command for t={stamp * 1e-9:.4f}: {exc}")
            return
        cmd = self._cmd
        cmd.header.stamp = js.header.stamp
        cmd.sensor_stamp = js.header.stamp
        cmd.effort, cmd.velocity, cmd.position, cmd.stiffness, cmd.damping = (
            array.array("d", a.tobytes()) for a in (c.effort, c.velocity, c.position, c.stiffness, c.damping))
        if self._publish(cmd):
            self._answered = stamp

    def _publish(self, cmd) -> bool:
        try:
            self._pub.publish(cmd)
        except Exception:
            if self.context.ok():
                raise
            return False  # SIGTERM's shutdown ran in the middle of this callback
        return True


def main() -> None:
    run_node(GravityCompNode)


if __name__ == "__main__":
    main()
