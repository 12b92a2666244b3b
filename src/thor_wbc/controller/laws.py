"""Feedback laws that turn references into desired task accelerations (Sec. 4.1).

- :class:`PositionPID`: linear part of Eq. (22) with the integral action of Sec. 6,
  ``r̈_d = r̈_r + K_r (r_r − r) + K_I ∫(r_r − r) dt + B_r (ṙ_r − ṙ)``;
- :class:`OrientationPID`: angular part of Eq. (22),
  ``ω̇_d = ω̇_r + K_R θê + K_I ∫θê dt + B_R (ω_r − ω)`` with θê the axis-angle of R_r Rᵀ (world);
- :func:`joint_pd`: Eq. (21), ``q̈_d = q̈_r + k_q (q_r − q) + b_q (q̇_r − q̇)``.

All vectors are world-aligned; gains are diagonal (per axis, Table 2). The DCM law of
Eqs. (19)-(20) is :class:`thor_wbc.dynamics.dcm.DCMTracker`.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from thor_wbc.controller.config import PIDGains

Vector = NDArray[np.float64]


class PositionPID:
    """Linear part of Eq. (22) with a clamped integral (anti-windup)."""

    def __init__(self, gains: PIDGains, dt: float) -> None:
        self.gains, self.dt = gains, float(dt)
        self.integral = np.zeros(3)
        self.out = np.zeros(3)

    def reset(self) -> None:
        """Zero the integral (when the task is (re)activated)."""
        self.integral[:] = 0.0

    def update(self, r_ref: Vector, v_ref: Vector, a_ref: Vector, r: Vector, v: Vector) -> Vector:
        """Desired acceleration [m/s²] (an internal array) from reference and measured state."""
        g = self.gains
        e = r_ref - r
        np.clip(self.integral + e * self.dt, -g.integral_limit, g.integral_limit, out=self.integral)
        np.multiply(g.kp, e, out=self.out)
        self.out += a_ref
        self.out += g.ki * self.integral
        self.out += g.kd * (v_ref - v)
        return self.out


class OrientationPID:
    """Angular part of Eq. (22) with a clamped integral (anti-windup)."""

    def __init__(self, gains: PIDGains, dt: float) -> None:
        self.gains, self.dt = gains, float(dt)
        self.integral = np.zeros(3)
        self.error = np.zeros(3)
        self.out = np.zeros(3)

    def reset(self) -> None:
        self.integral[:] = 0.0

    def update(self, R_ref: Vector, w_ref: Vector, dw_ref: Vector, R: Vector, w: Vector) -> Vector:
        """Desired angular acceleration [rad/s²] (internal array).

        Args:
            R_ref, R: reference and measured rotation matrices (world ← frame).
            w_ref, w: reference and measured angular velocity, world axes [rad/s].
            dw_ref: reference angular acceleration [rad/s²].
        """
        g = self.gains
        self.error[:] = pin.log3(R_ref @ R.T)          # θê in world axes
        np.clip(self.integral + self.error * self.dt, -g.integral_limit, g.integral_limit, out=self.integral)
        np.multiply(g.kp, self.error, out=self.out)
        self.out += dw_ref
        self.out += g.ki * self.integral
        self.out += g.kd * (w_ref - w)
        return self.out


def joint_pd(q_ref: Vector, qd_ref: Vector, qdd_ref: Vector, q: Vector, qd: Vector,
             kp: float | Vector, kd: float | Vector) -> Vector:
    """Eq. (21): desired joint accelerations [rad/s²] (a new array)."""
    return qdd_ref + kp * (q_ref - q) + kd * (qd_ref - qd)
