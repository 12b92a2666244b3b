"""Footstep planner: goal pose → footholds and per-step timing (paper Sec. 4.2, 6.2).

The planner moves a *stance centre* (the mid-point between the feet, with the mean foot
yaw) from the start to the goal pose in equal increments, places each swing foot at the
centre offset by ± half the nominal step width, and ends with a square-up step so both
feet stand side by side at the goal. Far goals (beyond ``turn_then_walk_distance``)
turn in place towards the goal, walk, then turn to the goal yaw; near goals are reached
omnidirectionally (forward, side or turning steps in one go). The number of steps is the
smallest that keeps every foothold within the step length / width / yaw-change limits
relative to the stance foot.

World frame: x forward, y left, z up, yaw about z [rad]. A foothold is the sole centre
(``l_sole_center``/``r_sole_center``) of a foot of size ``foot_length`` × ``foot_width``.
Timing per step (paper Sec. 6.2): a double-support phase (weight transfer onto the stance
foot) of ``double_support_fraction`` × ``step_duration``, then single support while the
swing foot travels with apex ``swing_apex_height``.
"""
from __future__ import annotations

import math
from typing import Callable, Iterable, Sequence

import numpy as np

from thor_wbc.planning.footstep_types import (FootPose, Footstep, FootstepParams, FootstepPlan,  # noqa: F401
                                              FootstepPlanError, Pose2D, Side, SupportPhase)
from thor_wbc.planning.regions import Region, rectangle_corners


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _as_pose(goal: Pose2D | Sequence[float]) -> Pose2D:
    if isinstance(goal, Pose2D):
        return goal
    vals = [float(v) for v in goal]
    if len(vals) != 3:
        raise FootstepPlanError("non_finite", f"goal must be (x, y, yaw), got {goal!r}")
    return Pose2D(*vals)


def _as_foot(foot: FootPose | Sequence[float]) -> FootPose:
    if isinstance(foot, FootPose):
        return foot
    vals = [float(v) for v in foot]
    if len(vals) not in (3, 4):
        raise FootstepPlanError("bad_start", f"foot pose must be (x, y, yaw[, z]), got {foot!r}")
    return FootPose(*vals)


def _relative(stance: FootPose | Pose2D, x: float, y: float, yaw: float) -> tuple[float, float, float]:
    """(x, y, yaw) expressed in the frame of ``stance``."""
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    dx, dy = x - stance.x, y - stance.y
    return c * dx + s * dy, -s * dx + c * dy, _wrap(yaw - stance.yaw)


class FootstepPlanner:
    """Plans footholds and timing to a stance-centre goal (x, y, yaw) in the world frame.

    Args:
        params: :class:`FootstepParams`; defaults to ``params/planner.yaml``.
    """

    def __init__(self, params: FootstepParams | None = None) -> None:
        self.params = params if params is not None else FootstepParams.load()

    def plan(self, goal: Pose2D | Sequence[float], left_foot: FootPose | Sequence[float],
             right_foot: FootPose | Sequence[float], obstacles: Iterable[Region] = (),
             terrain: Callable[[float, float], float] | None = None,
             first_side: Side | None = None, check_start: bool = True) -> FootstepPlan:
        """Plan footsteps that bring the stance centre to ``goal`` and square the feet up.

        Args:
            goal: target stance-centre pose (x, y, yaw) [m, m, rad], world frame.
            left_foot, right_foot: current sole-centre poses (x, y, yaw[, z]).
            obstacles: keep-out regions (:class:`CircleRegion`/:class:`RectangleRegion`).
            terrain: optional ground height z(x, y) [m] for the footholds; without it the
                footholds keep the mean height of the start feet.
            first_side: the foot that steps first (e.g. the one that did not just land when
                a walk is planned again mid-way); default: towards the motion.
            check_start: reject start feet beyond the step limits (``bad_start``); False for a
                walk planned again after a step adjustment, whose landing may lie beyond them.

        Raises:
            FootstepPlanError: with a ``reason`` code (see the class docstring).
        """
        p = self.params
        goal = _as_pose(goal)
        if not _finite(goal.x, goal.y, goal.yaw):
            raise FootstepPlanError("non_finite", f"goal is not finite: {goal}")
        left, right = _as_foot(left_foot), _as_foot(right_foot)
        if check_start:
            self._check_start(left, right)
        obstacles = tuple(obstacles)
        yaw0 = math.atan2(math.sin(left.yaw) + math.sin(right.yaw),
                          math.cos(left.yaw) + math.cos(right.yaw))
        start = Pose2D(0.5 * (left.x + right.x), 0.5 * (left.y + right.y), yaw0)
        dist = math.hypot(goal.x - start.x, goal.y - start.y)
        if dist > p.max_goal_distance:
            raise FootstepPlanError(
                "too_far", f"goal is {dist:.3f} m away, max_goal_distance is {p.max_goal_distance} m")
        for region in obstacles:
            if region.contains(goal.x, goal.y, p.obstacle_margin):
                raise FootstepPlanError("goal_in_obstacle", f"goal ({goal.x:.3f}, {goal.y:.3f}) "
                                        f"lies inside keep-out region {region}")
        z_default = 0.5 * (left.z + right.z)
        height = terrain if terrain is not None else (lambda _x, _y: z_default)

        segments = self._segments(start, goal)
        lower = [self._min_steps(a, b) for a, b in segments]
        for extra in range(p.max_steps + 1):
            counts = [n + extra if n > 0 else 0 for n in lower]
            if sum(counts) + 2 > p.max_steps:
                break
            centres = self._centres(start, segments, counts)
            steps = self._footholds(centres, left, right, height, first_side)
            if self._within_limits(steps, left, right):
                self._check_obstacles(steps, obstacles)
                return FootstepPlan(left, right, tuple(steps), p.final_double_support_duration, goal)
        raise FootstepPlanError("unreachable", f"no plan within {p.max_steps} steps satisfies the "
                                f"step limits from {start} to {goal}")

    # ----------------------------------------------------------------- internals
    def _check_start(self, left: FootPose, right: FootPose) -> None:
        p = self.params
        if not _finite(left.x, left.y, left.yaw, left.z, right.x, right.y, right.yaw, right.z):
            raise FootstepPlanError("bad_start", f"start feet not finite: {left}, {right}")
        dx, dy, dyaw = _relative(right, left.x, left.y, left.yaw)
        tol = p.position_tolerance
        if not (p.min_step_width - tol <= dy <= p.max_step_width + tol
                and -p.max_step_length_back - tol <= dx <= p.max_step_length + tol
                and abs(dyaw) <= p.max_step_yaw + p.yaw_tolerance):
            raise FootstepPlanError(
                "bad_start", f"start feet violate the step limits (left in right-foot frame: "
                f"dx={dx:.3f}, dy={dy:.3f}, dyaw={dyaw:.3f})")

    def _segments(self, start: Pose2D, goal: Pose2D) -> list[tuple[Pose2D, Pose2D]]:
        """Turn-walk-turn for far goals, one omnidirectional segment otherwise."""
        p = self.params
        dist = math.hypot(goal.x - start.x, goal.y - start.y)
        if dist <= p.turn_then_walk_distance:
            return [(start, goal)]
        heading = math.atan2(goal.y - start.y, goal.x - start.x)
        segs: list[tuple[Pose2D, Pose2D]] = []
        here = start
        if abs(_wrap(heading - start.yaw)) > p.turn_in_place_min_angle:
            turned = Pose2D(start.x, start.y, heading)
            segs.append((here, turned))
            here = turned
        if abs(_wrap(goal.yaw - heading)) > p.turn_in_place_min_angle:
            walked = Pose2D(goal.x, goal.y, heading)
            segs += [(here, walked), (walked, goal)]
        else:
            segs.append((here, goal))
        return segs

    def _min_steps(self, a: Pose2D, b: Pose2D) -> int:
        """Lower bound on the steps of one segment from the per-step centre increments."""
        p = self.params
        fwd, lat, dyaw = _relative(a, b.x, b.y, b.yaw)
        lat_max = min(p.max_step_width - p.step_width, p.step_width - p.min_step_width)
        bounds = [abs(dyaw) / p.max_step_yaw if p.max_step_yaw > 0 else 0.0,
                  fwd / p.max_step_length if fwd > 0 else -fwd / max(p.max_step_length_back, 1e-9)]
        if abs(lat) > p.position_tolerance:
            bounds.append(abs(lat) / max(lat_max, 1e-9))
        if abs(fwd) <= p.position_tolerance and abs(lat) <= p.position_tolerance \
                and abs(dyaw) <= p.yaw_tolerance:
            return 0
        return max(1, math.ceil(max(bounds) - 1e-9))

    @staticmethod
    def _centres(start: Pose2D, segments: list[tuple[Pose2D, Pose2D]],
                 counts: list[int]) -> list[Pose2D]:
        """Stance-centre poses after each step, linear in position and yaw per segment."""
        out: list[Pose2D] = []
        for (a, b), n in zip(segments, counts):
            dyaw = _wrap(b.yaw - a.yaw)
            for k in range(1, n + 1):
                s = k / n
                out.append(Pose2D(a.x + s * (b.x - a.x), a.y + s * (b.y - a.y), a.yaw + s * dyaw))
        return out

    def _first_side(self, start: Pose2D, centres: list[Pose2D]) -> Side:
        """Open towards the motion: lateral motion first, then turning, else the default.

        Only motion beyond ``side_preference_distance``/``side_preference_yaw`` counts, so that the
        estimator's millimetres of drift do not decide which foot leads a straight walk."""
        p = self.params
        for c in centres:
            _fwd, lat, dyaw = _relative(start, c.x, c.y, c.yaw)
            if abs(lat) > p.side_preference_distance:
                return "left" if lat > 0 else "right"
            if abs(dyaw) > p.side_preference_yaw:
                return "left" if dyaw > 0 else "right"
        return p.first_swing_side

    def _footholds(self, centres: list[Pose2D], left: FootPose, right: FootPose,
                   height: Callable[[float, float], float], first_side: Side | None = None) -> list[Footstep]:
        p = self.params
        start = Pose2D(0.5 * (left.x + right.x), 0.5 * (left.y + right.y),
                       math.atan2(math.sin(left.yaw) + math.sin(right.yaw),
                                  math.cos(left.yaw) + math.cos(right.yaw)))
        final = centres[-1] if centres else start
        side: Side = first_side or self._first_side(start, centres)
        targets: list[tuple[Side, Pose2D]] = []
        for c in centres:
            targets.append((side, c))
            side = "right" if side == "left" else "left"
        # square up: the other foot joins at the goal; with no motion place both feet
        targets.append((side, final))
        if not centres:
            targets.append(("right" if side == "left" else "left", final))
        feet = {"left": left, "right": right}
        t_ds = p.double_support_fraction * p.step_duration
        t_ss = p.step_duration - t_ds
        steps: list[Footstep] = []
        for side, c in targets:
            sign = 1.0 if side == "left" else -1.0
            half = 0.5 * p.step_width * sign
            x = c.x - math.sin(c.yaw) * half
            y = c.y + math.cos(c.yaw) * half
            cur = feet[side]
            if not centres and math.hypot(x - cur.x, y - cur.y) <= p.position_tolerance \
                    and abs(_wrap(c.yaw - cur.yaw)) <= p.yaw_tolerance:
                continue        # already in place
            step = Footstep(side, x, y, _wrap(c.yaw), float(height(x, y)), t_ds, t_ss,
                            p.swing_apex_height)
            steps.append(step)
            feet[side] = step.pose
        return steps

    def _within_limits(self, steps: list[Footstep], left: FootPose, right: FootPose) -> bool:
        p = self.params
        tol = p.position_tolerance
        feet = {"left": left, "right": right}
        for step in steps:
            stance = feet["right" if step.side == "left" else "left"]
            dx, dy, dyaw = _relative(stance, step.x, step.y, step.yaw)
            lateral = dy if step.side == "left" else -dy
            if not (p.min_step_width - tol <= lateral <= p.max_step_width + tol
                    and -p.max_step_length_back - tol <= dx <= p.max_step_length + tol
                    and abs(dyaw) <= p.max_step_yaw + p.yaw_tolerance):
                return False
            feet[step.side] = step.pose
        return True

    def _check_obstacles(self, steps: list[Footstep], obstacles: tuple[Region, ...]) -> None:
        p = self.params
        if not obstacles:
            return
        for i, step in enumerate(steps):
            corners = rectangle_corners(step.x, step.y, step.yaw, p.foot_length, p.foot_width)
            for region in obstacles:
                if region.overlaps_rectangle(corners, p.obstacle_margin):
                    raise FootstepPlanError(
                        "foothold_in_obstacle", f"step {i} ({step.side} foot at "
                        f"{step.x:.3f}, {step.y:.3f}) overlaps keep-out region {region}; "
                        "the planner walks straight and does not search around obstacles")


def square_up_step(stance: FootPose, side: Side, params: FootstepParams) -> Footstep:
    """The ``side`` foot placed beside ``stance`` at the nominal ``step_width``, same yaw and height,
    with the nominal step timing: the step that ends a walk with the feet squared."""
    sign = 1.0 if side == "left" else -1.0
    x = stance.x - math.sin(stance.yaw) * params.step_width * sign
    y = stance.y + math.cos(stance.yaw) * params.step_width * sign
    t_ds = params.double_support_fraction * params.step_duration
    return Footstep(side, x, y, stance.yaw, stance.z, t_ds, params.step_duration - t_ds, params.swing_apex_height)


def foot_corners(foot: FootPose | Footstep, length: float, width: float) -> np.ndarray:
    """Sole corners (4, 2) in the world xy-plane, ordered front-left, front-right,
    rear-right, rear-left (clockwise seen from above)."""
    return rectangle_corners(foot.x, foot.y, foot.yaw, length, width)
