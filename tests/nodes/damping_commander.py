#!/usr/bin/env python3
"""A stand-in for the ``gravity_comp`` node written from the contract alone (for swap tests).

It honours the ``gravity_comp`` row of docs/interfaces.md with a different control law —
pure joint damping, no gravity model — the way a user's own node would replace ours.
With ``--wrong-topic`` it publishes its commands on a topic the contract does not name,
which the runner must refuse.
"""
import sys

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from thor_msgs.msg import JointCommand

from thor_wbc.ros.qos import qos


class DampingCommander(Node):
    def __init__(self, command_topic: str) -> None:
        super().__init__("damping_commander")
        self.pub = self.create_publisher(JointCommand, command_topic, qos("stream"))
        self.create_subscription(JointState, "/joint_states", self.on_joints, qos("stream"))
        self.create_subscription(Imu, "/imu", lambda _m: None, qos("stream"))

    def on_joints(self, msg: JointState) -> None:
        cmd = JointCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.sensor_stamp = msg.header.stamp
        cmd.mode = JointCommand.MODE_IMPEDANCE
        cmd.joint_names = list(msg.name)
        n = len(msg.name)
        cmd.effort = [-2.0 * v for v in msg.velocity] if msg.velocity else [0.0] * n
        cmd.velocity = [0.0] * n
        cmd.position = list(msg.position)
        cmd.stiffness = [0.0] * n
        cmd.damping = [2.0] * n
        self.pub.publish(cmd)


def main() -> None:
    wrong = "--wrong-topic" in sys.argv
    rclpy.init(args=sys.argv)
    node = DampingCommander("/joint_command_other" if wrong else "/joint_command")
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
