"""Planner session: the state a planner node keeps between an operator goal and replans.

ROS-free. A goal produces a footstep plan and its DCM reference; a replan at the start of
a double support (Sec. 4.2: "updated at the onset of each step") drops the steps already
taken, restarts the remaining plan from the measured feet, DCM and CoM, and plans the DCM
again, so the reference starts at the measured DCM (no jump).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from thor_wbc.planning.dcm_planner import DCMPlanner, DCMTrajectory
from thor_wbc.planning.footsteps import FootPose, FootstepPlan, FootstepPlanError, FootstepPlanner, Pose2D


class PlannerSessionError(ValueError):
    """A request the session cannot serve; ``reason`` is a short code, the message explains."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class MeasuredState:
    """What the planner needs from the state estimate (world frame, SI units)."""

    left_foot: FootPose
    right_foot: FootPose
    dcm: np.ndarray
    com: np.ndarray


@dataclass(frozen=True)
class Plan:
    footsteps: FootstepPlan
    dcm: DCMTrajectory
    start_time: float


class PlannerSession:
    """Holds the active plan; see the module docstring."""

    def __init__(self, footstep_planner: FootstepPlanner, dcm_planner: DCMPlanner) -> None:
        self.footstep_planner = footstep_planner
        self.dcm_planner = dcm_planner
        self.active: Plan | None = None

    def plan_goal(self, goal: Pose2D, state: MeasuredState, now: float) -> Plan:
        """Footsteps from the measured feet to ``goal`` and their DCM plan, starting at ``now``.

        Raises:
            FootstepPlanError: the goal is invalid or unreachable (its ``reason`` says why).
            DCMPlanError / DCMFrequencyError: the DCM plan is infeasible.
        """
        footsteps = self.footstep_planner.plan(goal, state.left_foot, state.right_foot)
        return self._activate(footsteps, state, now)

    def replan(self, state: MeasuredState, now: float) -> Plan:
        """Re-plan the rest of the active plan from the measured state at ``now``.

        Meant for the start of a double support (heel strike), as in the paper: steps whose
        whole duration has elapsed (within half a planner step) count as taken; the
        remaining ones start from the measured feet.
        """
        if self.active is None:
            raise PlannerSessionError("no_plan", "nothing to replan: no goal has been planned yet")
        elapsed = now - self.active.start_time
        if not math.isfinite(elapsed) or elapsed < 0:
            raise PlannerSessionError("bad_time", f"replan time {now} is before the plan start "
                                                  f"{self.active.start_time}")
        old = self.active.footsteps
        tol = 0.5 * self.dcm_planner.params.dt
        taken, t = 0, 0.0
        for step in old.steps:
            if t + step.duration > elapsed + tol:
                break
            taken += 1
            t += step.duration
        remaining = dataclasses.replace(old, left_start=state.left_foot, right_start=state.right_foot,
                                        steps=old.steps[taken:])
        return self._activate(remaining, state, now)

    def _activate(self, footsteps: FootstepPlan, state: MeasuredState, now: float) -> Plan:
        dcm = self.dcm_planner.plan(footsteps, state.dcm, state.com, t0=now)
        self.active = Plan(footsteps, dcm, now)
        return self.active


__all__ = ["FootstepPlanError", "MeasuredState", "Plan", "PlannerSession", "PlannerSessionError"]
