"""Conversions between ROS messages and the numpy/dataclass types of the cores."""
from __future__ import annotations

import array
import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, Vector3


def stamp_to_sec(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def sec_to_stamp(t: float) -> Time:
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def yaw_from_quaternion(q: Quaternion) -> float:
    """Heading (rotation about world z) of a unit quaternion."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion_from_yaw(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def xyz(v: Point | Vector3) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def points(array: np.ndarray) -> list[Point]:
    return [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in np.asarray(array, dtype=float)]


def vectors(array: np.ndarray) -> list[Vector3]:
    return [Vector3(x=float(a), y=float(b), z=float(c)) for a, b, c in np.asarray(array, dtype=float)]


class FloatArray:
    """An ``array('d')`` and a numpy view of it: fill the view, assign ``.array`` to a ``float64[]`` field.

    rclpy's generated setters keep an ``array('d')`` as it is and serialise it with one memcpy;
    a numpy array or a list is checked and converted element by element on every assignment.
    """

    def __init__(self, n: int) -> None:
        self.array = array.array("d", bytes(8 * n))
        self.view = np.frombuffer(self.array, dtype=np.float64)

    def set(self, values) -> array.array:
        """Copy ``values`` (length n) into the buffer and return the ``array('d')``."""
        self.view[:] = values
        return self.array


def set_vectors(target: list, array_: np.ndarray, kind=Vector3) -> list:
    """``target`` (a list of ``kind`` messages) updated in place to the rows of ``array_`` (N x 3).

    Reallocates only when N changes, so a per-tick field like a list of contact forces
    costs no message construction.
    """
    a = np.asarray(array_, dtype=float)
    if len(target) != len(a):
        target = [kind() for _ in range(len(a))]
    for v, (x, y, z) in zip(target, a.tolist()):
        v.x, v.y, v.z = x, y, z
    return target
