"""What counts as a fall, a recovered push, drift and tracking error.

One definition for the in-process loop, the benchmarks and the tests, so a figure
means the same wherever it is printed. Inputs are ground truth (simulation) or estimates; the
functions take plain numbers and arrays (no ROS, no simulator).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

FALL_PELVIS_HEIGHT = 0.75
"""Pelvis below this height [m] (nominal 1.0 m) counts as a fall."""

FALL_TILT = 1.4
"""Pelvis tilt from upright above this [rad] (80°, trunk nearly horizontal) counts as a fall.

Not lower: the hip strategy of Sec. 6.1 bows the pelvis forward by up to ~1.1 rad in pushes the
robot then recovers from completely (upright again, DCM back on its reference)."""

RECOVERED_DCM_ERROR = 0.05
"""|ξ − ξ_r| [m] at the end of an observation below which a push counts as recovered."""

RECOVERED_TILT = 0.35
"""Pelvis tilt [rad] at the end of an observation below which the robot is upright again."""


def pelvis_tilt(quat_wxyz: Sequence[float]) -> float:
    """Angle [rad] between the pelvis z axis and the world vertical, from a (w, x, y, z) quaternion."""
    _, x, y, _ = quat_wxyz
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))


def has_fallen(pelvis_height: float, tilt: float = 0.0) -> bool:
    """Down: pelvis below :data:`FALL_PELVIS_HEIGHT` or tilted beyond :data:`FALL_TILT`."""
    return pelvis_height < FALL_PELVIS_HEIGHT or tilt > FALL_TILT


def is_recovered(dcm_error: float, tilt: float) -> bool:
    """A push is recovered: DCM back within :data:`RECOVERED_DCM_ERROR`, pelvis within :data:`RECOVERED_TILT`."""
    return dcm_error <= RECOVERED_DCM_ERROR and tilt <= RECOVERED_TILT


def drift_xy(position: Sequence[float], start: Sequence[float]) -> float:
    """Horizontal distance [m] of ``position`` from ``start`` (CoM or pelvis drift)."""
    return math.hypot(position[0] - start[0], position[1] - start[1])


def rms_from_squares(squared_errors: Sequence[float]) -> float:
    """RMS tracking error from the squared error norms |e|² of each sample; nan when there are none."""
    return float(np.sqrt(np.mean(squared_errors))) if len(squared_errors) else math.nan
