#!/usr/bin/env python3
"""A stand-in for ``state_estimator`` written from docs/interfaces.md, docs/lockstep.md and the
``.msg`` files only: it reports the simulator's ground truth (swap tests).

It honours the estimator's row: subscribes to every input (``/ground_truth/*`` besides), offers
``/state_estimator/reset``, and answers each sensor sample once it has that sample's joint states
and ground truth, with ``/state/robot`` (world-aligned pelvis twist, CoM and its velocity, the
DCM ξ = x + ẋ/ω with ω = √(g / (z_com − z_support)), linear momentum m ẋ, the eight sole corners
in the contract's order at their current positions) and ``/state/odom`` (twist in the pelvis frame).
It uses the robot model for the corners' positions and the mass, not the project's estimator.
"""
import math

import numpy as np
from rclpy.node import Node

from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.robot import CONTACT_NAMES, JOINT_NAMES
from thor_wbc.ros.graph import message_class
from thor_wbc.ros.interfaces import STATE_ESTIMATOR
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.qos import qos

G = 9.81


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _rot(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class TruthEstimator(Node):
    def __init__(self) -> None:
        super().__init__("truth_estimator")
        from geometry_msgs.msg import Point, PointStamped
        from nav_msgs.msg import Odometry
        from std_srvs.srv import Trigger
        from thor_msgs.msg import RobotState

        self.robot = RobotDynamics.from_mjcf()
        self.RobotState, self.Point = RobotState, Point
        self.pub = self.create_publisher(RobotState, "/state/robot", qos("stream"))
        self.pub_odom = self.create_publisher(Odometry, "/state/odom", qos("stream"))
        self.joints, self.odom, self.com, self.ft = {}, {}, {}, {"/ft/left": {}, "/ft/right": {}}
        for t in STATE_ESTIMATOR.subscribes:
            cb = {"/joint_states": self.on_joints, "/behavior/contacts": self.on_contacts}.get(t.name)
            if t.name in self.ft:
                cb = (lambda m, name=t.name: self.ft[name].__setitem__(_ns(m.header.stamp), m.wrench.force.z))
            self.create_subscription(message_class(t.type), t.name, cb or (lambda _m: None), qos(t.qos))
        self.create_subscription(Odometry, "/ground_truth/odom", self.on_odom, qos("stream"))
        self.create_subscription(PointStamped, "/ground_truth/com", self.on_com, qos("stream"))
        self.create_service(Trigger, "/state_estimator/reset", self.on_reset)
        self.active, self.phase, self.mu = [True] * len(CONTACT_NAMES), 0, 0.0
        self.last = None                    # (stamp, com) of the previous answer: CoM velocity
        self.answered: dict[int, tuple] = {}

    def on_reset(self, _req, res):
        self.last = None
        res.success, res.message = True, "truth estimator: nothing latched"
        return res

    def on_contacts(self, msg) -> None:
        by_name = dict(zip(msg.names, msg.active))
        self.active = [bool(by_name.get(n, False)) for n in CONTACT_NAMES]
        self.phase, self.mu = msg.phase, msg.friction_coefficient

    def on_joints(self, msg) -> None:
        self.joints[_ns(msg.header.stamp)] = msg
        self.try_answer(_ns(msg.header.stamp))

    def on_odom(self, msg) -> None:
        self.odom[_ns(msg.header.stamp)] = msg
        self.try_answer(_ns(msg.header.stamp))

    def on_com(self, msg) -> None:
        self.com[_ns(msg.header.stamp)] = msg
        self.try_answer(_ns(msg.header.stamp))

    def try_answer(self, k: int) -> None:
        if k in self.answered:              # a repeated sample (the simulator's start-up): the same answer
            if k in self.joints and k in self.odom and k in self.com:
                for d in (self.joints, self.odom, self.com):
                    d.pop(k, None)
                state, odom = self.answered[k]
                self.pub.publish(state)
                self.pub_odom.publish(odom)
            return
        if not (k in self.joints and k in self.odom and k in self.com):
            return
        js, od, cm = self.joints.pop(k), self.odom.pop(k), self.com.pop(k)
        for d in (self.joints, self.odom, self.com, *self.ft.values()):
            for old in [s for s in d if s < k]:
                del d[old]
        index = {n: i for i, n in enumerate(js.name)}
        q_j = np.array([js.position[index[n]] for n in JOINT_NAMES])
        qd_j = np.array([js.velocity[index[n]] for n in JOINT_NAMES])
        p, o = od.pose.pose.position, od.pose.pose.orientation
        quat = np.array([o.x, o.y, o.z, o.w])
        R = _rot(quat)
        lin = R @ np.array([od.twist.twist.linear.x, od.twist.twist.linear.y, od.twist.twist.linear.z])
        ang = R @ np.array([od.twist.twist.angular.x, od.twist.twist.angular.y, od.twist.twist.angular.z])
        self.robot.update(np.concatenate([[p.x, p.y, p.z], quat, q_j]), np.zeros(self.robot.nv))
        corners = [self.robot.placement(n).translation.copy() for n in CONTACT_NAMES]
        com = np.array([cm.point.x, cm.point.y, cm.point.z])
        vcom = np.zeros(3) if self.last is None else (com - self.last[1]) / max(1e-9, (k - self.last[0]) * 1e-9)
        self.last = (k, com)
        support = [c[2] for c, a in zip(corners, self.active) if a] or [min(c[2] for c in corners)]
        z_support = float(np.mean(support))
        omega = math.sqrt(G / max(1e-3, com[2] - z_support))
        s = self.RobotState()
        s.header.stamp = s.sensor_stamp = js.header.stamp
        s.header.frame_id = "world"
        s.pelvis_pose = od.pose.pose
        (s.pelvis_twist.linear.x, s.pelvis_twist.linear.y, s.pelvis_twist.linear.z) = map(float, lin)
        (s.pelvis_twist.angular.x, s.pelvis_twist.angular.y, s.pelvis_twist.angular.z) = map(float, ang)
        s.joint_names, s.position, s.velocity = list(JOINT_NAMES), list(map(float, q_j)), list(map(float, qd_j))
        s.com.x, s.com.y, s.com.z = map(float, com)
        s.com_velocity.x, s.com_velocity.y, s.com_velocity.z = map(float, vcom)
        s.dcm.x, s.dcm.y, s.dcm.z = map(float, com + vcom / omega)
        s.omega = omega
        lm = self.robot.mass * vcom
        s.linear_momentum.x, s.linear_momentum.y, s.linear_momentum.z = map(float, lm)
        s.support_height = z_support
        s.foot_normal_force = [float(self.ft["/ft/left"].get(k, 0.0)), float(self.ft["/ft/right"].get(k, 0.0))]
        s.contacts.header = s.header
        s.contacts.phase = self.phase
        s.contacts.names, s.contacts.active = list(CONTACT_NAMES), list(self.active)
        s.contacts.positions = [self.Point(x=float(c[0]), y=float(c[1]), z=float(c[2])) for c in corners]
        s.contacts.friction_coefficient = self.mu
        self.pub.publish(s)
        od.header.frame_id, od.child_frame_id = "world", "pelvis"
        self.pub_odom.publish(od)
        self.answered = {k: (s, od)}


def main() -> None:
    run_node(TruthEstimator)


if __name__ == "__main__":
    main()
