"""Capture steps: where to put the swing foot when a push drives the DCM out of the support.

The time-varying DCM of Sec. 2 with a constant natural frequency ω and the VRP held at r on
the stance sole evolves as ξ(t) = r + (ξ₀ − r) e^{ω t} (Eq. 6 integrated). A capture step
lifts a foot, lets the DCM run free about r (``dcm_mode`` ``free``, so no angular momentum is
spent fighting the divergence) and puts the swing sole where the DCM will be at touchdown,
ξ(T), clamped to what the leg can reach. Once the foot is down the stand behaviour's
double-support DCM law takes over; if the DCM is still outside the new support, the next step
follows. Pure functions, no state: :class:`~thor_wbc.behavior.stand.StandBehavior` owns the
state machine.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from thor_wbc.params import doc
from thor_wbc.trajectories import yaw_rotation

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class CaptureConfig:
    """Capture-step settings (the ``capture`` block of ``params/behavior.yaml``); each field's
    meaning, unit and range is its :func:`~thor_wbc.params.doc` metadata (docs/parameters.md)."""

    in_single_support: bool = field(metadata=doc(
        "step with the lifted foot when a push drives the DCM off the stance sole", "bool"))
    in_double_support: bool = field(metadata=doc(
        "capture steps from double support too (forward/back, never sideways)", "bool"))
    trigger_margin_double: float = field(metadata=doc(
        "the DCM this far outside the support polygon of both soles triggers a step", "m", ge=0))
    trigger_margin_single: float = field(metadata=doc(
        "the DCM this far outside the stance sole triggers a step in single support", "m", ge=0))
    swing_duration: float = field(metadata=doc("lift-off to the planned touchdown T", "s", gt=0))
    step_height: float = field(metadata=doc(
        "height of the first, straight-up lift above the higher of lift-off and touchdown", "m", ge=0))
    lift_fraction: float = field(metadata=doc(
        "share of swing_duration of that first lift (the re-plan comes at its end); then one min-jerk piece "
        "to touchdown", "-", gt=0, lt=1))
    com_drop: float = field(metadata=doc("DCM height lowered during the step so the swing leg reaches", "m", ge=0))
    reach: float = field(metadata=doc("largest swing-sole distance from the stance sole centre", "m", gt=0))
    min_width: float = field(metadata=doc(
        "smallest lateral distance between the sole centres (no crossing)", "m", ge=0))
    vrp_margin_along: float = field(metadata=doc(
        "the free DCM's VRP r is kept this far inside the stance sole's toe and heel edges", "m", ge=0))
    vrp_margin_across: float = field(metadata=doc(
        "the free DCM's VRP r is kept this far inside the stance sole's inner and outer edges", "m", ge=0))
    touchdown_fraction: float = field(metadata=doc(
        "touchdown accepted only after this fraction of swing_duration", "-", ge=0, le=1))
    replan_window: float = field(metadata=doc(
        "the re-plan at the end of the lift averages the targets planned over this long before it", "s", ge=0))
    landing_offset: float = field(metadata=doc(
        "the swing sole lands this far beyond the predicted DCM ξ(T), along its travel", "m", ge=0))
    max_steps: int = field(metadata=doc(
        "capture steps in a row without standing settled in between: then safe mode (falling)", "-", ge=1))


def support_distance(points: Vector, p: Vector) -> float:
    """Signed distance-like measure of ``p`` (x, y) from the convex hull of ``points`` (N, ≥2).

    The largest of the hull's edge-normal distances: 0 on the boundary, negative inside, and
    outside the exact distance in the normal cone of an edge (a lower bound near a corner).
    """
    return _edge_distance(_hull(points), p)


def _hull(points: Vector) -> ConvexHull:
    """The convex hull of ``points`` (N, ≥2; x, y used), cached: the support polygon's corners are
    latched between touchdowns, so the behaviour asks for the same hull tick after tick."""
    return _hull_of(np.ascontiguousarray(np.asarray(points, dtype=float)[:, :2]).tobytes())


@functools.lru_cache(maxsize=16)
def _hull_of(xy: bytes) -> ConvexHull:
    return ConvexHull(np.frombuffer(xy).reshape(-1, 2))


def _edge_distance(hull: ConvexHull, p: Vector) -> float:
    """:func:`support_distance` of ``p`` from an already built hull."""
    return float(np.max(hull.equations[:, :2] @ np.asarray(p, dtype=float)[:2] + hull.equations[:, 2]))


def nearest_support_point(points: Vector, p: Vector, margin: float) -> Vector:
    """The point of the convex hull of ``points`` (N, ≥2; x, y) nearest to ``p``, moved ``margin``
    towards the hull's centroid (``p`` itself when it lies that far inside); returns (x, y)."""
    pts = np.asarray(points, dtype=float)[:, :2]
    q = np.asarray(p, dtype=float)[:2]
    hull = _hull(pts)
    if _edge_distance(hull, q) <= -margin:
        return q.copy()
    ring = pts[hull.vertices]
    best, best_d = q, math.inf
    for a, b in zip(ring, np.roll(ring, -1, axis=0)):
        ab = b - a
        c = a + np.clip((q - a) @ ab / (ab @ ab), 0.0, 1.0) * ab
        d = float(np.linalg.norm(q - c))
        if d < best_d:
            best, best_d = c, d
    inward = ring.mean(axis=0) - best
    return best + margin * inward / max(float(np.linalg.norm(inward)), 1e-9)


def stance_vrp(dcm: Vector, sole_centre: Vector, sole_yaw: float, half_length: float, half_width: float,
               cfg: CaptureConfig) -> Vector:
    """The VRP's ground point r on the stance sole nearest to the DCM, kept ``vrp_margin_*`` inside
    the sole's edges (x, y, z = the sole's height)."""
    R = yaw_rotation(sole_yaw)
    local = R.T @ (np.asarray(dcm, dtype=float) - sole_centre)
    ax = max(half_length - cfg.vrp_margin_along, 0.0)
    ay = max(half_width - cfg.vrp_margin_across, 0.0)
    local = np.array([np.clip(local[0], -ax, ax), np.clip(local[1], -ay, ay), 0.0])
    return sole_centre + R @ local


def predicted_dcm(dcm: Vector, vrp: Vector, omega: float, horizon: float) -> Vector:
    """ξ(T) = r + (ξ₀ − r) e^{ωT} in the horizontal plane (Eq. 6, VRP held at r); z of ``dcm``."""
    out = np.asarray(dcm, dtype=float).copy()
    out[:2] = vrp[:2] + (out[:2] - vrp[:2]) * math.exp(omega * horizon)
    return out


def landing_point(dcm: Vector, capture_point: Vector, offset: float) -> Vector:
    """``capture_point`` moved ``offset`` further along the DCM's travel from ``dcm`` (horizontal):
    the DCM then lands inside the new sole, where its CoP can still push it back."""
    out = np.asarray(capture_point, dtype=float).copy()
    travel = out[:2] - np.asarray(dcm, dtype=float)[:2]
    norm = float(np.linalg.norm(travel))
    if norm > 1e-9:
        out[:2] += offset * travel / norm
    return out


def step_target(capture_point: Vector, stance_centre: Vector, stance_yaw: float, swing_side: str,
                cfg: CaptureConfig) -> Vector:
    """Swing sole-centre touchdown position: the capture point, clamped to ``reach`` around the
    stance sole and at least ``min_width`` to the swing foot's side of it (on the stance sole's
    ground height)."""
    R = yaw_rotation(stance_yaw)
    local = R.T @ (np.asarray(capture_point, dtype=float) - stance_centre)
    local[2] = 0.0
    side = 1.0 if swing_side == "left" else -1.0
    local[1] = side * max(side * local[1], cfg.min_width)
    distance = math.hypot(local[0], local[1])
    if distance > cfg.reach:
        local[:2] *= cfg.reach / distance
        width = min(cfg.min_width, cfg.reach)
        if side * local[1] < width:          # on the reach circle, at the minimum width
            local[0] = math.copysign(math.sqrt(cfg.reach ** 2 - width ** 2), local[0])
            local[1] = side * width
    return stance_centre + R @ local


