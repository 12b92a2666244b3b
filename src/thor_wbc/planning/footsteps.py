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
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Literal, Mapping, Sequence

import numpy as np

from thor_wbc.params import doc, load_params
from thor_wbc.planning.regions import Region, rectangle_corners

Side = Literal["left", "right"]


class FootstepPlanError(ValueError):
    """The footstep request cannot be planned; ``reason`` is a short machine-readable code.

    Reasons: ``non_finite`` (NaN/inf in the goal), ``bad_start`` (start feet not finite,
    crossed or too far apart), ``too_far`` (goal beyond ``max_goal_distance``),
    ``goal_in_obstacle``, ``foothold_in_obstacle`` (a foot on the way would overlap a
    keep-out region; the planner does not search around obstacles), ``unreachable`` (no
    step count up to ``max_steps`` satisfies the step limits).
    """

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(f"[{reason}] {message}")
        self.reason = reason


@dataclass(frozen=True)
class Pose2D:
    """Planar pose in the world frame: x, y [m], yaw [rad]."""

    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class FootPose:
    """Sole-centre pose of a foot in the world frame: x, y, z [m], yaw [rad]."""

    x: float
    y: float
    yaw: float
    z: float = 0.0


@dataclass(frozen=True)
class Footstep:
    """One step: the swing foot ``side`` lands at (x, y, z, yaw).

    Timing: first ``double_support_duration`` [s] with both feet down (CoP moves onto the
    stance foot), then ``single_support_duration`` [s] while the swing foot moves with
    apex ``swing_apex_height`` [m] above the higher of its lift-off and landing heights.
    """

    side: Side
    x: float
    y: float
    yaw: float
    z: float
    double_support_duration: float
    single_support_duration: float
    swing_apex_height: float

    @property
    def pose(self) -> FootPose:
        return FootPose(self.x, self.y, self.yaw, self.z)

    @property
    def duration(self) -> float:
        return self.double_support_duration + self.single_support_duration


@dataclass(frozen=True)
class SupportPhase:
    """A contact phase of a plan, times relative to the plan start [s].

    ``kind`` is ``"double"`` (weight transfer before step ``step_index``, or the final
    transfer when ``step_index`` is ``None``) or ``"single"`` (``swing_side`` in the air).
    ``left``/``right`` are the foot poses on the ground at the start of the phase
    (the swing foot's lift-off pose during single support); ``target`` the landing pose.
    """

    kind: Literal["double", "single"]
    start: float
    duration: float
    step_index: int | None
    stance_side: Side | None
    left: FootPose
    right: FootPose
    target: FootPose | None = None


@dataclass(frozen=True)
class FootstepPlan:
    """Result of :meth:`FootstepPlanner.plan`.

    Attributes:
        left_start, right_start: foot poses at the start.
        steps: footsteps in order (the last one squares the feet up at the goal).
        final_double_support_duration: transfer to the centre of both feet after the last
            step [s].
        goal: the requested stance-centre goal pose.
    """

    left_start: FootPose
    right_start: FootPose
    steps: tuple[Footstep, ...]
    final_double_support_duration: float
    goal: Pose2D

    @property
    def duration(self) -> float:
        """Total duration of all phases [s]."""
        return sum(s.duration for s in self.steps) + self.final_double_support_duration

    def phases(self) -> tuple[SupportPhase, ...]:
        """The sequence of double/single support phases (plan-relative times)."""
        feet = {"left": self.left_start, "right": self.right_start}
        out: list[SupportPhase] = []
        t = 0.0
        for i, step in enumerate(self.steps):
            stance: Side = "right" if step.side == "left" else "left"
            out.append(SupportPhase("double", t, step.double_support_duration, i, stance,
                                    feet["left"], feet["right"], step.pose))
            t += step.double_support_duration
            out.append(SupportPhase("single", t, step.single_support_duration, i, stance,
                                    feet["left"], feet["right"], step.pose))
            t += step.single_support_duration
            feet[step.side] = step.pose
        out.append(SupportPhase("double", t, self.final_double_support_duration, None, None,
                                feet["left"], feet["right"]))
        return tuple(out)

    def final_feet(self) -> tuple[FootPose, FootPose]:
        """(left, right) foot poses after the last step."""
        feet = {"left": self.left_start, "right": self.right_start}
        for step in self.steps:
            feet[step.side] = step.pose
        return feet["left"], feet["right"]


@dataclass(frozen=True)
class FootstepParams:
    """Footstep planner parameters (``planner.footsteps`` in ``params/planner.yaml``); each field's
    meaning, unit and range is its :func:`~thor_wbc.params.doc` metadata (docs/parameters.md).
    Offsets of a landing foot are in the stance foot's frame (x forward, y towards the landing side)."""

    step_duration: float = field(metadata=doc(
        "total duration of one step, double + single support (Sec. 6.2: 3.5 s)", "s", gt=0))
    double_support_fraction: float = field(metadata=doc(
        "share of a step in double support (Sec. 6.2: 37.5 %, 1.3125 s of 3.5 s)", "-", ge=0, lt=1))
    final_double_support_duration: float = field(metadata=doc(
        "CoP transfer to the centre of both feet after the last step", "s", ge=0))
    swing_apex_height: float = field(metadata=doc(
        "swing foot apex above the higher of lift-off and landing height (Sec. 6.2: 0.09 m)", "m", ge=0))
    step_width: float = field(metadata=doc(
        "nominal lateral distance between the sole centres; within [min_step_width, max_step_width]", "m", gt=0))
    min_step_width: float = field(metadata=doc(
        "smallest lateral offset of the landing sole centre from the stance sole centre", "m", ge=0))
    max_step_width: float = field(metadata=doc(
        "largest lateral offset of the landing sole centre from the stance sole centre", "m", gt=0))
    max_step_length: float = field(metadata=doc(
        "largest forward offset of the landing foot from the stance foot (the paper's stride length "
        "0.175 m, read foot to foot)", "m", gt=0))
    max_step_length_back: float = field(metadata=doc(
        "largest backward offset of the landing foot from the stance foot", "m", ge=0))
    max_step_yaw: float = field(metadata=doc(
        "largest |yaw(landing) − yaw(stance)| of one step", "rad", ge=0))
    max_goal_distance: float = field(metadata=doc(
        "goals farther than this from the stance centre are rejected (too_far)", "m", ge=0))
    max_steps: int = field(metadata=doc(
        "a plan needing more steps than this (square-up step included) is rejected (unreachable)", "-", ge=1))
    turn_then_walk_distance: float = field(metadata=doc(
        "goals farther than this: turn in place towards the goal, walk straight, turn to the goal yaw; "
        "nearer goals are stepped to omnidirectionally", "m", ge=0))
    turn_in_place_min_angle: float = field(metadata=doc(
        "a heading error up to this is absorbed while walking instead of turned in place", "rad", ge=0))
    first_swing_side: Side = field(metadata=doc(
        "the foot that swings first when the motion does not prefer a side", "enum: left|right"))
    side_preference_distance: float = field(metadata=doc(
        "lateral motion of the stance centre beyond this picks the leading foot (towards it)", "m", ge=0))
    side_preference_yaw: float = field(metadata=doc(
        "turning beyond this picks the leading foot (towards the turn)", "rad", ge=0))
    foot_length: float = field(metadata=doc(
        "sole length (Sec. 6.1: 0.25 m) for the keep-out check; a foothold is the sole centre", "m", gt=0))
    foot_width: float = field(metadata=doc("sole width (Sec. 6.1: 0.125 m)", "m", gt=0))
    obstacle_margin: float = field(metadata=doc(
        "clearance kept between a sole (or the goal) and a keep-out region", "m", ge=0))
    position_tolerance: float = field(metadata=doc(
        "position tolerance of \"already there\" and of the step limits", "m", ge=0))
    yaw_tolerance: float = field(metadata=doc(
        "yaw tolerance of \"already there\" and of the step limits", "rad", ge=0))

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> "FootstepParams":
        kw = {f: p[f] for f in cls.__dataclass_fields__}
        out = cls(**{k: (v if k == "first_swing_side" else
                         int(v) if k == "max_steps" else float(v)) for k, v in kw.items()})
        if not 0.0 <= out.double_support_fraction < 1.0:
            raise ValueError("double_support_fraction must be in [0, 1)")
        if not out.min_step_width <= out.step_width <= out.max_step_width:
            raise ValueError("need min_step_width <= step_width <= max_step_width")
        if out.first_swing_side not in ("left", "right"):
            raise ValueError("first_swing_side must be 'left' or 'right'")
        return out

    @classmethod
    def load(cls, path: str | None = None) -> "FootstepParams":
        """Read ``planner.footsteps`` from ``params/planner.yaml`` (or ``path``)."""
        return cls.from_params(load_params("planner", path)["footsteps"])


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
