"""Piecewise fifth-order minimum-jerk trajectories (Sec. 4.1, "Lower body control").

The paper generates pelvis and swing-foot references with piecewise fifth-order minimum-jerk
polynomials; the stand behaviour also uses them for DCM/CoM-height transitions and
upper-body joint targets. Each piece goes rest-to-rest between two waypoints,

    p(t) = p_k + (p_{k+1} - p_k) s(τ),   s(τ) = 10τ³ - 15τ⁴ + 6τ⁵,   τ = (t - t_k)/(t_{k+1} - t_k),

so velocity and acceleration are zero at every waypoint (continuous to second order across
pieces). A vector trajectory may also pass its waypoints at given velocities v_k (still with zero
acceleration): each piece is then the quintic Hermite polynomial of those six boundary values,
e.g. a swing foot that moves on horizontally while it passes its apex (one min-jerk move split at
its mid-point is reproduced exactly). Orientations use the same time scaling on the geodesic (slerp) between waypoint
rotations: R(t) = R_k exp([θ_k ê_k]× s(τ)), world angular velocity ω = ṡ θ_k R_k ê_k and
acceleration ω̇ = s̈ θ_k R_k ê_k (the axis is fixed along a piece).

Before the first waypoint the trajectory holds the first value, after the last one the last
value (zero velocity and acceleration). Quaternions are (x, y, z, w), as in pinocchio.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from thor_wbc.finite import is_finite

Vector = NDArray[np.float64]


class TrajectoryError(ValueError):
    """Waypoints that are not finite, times that do not increase, or bad quaternions."""


def min_jerk_scaling(tau: float) -> tuple[float, float, float]:
    """s(τ), ds/dτ, d²s/dτ² of the rest-to-rest quintic, τ clamped to [0, 1]."""
    u = min(max(tau, 0.0), 1.0)
    u2 = u * u
    s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
    ds = 30.0 * u2 * (1.0 - 2.0 * u + u2)
    dds = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2)
    return s, ds, dds


def hermite_scaling(tau: float) -> tuple[Vector, Vector, Vector]:
    """Quintic Hermite basis on τ ∈ [0, 1] with zero end accelerations: the weights of
    (p_k, p_{k+1}, D v_k, D v_{k+1}) in p(τ), and their first and second τ-derivatives."""
    u = min(max(tau, 0.0), 1.0)
    u2, u3 = u * u, u * u * u
    s, ds, dds = min_jerk_scaling(u)
    h1 = u - 6.0 * u3 + 8.0 * u3 * u - 3.0 * u3 * u2
    h4 = -4.0 * u3 + 7.0 * u3 * u - 3.0 * u3 * u2
    d1 = 1.0 - 18.0 * u2 + 32.0 * u3 - 15.0 * u3 * u
    d4 = -12.0 * u2 + 28.0 * u3 - 15.0 * u3 * u
    dd1 = -36.0 * u + 96.0 * u2 - 60.0 * u3
    dd4 = -24.0 * u + 84.0 * u2 - 60.0 * u3
    return (np.array([1.0 - s, s, h1, h4]), np.array([-ds, ds, d1, d4]), np.array([-dds, dds, dd1, dd4]))


def _times(times: ArrayLike) -> Vector:
    t = np.asarray(times, dtype=float).reshape(-1)
    if t.size == 0:
        raise TrajectoryError("a trajectory needs at least one waypoint")
    if not np.all(np.isfinite(t)):
        raise TrajectoryError(f"waypoint times must be finite, got {t}")
    if np.any(np.diff(t) <= 0.0):
        raise TrajectoryError(f"waypoint times must strictly increase, got {t}")
    return t


def _piece(times: Vector, t: float) -> tuple[int, float, float]:
    """Index k of the piece containing t, its τ and duration (k = -1 / last: hold)."""
    if t <= times[0] or times.size == 1:
        return -1, 0.0, 1.0
    if t >= times[-1]:
        return times.size - 1, 1.0, 1.0
    k = int(np.searchsorted(times, t, side="right")) - 1
    duration = times[k + 1] - times[k]
    return k, (t - times[k]) / duration, duration


@dataclass(frozen=True)
class MinJerkTrajectory:
    """Piecewise rest-to-rest minimum-jerk trajectory of a vector (or scalar) quantity.

    Attributes:
        times: (K,) strictly increasing waypoint times [s] (absolute, same clock as ``sample``).
        points: (K, d) waypoint values (any unit u); a (K,) input is treated as d = 1.
        velocities: (K, d) velocities at the waypoints [u/s], or None: at rest at every waypoint.
            The first and last must be zero (the trajectory is held before and after).
    """

    times: Vector
    points: Vector
    velocities: Vector | None = None

    def __post_init__(self) -> None:
        t = _times(self.times)
        p = np.asarray(self.points, dtype=float)
        if p.ndim == 1:
            p = p.reshape(-1, 1) if t.size > 1 or p.size == 1 else p.reshape(1, -1)
        if p.ndim != 2 or p.shape[0] != t.size:
            raise TrajectoryError(f"points must have shape ({t.size}, d), got {np.shape(self.points)}")
        if not np.all(np.isfinite(p)):
            raise TrajectoryError("waypoint values must be finite")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "points", p)
        if self.velocities is not None:
            v = np.asarray(self.velocities, dtype=float).reshape(p.shape)
            if not np.all(np.isfinite(v)):
                raise TrajectoryError("waypoint velocities must be finite")
            if np.any(v[0] != 0.0) or np.any(v[-1] != 0.0):
                raise TrajectoryError("the first and last waypoint velocities must be zero (held outside)")
            object.__setattr__(self, "velocities", v if np.any(v) else None)

    @classmethod
    def hold(cls, value: ArrayLike, t0: float = 0.0) -> "MinJerkTrajectory":
        """A constant reference ``value`` (one waypoint)."""
        return cls(np.array([t0]), np.atleast_1d(np.asarray(value, dtype=float))[None, :])

    @classmethod
    def move(cls, start: ArrayLike, goal: ArrayLike, t0: float, duration: float) -> "MinJerkTrajectory":
        """One piece from ``start`` at ``t0`` to ``goal`` at ``t0 + duration`` (then held)."""
        if not (np.isfinite(duration) and duration > 0.0):
            raise TrajectoryError(f"duration must be > 0, got {duration}")
        return cls(np.array([t0, t0 + duration]),
                   np.stack([np.atleast_1d(np.asarray(start, dtype=float)),
                             np.atleast_1d(np.asarray(goal, dtype=float))]))

    @property
    def dim(self) -> int:
        return int(self.points.shape[1])

    @property
    def start_time(self) -> float:
        return float(self.times[0])

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    @property
    def final(self) -> Vector:
        """The last waypoint (a copy)."""
        return self.points[-1].copy()

    def sample(self, t: float) -> tuple[Vector, Vector, Vector]:
        """Position [u], velocity [u/s] and acceleration [u/s²] at time ``t`` [s] (new arrays)."""
        k, tau, duration = _piece(self.times, float(t))
        if k < 0 or k == self.times.size - 1:
            p = self.points[max(k, 0)].copy()
            return p, np.zeros_like(p), np.zeros_like(p)
        if self.velocities is None:
            s, ds, dds = min_jerk_scaling(tau)
            delta = self.points[k + 1] - self.points[k]
            return (self.points[k] + s * delta, (ds / duration) * delta, (dds / duration ** 2) * delta)
        h, dh, ddh = hermite_scaling(tau)
        basis = np.stack([self.points[k], self.points[k + 1], duration * self.velocities[k],
                          duration * self.velocities[k + 1]])
        return h @ basis, (dh @ basis) / duration, (ddh @ basis) / duration ** 2


def _unit_quat(q: ArrayLike) -> Vector:
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (4,) or not is_finite(q):
        raise TrajectoryError(f"quaternion must be 4 finite numbers (x, y, z, w), got {q}")
    norm = math.sqrt(q.dot(q))
    if abs(norm - 1.0) > 1e-3:
        raise TrajectoryError(f"quaternion norm {norm:.6g} is not 1")
    return q / norm


def quat_to_matrix(q: ArrayLike) -> Vector:
    """3x3 rotation matrix of a unit quaternion (x, y, z, w)."""
    return pin.Quaternion(_unit_quat(q)).toRotationMatrix()


def matrix_to_quat(R: ArrayLike) -> Vector:
    """Unit quaternion (x, y, z, w) of a rotation matrix."""
    return np.array(pin.Quaternion(np.asarray(R, dtype=float)).coeffs())


def yaw_rotation(yaw: float) -> Vector:
    """Rotation about world z by ``yaw`` [rad]."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def heading_rotation(R: ArrayLike) -> Vector:
    """The heading frame of an orientation: the rotation about world z by its yaw (x along its heading, z up)."""
    R = np.asarray(R, dtype=float)
    return yaw_rotation(float(np.arctan2(R[1, 0], R[0, 0])))


@dataclass(frozen=True)
class MinJerkOrientation:
    """Piecewise minimum-jerk slerp between waypoint orientations.

    Attributes:
        times: (K,) strictly increasing waypoint times [s].
        quats: (K, 4) unit quaternions (x, y, z, w) of the waypoints (world frame).
    """

    times: Vector
    quats: Vector
    _R: tuple = field(init=False, repr=False, compare=False)
    _axis_angle: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = _times(self.times)
        q = np.asarray(self.quats, dtype=float).reshape(-1, 4)
        if q.shape[0] != t.size:
            raise TrajectoryError(f"quats must have shape ({t.size}, 4), got {np.shape(self.quats)}")
        q = np.stack([_unit_quat(row) for row in q])
        R = tuple(pin.Quaternion(row).toRotationMatrix() for row in q)
        # world-frame rotation vector of each piece: R_{k+1} = exp([φ_k]×) R_k, φ_k = θ_k R_k ê_k
        axis_angle = tuple(pin.log3(R[k + 1] @ R[k].T) for k in range(t.size - 1))
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "quats", q)
        object.__setattr__(self, "_R", R)
        object.__setattr__(self, "_axis_angle", axis_angle)

    @classmethod
    def hold(cls, quat: ArrayLike, t0: float = 0.0) -> "MinJerkOrientation":
        """A constant orientation."""
        return cls(np.array([t0]), np.asarray(quat, dtype=float).reshape(1, 4))

    @classmethod
    def move(cls, start: ArrayLike, goal: ArrayLike, t0: float, duration: float) -> "MinJerkOrientation":
        """One slerp piece from ``start`` to ``goal`` over ``duration`` [s]."""
        if not (np.isfinite(duration) and duration > 0.0):
            raise TrajectoryError(f"duration must be > 0, got {duration}")
        return cls(np.array([t0, t0 + duration]), np.stack([_unit_quat(start), _unit_quat(goal)]))

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    @property
    def final(self) -> Vector:
        return self.quats[-1].copy()

    def sample(self, t: float) -> tuple[Vector, Vector, Vector]:
        """Rotation matrix R (3x3), world angular velocity ω [rad/s] and acceleration ω̇ [rad/s²]."""
        k, tau, duration = _piece(self.times, float(t))
        if k < 0 or k == self.times.size - 1:
            return self._R[max(k, 0)].copy(), np.zeros(3), np.zeros(3)
        s, ds, dds = min_jerk_scaling(tau)
        phi = self._axis_angle[k]
        return (pin.exp3(s * phi) @ self._R[k], (ds / duration) * phi, (dds / duration ** 2) * phi)
