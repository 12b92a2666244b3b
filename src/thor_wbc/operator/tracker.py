"""Follow one walk goal through the behaviour's status stream: feedback while it walks, and how
it ended (the ``WalkTo`` action's feedback and result).

The planner has accepted the goal (plan ``plan_id``); the behaviour starts walking it from
standing (``walk/...``), replans at every heel strike, and hands back to ``stand/...`` when the
walk ends: after the final transfer ("walk done: ..."), after a stop, or when it fails. Fed every
status in order (:meth:`WalkTracker.update`); a goal the behaviour never starts to walk within
``start_timeout`` s of sim time is failed with the behaviour's last word.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from thor_wbc.operator.goals import Status


class Outcome(str, enum.Enum):
    REACHED = "reached"
    MISSED = "missed"
    REJECTED = "rejected"
    CANCELED = "canceled"
    PREEMPTED = "preempted"
    FAILED = "failed"


@dataclass(frozen=True)
class WalkFeedback:
    state: str
    step_index: int
    step_count: int
    distance_left: float
    yaw_left: float
    eta: float


@dataclass(frozen=True)
class WalkResult:
    outcome: Outcome
    reason: str = ""
    steps: int = 0
    distance_error: float = math.nan
    yaw_error: float = math.nan

    @property
    def reached(self) -> bool:
        return self.outcome is Outcome.REACHED


class WalkTracker:
    """One accepted goal, from the planner's answer to the end of its walk."""

    def __init__(self, plan_id: int, step_count: int, step_duration: float, duration: float,
                 distance_tolerance: float = 0.05, yaw_tolerance: float = math.radians(3.0),
                 start_timeout: float = 2.0) -> None:
        self.plan_id, self.step_count = plan_id, step_count
        self.step_duration = step_duration
        self.final_duration = max(0.0, duration - step_count * step_duration)
        self.distance_tolerance, self.yaw_tolerance = distance_tolerance, yaw_tolerance
        self.start_timeout = start_timeout
        self.stop_reason: Outcome | None = None   # CANCELED / PREEMPTED once a stop was asked for
        self.result: WalkResult | None = None
        self.feedback: WalkFeedback | None = None
        self._t0: float | None = None
        self._walk: Status | None = None          # the last status of the walk
        self._step_started = (0, 0.0)              # (step index, sim time it began)

    @property
    def walking(self) -> bool:
        return self._walk is not None and self.result is None

    def stop(self, why: Outcome) -> None:
        """The operator asked to stop (``/behavior/set stop`` sent): the end counts as ``why``."""
        self.stop_reason = why

    def update(self, s: Status) -> None:
        if self.result is not None:
            return
        if self._t0 is None:
            self._t0 = s.t
        if s.behavior == "walk" and not s.safe:
            self._walking(s)
        elif self._walk is not None:
            self._ended(s)
        elif s.safe:                                      # nothing moved: the behaviour walks no plan in safe
            self.result = WalkResult(Outcome.REJECTED, f"the robot is in safe mode ({s.message}): reset it first")
        elif s.message.startswith("rejected walk to") and f"(plan {self.plan_id})" in s.message:
            self.result = WalkResult(Outcome.REJECTED, s.message)
        elif s.t - self._t0 > self.start_timeout:
            why = self.stop_reason or Outcome.FAILED
            self.result = WalkResult(why, f"the walk did not start: {s.message}")

    def _walking(self, s: Status) -> None:
        self._walk = s
        if s.step_index != self._step_started[0]:
            self._step_started = (s.step_index, s.t)
        in_step = s.t - self._step_started[1] if s.step_index else 0.0
        left = max(0, s.step_count - s.step_index)
        eta = max(0.0, self.step_duration - in_step) + left * self.step_duration + self.final_duration \
            if s.step_index else self.final_duration
        if s.state == "final_transfer":
            eta = max(0.0, self.final_duration - s.time_in_state)
        self.feedback = WalkFeedback(s.label, s.step_index, s.step_count, s.distance_left, s.yaw_left, eta)

    def _ended(self, s: Status) -> None:
        w = self._walk
        steps = max(0, w.step_index if w.state != "final_transfer" else w.step_count)
        err = dict(steps=steps, distance_error=w.distance_left, yaw_error=w.yaw_left)
        if s.safe:
            self.result = WalkResult(Outcome.FAILED, f"safe mode: {s.message}", **err)
        elif self.stop_reason is not None:
            self.result = WalkResult(self.stop_reason, f"stopped: {s.message}", **err)
        elif not s.message.startswith("walk done"):      # the walk's last word, carried into the stand's status
            self.result = WalkResult(Outcome.FAILED, s.message, **err)
        elif w.distance_left <= self.distance_tolerance and abs(w.yaw_left) <= self.yaw_tolerance:
            self.result = WalkResult(Outcome.REACHED, s.message, **err)
        else:
            self.result = WalkResult(Outcome.MISSED, f"{s.message} (tolerance {self.distance_tolerance * 100:.0f} cm, "
                                                     f"{math.degrees(self.yaw_tolerance):.0f} deg)", **err)
