"""Foot geometry from the estimated sole corners (the 4-point foot model of Fig. 2)."""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from thor_wbc.robot import CONTACT_NAMES, CONTACT_SITES, SIDES
from thor_wbc.trajectories import matrix_to_quat, quat_to_matrix, yaw_rotation

Vector = NDArray[np.float64]
_INDEX = {side: [CONTACT_NAMES.index(c) for c in CONTACT_SITES[side]] for side in SIDES}


def corners(contact_positions: Vector, side: str) -> Vector:
    """(4, 3) corners of one sole: toe_outer, toe_inner, heel_outer, heel_inner."""
    return contact_positions[_INDEX[side]]


def foot_pose(contact_positions: Vector, side: str) -> tuple[Vector, float]:
    """Sole-centre position (mean of its 4 corners) and yaw of one foot from its corner points."""
    c = corners(contact_positions, side)
    forward = c[:2].mean(axis=0) - c[2:].mean(axis=0)
    return c.mean(axis=0), float(math.atan2(forward[1], forward[0]))


def sole_half_size(contact_positions: Vector, side: str) -> tuple[float, float]:
    """Half length and half width of a sole from its 4 corner points [m]."""
    centre, yaw = foot_pose(contact_positions, side)
    local = (corners(contact_positions, side) - centre) @ yaw_rotation(yaw)
    return float(np.max(np.abs(local[:, 0]))), float(np.max(np.abs(local[:, 1])))


def yaw_of(quat: Vector) -> float:
    """Heading of an orientation (x, y, z, w) [rad]."""
    R = quat_to_matrix(quat)
    return float(math.atan2(R[1, 0], R[0, 0]))


def yaw_quat(yaw: float) -> Vector:
    """Quaternion (x, y, z, w) of a rotation about world z."""
    return matrix_to_quat(yaw_rotation(yaw))


def mean_yaw(a: float, b: float) -> float:
    """The heading half-way between two headings [rad]."""
    return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))


def wrap(angle: float) -> float:
    """``angle`` in [-π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def sole_normal(contact_positions: Vector, side: str) -> Vector:
    """Unit normal (world, pointing up) of the plane through one sole's 4 corners (least squares)."""
    c = corners(contact_positions, side)
    _, _, vt = np.linalg.svd(c - c.mean(axis=0))
    n = vt[2]
    return n if n[2] >= 0.0 else -n


def tilt_towards(normal: Vector, max_tilt: float) -> Vector:
    """(3, 3) smallest rotation taking world z to ``normal``, its angle limited to ``max_tilt`` [rad]."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, normal)
    s = float(np.linalg.norm(axis))
    angle = min(math.atan2(s, float(normal[2])), max_tilt)
    if s < 1e-12 or angle <= 0.0:
        return np.eye(3)
    k = axis / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def on_stance_plane(contact_positions: Vector, stance: str, x: float, y: float, yaw: float,
                    max_tilt: float) -> tuple[float, Vector]:
    """Height [m] and sole orientation (x, y, z, w) of a foothold at (x, y) with heading ``yaw``
    on the plane of the stance sole, extended: the ground is expected to go on as it is under the
    stance foot (a slope stays a slope). The tilt is limited to ``max_tilt``."""
    R_tilt = tilt_towards(sole_normal(contact_positions, stance), max_tilt)
    n = R_tilt[:, 2]
    c = corners(contact_positions, stance).mean(axis=0)
    z = float(c[2] - (n[0] * (x - c[0]) + n[1] * (y - c[1])) / n[2])
    return z, matrix_to_quat(R_tilt @ yaw_rotation(yaw))
