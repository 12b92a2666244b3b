"""Footstep plan types: goal and foot poses, footholds with timing, support phases, the plan, the
planner's parameters (paper Sec. 4.2, 6.2), and the planner's errors.

World frame: x forward, y left, z up, yaw about z [rad]. A foothold is the sole centre
(``l_sole_center``/``r_sole_center``) of a foot of size ``foot_length`` × ``foot_width``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Mapping


from thor_wbc.params import doc, load_params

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
