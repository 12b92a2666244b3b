"""Checks an operator's walk goal must pass before anything moves (the ``WalkTo`` action).

The footstep planner checks reachability and the overrides' limits itself (``/planner/plan_goal``);
what is checked here is what it cannot know: the message is well formed and the robot stands
still on both feet, outside ``safe``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

WORLD_FRAMES = ("", "world")
QUATERNION_TOLERANCE = 1e-3


class GoalError(ValueError):
    """A goal that is not walked; ``str()`` says why."""


@dataclass(frozen=True)
class Status:
    """One ``thor_msgs/BehaviorStatus`` (the fields a goal is followed by); ``t`` is its sim time [s]."""

    t: float
    behavior: str
    state: str
    ok: bool
    message: str = ""
    time_in_state: float = 0.0
    step_index: int = 0
    step_count: int = 0
    distance_left: float = 0.0
    yaw_left: float = 0.0
    plan_id: int = 0

    @property
    def label(self) -> str:
        return f"{self.behavior}/{self.state}"

    @property
    def safe(self) -> bool:
        return not self.ok or self.state == "safe"


def check_target(frame: str, x: float, y: float, quaternion: tuple[float, float, float, float],
                 step_duration: float = 0.0, stride: float = 0.0) -> None:
    """Raise :class:`GoalError` unless the pose is finite, in the world frame, with a unit quaternion."""
    if frame not in WORLD_FRAMES:
        raise GoalError(f"frame '{frame}' is not 'world'")
    values = (x, y, *quaternion, step_duration, stride)
    if not all(math.isfinite(v) for v in values):
        raise GoalError(f"non-finite values in the goal: {values}")
    norm = math.sqrt(sum(v * v for v in quaternion))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise GoalError(f"orientation is not a unit quaternion (|q| = {norm:.4f})")
    if step_duration < 0.0 or stride < 0.0:
        raise GoalError(f"negative override (step_duration {step_duration}, stride {stride}); 0 means none")


def check_standing(status: Status | None) -> None:
    """Raise :class:`GoalError` unless the robot stands still in double support, outside safe."""
    if status is None:
        raise GoalError("no behaviour status received: is the stack running?")
    if status.safe:
        raise GoalError(f"the robot is in safe mode ({status.message}): reset it first")
    if status.label != "stand/double_support":
        raise GoalError(f"the robot is in {status.label}, not standing in double support")
