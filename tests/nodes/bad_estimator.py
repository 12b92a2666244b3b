#!/usr/bin/env python3
"""A stand-in for the ``state_estimator`` node that breaks its contract in one chosen way (swap tests).

    --best-effort   publishes /state/robot best-effort (the contract: reliable)
    --no-reset      does not offer /state_estimator/reset
    --malformed     answers every sample with a RobotState whose contacts name no points

Otherwise it subscribes to every input of the row and answers each /joint_states with the
joint angles and a pelvis at rest, the way a careless user's node would.
"""
import sys

from rclpy.node import Node
from rclpy.qos import ReliabilityPolicy

from thor_wbc.ros.interfaces import STATE_ESTIMATOR
from thor_wbc.ros.graph import message_class
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.qos import qos


class BadEstimator(Node):
    def __init__(self, flags: set[str]) -> None:
        super().__init__("bad_estimator")
        from nav_msgs.msg import Odometry
        from thor_msgs.msg import RobotState

        self.flags = flags
        robot_qos = qos("stream")
        if "--best-effort" in flags:
            robot_qos.reliability = ReliabilityPolicy.BEST_EFFORT
        self.pub = self.create_publisher(RobotState, "/state/robot", robot_qos)
        self.odom = self.create_publisher(Odometry, "/state/odom", qos("stream"))
        for t in STATE_ESTIMATOR.subscribes:
            cb = self.on_joints if t.name == "/joint_states" else (lambda _m: None)
            self.create_subscription(message_class(t.type), t.name, cb, qos(t.qos))
        if "--no-reset" not in flags:
            from std_srvs.srv import Trigger
            self.create_service(Trigger, "/state_estimator/reset", lambda _q, r: r)
        self.RobotState = RobotState

    def on_joints(self, msg) -> None:
        s = self.RobotState()
        s.header.stamp = s.sensor_stamp = msg.header.stamp
        s.header.frame_id = "world"
        s.joint_names, s.position, s.velocity = list(msg.name), list(msg.position), [0.0] * len(msg.name)
        s.pelvis_pose.position.z, s.pelvis_pose.orientation.w = 1.0, 1.0
        s.com.z = s.dcm.z = 0.9
        s.omega = 3.3
        if "--malformed" not in self.flags:         # else contacts with no names, flags or positions
            from geometry_msgs.msg import Point

            from thor_wbc.robot import CONTACT_NAMES
            s.contacts.names, s.contacts.active = list(CONTACT_NAMES), [True] * len(CONTACT_NAMES)
            s.contacts.positions = [Point() for _ in CONTACT_NAMES]
        self.pub.publish(s)


def main() -> None:
    run_node(lambda: BadEstimator(set(a for a in sys.argv[1:] if a.startswith("--") and a != "--ros-args")))


if __name__ == "__main__":
    main()
