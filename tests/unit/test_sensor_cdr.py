"""sim_bridge.sensor_cdr writes the messages rclpy serialises: same length, same layout, and
deserialised equal (rclpy leaves its alignment padding uninitialised, so bytes are not compared)."""
from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from sim_bridge.sensor_cdr import SensorCdr
from thor_wbc.robot import JOINT_NAMES

STAMPS = [0, 2_000_000, 1_797_550_352_840_276_511]


def assert_same_message(data: bytes, msg) -> None:
    assert isinstance(data, bytes)
    assert len(data) == len(serialize_message(msg))
    assert deserialize_message(data, type(msg)) == msg


def _time(msg_stamp, ns: int) -> None:
    msg_stamp.sec, msg_stamp.nanosec = divmod(ns, 1_000_000_000)


@pytest.mark.parametrize("stamp", STAMPS)
def test_joint_state_bytes_match_rclpy(stamp):
    rng = np.random.default_rng(stamp % 1000)
    q, qd, tau = (rng.normal(size=len(JOINT_NAMES)) for _ in range(3))
    m = JointState(name=list(JOINT_NAMES), position=q.tolist(), velocity=qd.tolist(), effort=tau.tolist())
    _time(m.header.stamp, stamp)
    assert_same_message(SensorCdr(JOINT_NAMES).joint_state(stamp, q, qd, tau), m)


@pytest.mark.parametrize("stamp", STAMPS)
def test_imu_bytes_match_rclpy(stamp):
    rng = np.random.default_rng(1)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    gyro, accel = rng.normal(size=3), rng.normal(size=3)
    m = Imu()
    m.header.frame_id = "imu"
    _time(m.header.stamp, stamp)
    o = m.orientation
    o.w, o.x, o.y, o.z = (float(v) for v in quat)
    av, la = m.angular_velocity, m.linear_acceleration
    av.x, av.y, av.z = (float(v) for v in gyro)
    la.x, la.y, la.z = (float(v) for v in accel)
    assert_same_message(SensorCdr(JOINT_NAMES, imu_frame="imu").imu(stamp, quat, gyro, accel), m)


@pytest.mark.parametrize("frame", ["l_ft", "r_ft"])
def test_wrench_and_clock_bytes_match_rclpy(frame):
    w = np.array([1.5, -2.0, 600.25, 0.1, -0.2, 0.3])
    m = WrenchStamped()
    m.header.frame_id = frame
    _time(m.header.stamp, STAMPS[2])
    f, t = m.wrench.force, m.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in w)
    assert_same_message(SensorCdr.wrench(STAMPS[2], frame, w), m)
    c = Clock()
    _time(c.clock, STAMPS[2])
    assert_same_message(SensorCdr.clock(STAMPS[2]), c)
