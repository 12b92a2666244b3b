"""Evaluation of a running stack from the test process: ground truth vs estimate, by stamp.

Ground truth (``/ground_truth/*``) is read here for evaluation only; no node reads it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from thor_wbc.evaluation import drift_xy, has_fallen, pelvis_tilt, rms_from_squares
from thor_wbc.ros.convert import stamp_to_ns


@dataclass
class Window:
    """Figures over one phase of a run (SI units)."""

    samples: int = 0
    min_pelvis_height: float = math.inf
    max_pelvis_tilt: float = 0.0
    com_start: np.ndarray | None = None
    com_drift_xy: float = 0.0
    pelvis_pos_err_max: float = 0.0
    pelvis_vel_sq: list = field(default_factory=list)
    dcm_err_sq: list = field(default_factory=list)

    @property
    def pelvis_vel_rms(self) -> float:
        return rms_from_squares(self.pelvis_vel_sq)

    @property
    def fell(self) -> bool:
        """Down at some sample of the window (:func:`thor_wbc.evaluation.has_fallen`)."""
        return has_fallen(self.min_pelvis_height, self.max_pelvis_tilt)

    @property
    def dcm_rms(self) -> float:
        return rms_from_squares(self.dcm_err_sq)

    def line(self, name: str) -> str:
        return (f"{name:<28} samples {self.samples:6d}  min pelvis z {self.min_pelvis_height:.3f} m  "
                f"CoM drift {self.com_drift_xy * 1e3:6.1f} mm  est. pelvis pos err max {self.pelvis_pos_err_max * 1e3:5.1f} mm  "
                f"pelvis vel RMS err {self.pelvis_vel_rms * 1e3:5.1f} mm/s  DCM RMS err {self.dcm_rms * 1e3:5.1f} mm")


class StackEvaluator:
    """Subscribes the probe to truth and estimate; :meth:`window` gives figures since the last call."""

    def __init__(self, probe, gravity: float = 9.81) -> None:
        from geometry_msgs.msg import PointStamped
        from nav_msgs.msg import Odometry
        from thor_msgs.msg import BehaviorStatus, RobotState

        self.g = gravity
        self.odom = probe.collect("/ground_truth/odom", Odometry, depth=2000)
        self.com = probe.collect("/ground_truth/com", PointStamped, depth=2000)
        self.state = probe.collect("/state/robot", RobotState, depth=2000)
        self.status = probe.collect("/behavior/status", BehaviorStatus, depth=2000)
        self._t_last = 0
        self._truth: dict[int, dict] = {}
        self._prev_com: tuple[int, np.ndarray] | None = None

    @property
    def sim_time(self) -> float:
        return (stamp_to_ns(self.odom[-1].header.stamp) if self.odom else self._t_last) * 1e-9

    @property
    def behavior_state(self) -> str:
        return self.status[-1].state if self.status else ""

    def window(self) -> Window:
        w = Window()
        for m in self.odom:
            t = stamp_to_ns(m.header.stamp)
            p, o, v = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist.linear
            R = _rot(o.x, o.y, o.z, o.w)
            self._truth.setdefault(t, {}).update(pos=np.array([p.x, p.y, p.z]), vel=R @ np.array([v.x, v.y, v.z]))
            w.min_pelvis_height = min(w.min_pelvis_height, p.z)
            w.max_pelvis_tilt = max(w.max_pelvis_tilt, pelvis_tilt((o.w, o.x, o.y, o.z)))
        for m in self.com:
            t = stamp_to_ns(m.header.stamp)
            c = np.array([m.point.x, m.point.y, m.point.z])
            if self._prev_com is not None and t > self._prev_com[0] and c[2] > 0.0:   # no DCM when down
                cd = (c - self._prev_com[1]) / ((t - self._prev_com[0]) * 1e-9)
                omega = math.sqrt(self.g / c[2])
                self._truth.setdefault(t, {})["dcm"] = c + cd / omega
            self._prev_com = (t, c)
            if w.com_start is None:
                w.com_start = c
            w.com_drift_xy = max(w.com_drift_xy, drift_xy(c, w.com_start))
        for m in self.state:
            truth = self._truth.get(stamp_to_ns(m.sensor_stamp))
            if not truth or "pos" not in truth:
                continue
            p, v = m.pelvis_pose.position, m.pelvis_twist.linear
            w.pelvis_pos_err_max = max(w.pelvis_pos_err_max, float(np.linalg.norm(np.array([p.x, p.y, p.z]) - truth["pos"])))
            w.pelvis_vel_sq.append(float(np.sum((np.array([v.x, v.y, v.z]) - truth["vel"]) ** 2)))
            if "dcm" in truth:
                w.dcm_err_sq.append(float(np.sum((np.array([m.dcm.x, m.dcm.y, m.dcm.z]) - truth["dcm"]) ** 2)))
            w.samples += 1
        if self.odom:
            self._t_last = stamp_to_ns(self.odom[-1].header.stamp)
        # the messages are consumed; truth is kept a little longer for estimates still in flight
        del self.odom[:], self.com[:], self.state[:]
        self._truth = {t: d for t, d in self._truth.items() if t >= self._t_last - 200_000_000}
        return w


def _rot(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
