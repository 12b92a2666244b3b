"""Keep-out regions on the ground plane for the footstep planner.

A region is a circle or an oriented rectangle in the world frame (x forward, y left,
metres, yaw in rad). Each answers two questions: does it contain a point (inflated by a
margin), and does it overlap an oriented foot rectangle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Union

import numpy as np


def rectangle_corners(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """Corners (4, 2) of a rectangle centred at (x, y), its length along its yaw axis."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = 0.5 * length, 0.5 * width
    local = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
    return local @ np.array([[c, s], [-s, c]]) + (x, y)


def _separated(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    """Separating-axis test for two convex quadrilaterals (corner arrays)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        pa, pb = a @ normals.T, b @ normals.T
        if np.any((pa.max(axis=0) + margin < pb.min(axis=0)) | (pb.max(axis=0) + margin < pa.min(axis=0))):
            return True
    return False


@dataclass(frozen=True)
class CircleRegion:
    """Circular keep-out region: centre (x, y) [m] and radius [m]."""

    x: float
    y: float
    radius: float

    def contains(self, px: float, py: float, margin: float = 0.0) -> bool:
        return math.hypot(px - self.x, py - self.y) <= self.radius + margin

    def overlaps_rectangle(self, corners: np.ndarray, margin: float = 0.0) -> bool:
        """True if the circle (grown by ``margin``) meets the convex rectangle ``corners``."""
        p = np.array([self.x, self.y])
        origin = corners[0]
        u, v = corners[1] - origin, corners[3] - origin
        d = p - origin
        s = min(max(d @ u / (u @ u), 0.0), 1.0)
        t = min(max(d @ v / (v @ v), 0.0), 1.0)
        closest = origin + s * u + t * v
        return float(np.linalg.norm(p - closest)) <= self.radius + margin


@dataclass(frozen=True)
class RectangleRegion:
    """Oriented rectangular keep-out region: centre (x, y) [m], yaw [rad], length × width [m]."""

    x: float
    y: float
    yaw: float
    length: float
    width: float

    def corners(self) -> np.ndarray:
        return rectangle_corners(self.x, self.y, self.yaw, self.length, self.width)

    def contains(self, px: float, py: float, margin: float = 0.0) -> bool:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = px - self.x, py - self.y
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        return abs(lx) <= 0.5 * self.length + margin and abs(ly) <= 0.5 * self.width + margin

    def overlaps_rectangle(self, corners: np.ndarray, margin: float = 0.0) -> bool:
        return not _separated(self.corners(), corners, margin)


Region = Union[CircleRegion, RectangleRegion]
