"""Planner session: the plans a planner keeps between an operator goal and its replans.

ROS-free. A goal produces a footstep plan and its DCM reference (a new ``goal_id``); a
:class:`ReplanRequest` from the behaviour (Sec. 4.2: the DCM plan "is updated at the onset of
each step", i.e. at every touchdown, and after a push that moves the next foothold) restarts the
remaining steps of the plan it names from the measured feet, DCM and CoM at the request's stamp,
so the reference starts at the measured DCM (no jump). Every plan has a ``plan_id``; the
behaviour's references name the one they follow (``TaskReferences.plan_id``), so a controller
never samples a plan its references were not made for.
"""
from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from thor_wbc.params import ParamDoc
from thor_wbc.planning.dcm_planner import DCMPlanner, DCMTrajectory
from thor_wbc.planning.regions import Region
from thor_wbc.planning.footsteps import (Footstep, FootPose, FootstepParams, FootstepPlan, FootstepPlanError,
                                         FootstepPlanner, Pose2D, square_up_step)

KEPT_PLANS = 8
"""Plans a session remembers (a request may name any of them)."""


class PlannerSessionError(ValueError):
    """A request the session cannot serve; ``reason`` is a short code, the message explains."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class GoalOverrides:
    """One goal's timing overrides (the ``WalkTo`` action's ``step_duration`` and ``stride``; 0 = the
    planner's parameter), checked against the ``overrides`` limits of params/planner.yaml."""

    step_duration: float = 0.0
    stride: float = 0.0

    def apply(self, params: FootstepParams, limits: Mapping[str, Sequence[float]]) -> FootstepParams:
        """``params`` with the overrides in.

        Raises:
            FootstepPlanError: ``bad_override`` (not finite, or outside its limits).
        """
        changes = {}
        for name, field, value in (("step_duration", "step_duration", self.step_duration),
                                   ("stride", "max_step_length", self.stride)):
            if value == 0.0:
                continue
            lo, hi = limits[name]
            if not (math.isfinite(value) and lo <= value <= hi):
                raise FootstepPlanError("bad_override", f"{name} {value} is outside [{lo}, {hi}]")
            changes[field] = float(value)
        return dataclasses.replace(params, **changes) if changes else params


OVERRIDE_DOCS: dict[str, ParamDoc] = {
    "overrides.step_duration": ParamDoc(
        "[min, max] accepted for a WalkTo goal's step_duration, which replaces footsteps.step_duration for "
        "that goal (0 in a goal: no override)", "s", gt=0),
    "overrides.stride": ParamDoc(
        "[min, max] accepted for a WalkTo goal's stride, which replaces footsteps.max_step_length for that "
        "goal (0 in a goal: no override)", "m", gt=0),
}
"""The ``overrides`` limits of section ``planner`` read by :meth:`GoalOverrides.apply`."""


@dataclass(frozen=True)
class MeasuredState:
    """What the planner needs from the state estimate (world frame, SI units)."""

    left_foot: FootPose
    right_foot: FootPose
    dcm: np.ndarray
    com: np.ndarray


@dataclass(frozen=True)
class ReplanRequest:
    """The behaviour asks for the rest of a plan again (``thor_msgs/ReplanRequest``).

    Attributes:
        stamp: time of the state sample it was made from: the new plan's start t0 [s].
        plan_id: the plan being followed.
        next_step: index, in that plan, of the first step that has not landed yet.
        state: feet (the swing foot's current pose while it is in the air), DCM and CoM at ``stamp``.
        swing_time_left: > 0 when step ``next_step`` is in the air now: its single support is
            re-timed to end this long after ``stamp`` [s].
        target: the landing pose of step ``next_step`` when it was moved (step adjustment); the
            steps after it are planned again from there to the goal. None: as planned.
        stop: end the walk: only the step in the air (if any) and a square-up step remain.
    """

    stamp: float
    plan_id: int
    next_step: int
    state: MeasuredState
    swing_time_left: float = 0.0
    target: FootPose | None = None
    stop: bool = False


@dataclass(frozen=True)
class Plan:
    """One plan of the session.

    Attributes:
        footsteps: the steps still to take (the first starts at ``start_time``).
        dcm: their DCM reference.
        start_time: t0 [s].
        plan_id: this plan's id (increasing from 1).
        goal_id: the goal it walks to (a replan keeps its base plan's).
        steps_done: steps of that goal's walk landed before ``footsteps.steps[0]``.
        request_stamp: the :class:`ReplanRequest` it answers (None: planned from a new goal).
        stopping: it answers a ``stop``: its steps square the feet up, and a replan of it with
            ``stop`` keeps them instead of squaring up again (a landing is never exactly square).
    """

    footsteps: FootstepPlan
    dcm: DCMTrajectory
    start_time: float
    plan_id: int = 1
    goal_id: int = 1
    steps_done: int = 0
    request_stamp: float | None = None
    stopping: bool = False


class PlannerSession:
    """Holds the recent plans; see the module docstring."""

    def __init__(self, footstep_planner: FootstepPlanner, dcm_planner: DCMPlanner,
                 obstacles: Sequence[Region] = ()) -> None:
        self.footstep_planner = footstep_planner
        self.dcm_planner = dcm_planner
        self.obstacles = tuple(obstacles)
        """Keep-out regions every goal and every re-planned route to it avoids."""
        self.active: Plan | None = None
        self._plans: OrderedDict[int, Plan] = OrderedDict()
        self._next_plan_id = 1
        self._goals = 0
        self._planners: OrderedDict[int, FootstepPlanner] = OrderedDict()   # goal_id -> its planner

    def plan_goal(self, goal: Pose2D, state: MeasuredState, now: float,
                  overrides: FootstepParams | None = None) -> Plan:
        """Footsteps from the measured feet to ``goal`` and their DCM plan, starting at ``now``;
        with ``overrides`` (e.g. :meth:`GoalOverrides.apply`) this goal and its replans use them.

        Raises:
            FootstepPlanError: the goal is invalid or unreachable (its ``reason`` says why).
            DCMPlanError / DCMFrequencyError: the DCM plan is infeasible.
        """
        planner = self.footstep_planner if overrides is None else FootstepPlanner(overrides)
        footsteps = planner.plan(goal, state.left_foot, state.right_foot, obstacles=self.obstacles)
        plan = self._activate(footsteps, state, now, goal_id=self._goals + 1, steps_done=0)
        self._goals += 1
        self._planners[plan.goal_id] = planner
        while len(self._planners) > KEPT_PLANS:
            self._planners.popitem(last=False)
        return plan

    def plan(self, plan_id: int) -> Plan:
        """A remembered plan.

        Raises:
            PlannerSessionError: ``unknown_plan``.
        """
        if plan_id not in self._plans:
            raise PlannerSessionError("unknown_plan", f"plan {plan_id} is not among the last {KEPT_PLANS} plans "
                                                      f"({list(self._plans)})")
        return self._plans[plan_id]

    def handle(self, request: ReplanRequest) -> Plan:
        """The rest of plan ``request.plan_id`` from the request's measured state and stamp.

        Raises:
            PlannerSessionError: ``unknown_plan``, ``bad_step`` (``next_step`` outside the plan),
                ``bad_time`` (stamp not finite or before the base plan's start).
            FootstepPlanError: a moved target from which the goal cannot be planned again.
        """
        base = self.plan(request.plan_id)
        if not math.isfinite(request.stamp) or request.stamp < base.start_time - 1e-9:
            raise PlannerSessionError("bad_time", f"replan time {request.stamp} is before the start "
                                                  f"{base.start_time} of plan {base.plan_id}")
        steps = base.footsteps.steps
        if not 0 <= request.next_step <= len(steps):
            raise PlannerSessionError("bad_step", f"next_step {request.next_step} is outside plan {base.plan_id} "
                                                  f"of {len(steps)} steps")
        in_air = request.swing_time_left > 0.0
        if in_air and request.next_step == len(steps):
            raise PlannerSessionError("bad_step", "a swing time is given but every step has landed")
        rest = list(steps[request.next_step:])
        feet = {"left": request.state.left_foot, "right": request.state.right_foot}
        if in_air:
            swing = rest[0]
            if request.target is not None:
                swing = dataclasses.replace(swing, x=request.target.x, y=request.target.y,
                                            yaw=request.target.yaw, z=request.target.z)
            rest[0] = dataclasses.replace(swing, double_support_duration=0.0,
                                          single_support_duration=request.swing_time_left)
            landed = dict(feet, **{swing.side: swing.pose})
            if request.stop and not base.stopping:
                rest = rest[:1] + self._square_up(landed, swing.side, base.goal_id)
            elif request.target is not None and not base.stopping:
                rest = rest[:1] + self._to_goal(base.footsteps.goal, landed, swing.side, base.goal_id)
        elif request.stop and not base.stopping:
            rest = self._square_up(feet, None, base.goal_id)
        footsteps = dataclasses.replace(base.footsteps, left_start=feet["left"], right_start=feet["right"],
                                        steps=tuple(rest))
        cop = base.dcm.sample(request.stamp).cop
        return self._activate(footsteps, request.state, request.stamp, goal_id=base.goal_id,
                              steps_done=base.steps_done + request.next_step, request_stamp=request.stamp,
                              initial_cop=cop, stopping=request.stop or base.stopping)

    def replan(self, state: MeasuredState, now: float) -> Plan:
        """Re-plan the rest of the active plan from the measured state at ``now`` (operator use).

        Steps whose whole duration has elapsed (within half a planner step) count as taken;
        the remaining ones start from the measured feet.
        """
        if self.active is None:
            raise PlannerSessionError("no_plan", "nothing to replan: no goal has been planned yet")
        elapsed = now - self.active.start_time
        if not math.isfinite(elapsed) or elapsed < 0:
            raise PlannerSessionError("bad_time", f"replan time {now} is before the plan start "
                                                  f"{self.active.start_time}")
        tol = 0.5 * self.dcm_planner.params.dt
        taken, t = 0, 0.0
        for step in self.active.footsteps.steps:
            if t + step.duration > elapsed + tol:
                break
            taken += 1
            t += step.duration
        return self.handle(ReplanRequest(now, self.active.plan_id, taken, state))

    # ------------------------------------------------------------------ internals
    def _planner(self, goal_id: int) -> FootstepPlanner:
        """The footstep planner of goal ``goal_id`` (its overrides), else the session's."""
        return self._planners.get(goal_id, self.footstep_planner)

    def _square_up(self, feet: dict[str, FootPose], last_side: str | None, goal_id: int) -> list[Footstep]:
        """One step of the trailing foot beside the leading one (none when the feet are square)."""
        p = self._planner(goal_id).params
        left, right = feet["left"], feet["right"]
        if last_side is None:   # standing: the foot further behind (in the mean heading) steps
            yaw = math.atan2(math.sin(left.yaw) + math.sin(right.yaw), math.cos(left.yaw) + math.cos(right.yaw))
            ahead = (left.x - right.x) * math.cos(yaw) + (left.y - right.y) * math.sin(yaw)
            last_side = "left" if ahead >= 0.0 else "right"
        step = square_up_step(feet[last_side], "right" if last_side == "left" else "left", p)
        mover = feet[step.side]
        if math.hypot(step.x - mover.x, step.y - mover.y) <= 0.01 and abs(step.yaw - mover.yaw) <= 0.02:
            return []
        return [step]

    def _to_goal(self, goal: Pose2D, feet: dict[str, FootPose], landed_side: str, goal_id: int) -> list[Footstep]:
        """Steps from the feet (one just landed) to ``goal``, starting with the other foot."""
        plan = self._planner(goal_id).plan(goal, feet["left"], feet["right"], obstacles=self.obstacles,
                                          first_side="right" if landed_side == "left" else "left", check_start=False)
        return list(plan.steps)

    def _activate(self, footsteps: FootstepPlan, state: MeasuredState, now: float, goal_id: int,
                  steps_done: int, request_stamp: float | None = None, initial_cop=None,
                  stopping: bool = False) -> Plan:
        dcm = self.dcm_planner.plan(footsteps, state.dcm, state.com, t0=now, initial_cop=initial_cop)
        plan = Plan(footsteps, dcm, now, self._next_plan_id, goal_id, steps_done, request_stamp, stopping)
        self._next_plan_id += 1
        self._plans[plan.plan_id] = plan
        while len(self._plans) > KEPT_PLANS:
            self._plans.popitem(last=False)
        self.active = plan
        return plan


__all__ = ["FootstepPlanError", "GoalOverrides", "MeasuredState", "Plan", "PlannerSession", "PlannerSessionError", "ReplanRequest"]
