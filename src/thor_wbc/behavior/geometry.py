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
