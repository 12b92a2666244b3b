"""The sim_bridge's 500 Hz sensor messages as serialised CDR, as rclpy serialises them.

``sensor_msgs/JointState``, ``sensor_msgs/Imu``, ``geometry_msgs/WrenchStamped`` and
``rosgraph_msgs/Clock`` are published once per control period. rclpy's publish of a Python
message converts it field by field (~90 µs of CPU per message here, five per sample); these
writers build the bytes directly with :class:`thor_wbc.ros.convert.CdrWriter` and the node
publishes them raw. Only the encoding changes: subscribers receive the same messages
(``tests/unit/test_sensor_cdr.py`` checks them against ``rclpy.serialization``).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from thor_wbc.ros.convert import CdrWriter

_ZERO_COVARIANCE = np.zeros(9)
"""``Imu`` covariances: all zero ("unknown"), as the message's defaults."""


class SensorCdr:
    """Serialises one sample's sensor messages.

    Args:
        joint_names: ``JointState.name`` (constant, serialised once).
        imu_frame: ``Imu.header.frame_id``.
    """

    def __init__(self, joint_names: Sequence[str], imu_frame: str = "imu") -> None:
        self._names = CdrWriter.block(list(joint_names))
        self._imu_frame = imu_frame

    def joint_state(self, stamp_ns: int, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> bytes:
        """``JointState`` (empty frame id): position, velocity, effort in ``joint_names`` order."""
        w = CdrWriter()
        w.header(stamp_ns, "")
        w.raw(self._names)
        w.f64_seq(q)
        w.f64_seq(qd)
        w.f64_seq(tau)
        return w.data()

    def imu(self, stamp_ns: int, quat_wxyz: np.ndarray, gyro: np.ndarray, accel: np.ndarray) -> bytes:
        """``Imu``: orientation from a (w, x, y, z) quaternion, angular velocity, linear acceleration."""
        w = CdrWriter()
        w.header(stamp_ns, self._imu_frame)
        w.f64((quat_wxyz[1], quat_wxyz[2], quat_wxyz[3], quat_wxyz[0]))  # message order x, y, z, w
        w.f64(_ZERO_COVARIANCE)
        w.f64(gyro)
        w.f64(_ZERO_COVARIANCE)
        w.f64(accel)
        w.f64(_ZERO_COVARIANCE)
        return w.data()

    @staticmethod
    def wrench(stamp_ns: int, frame_id: str, wrench: np.ndarray) -> bytes:
        """``WrenchStamped`` from (fx, fy, fz, tx, ty, tz)."""
        w = CdrWriter()
        w.header(stamp_ns, frame_id)
        w.f64(wrench)
        return w.data()

    @staticmethod
    def clock(stamp_ns: int) -> bytes:
        """``rosgraph_msgs/Clock``."""
        w = CdrWriter()
        w.stamp(stamp_ns)
        return w.data()
