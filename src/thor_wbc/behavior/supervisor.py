"""The behaviour supervisor: one policy for every behaviour (safe mode, invalid estimates,
recovery, the capture-step budget) and the switch between them.

The supervisor owns the :class:`~thor_wbc.behavior.interface.ReferenceBoard` and the
behaviours, built by name from the registry :data:`BEHAVIORS` (``behaviors`` in
``params/behavior.yaml``). It starts in the stand behaviour; a plan for a new goal (or the
``walk`` request) hands over to the walk behaviour if the robot stands still in double support,
and a walk that succeeds hands back to standing. It routes each operator request to the active
behaviour, and:

- ``safe`` from anywhere, a behaviour that FAILED (no touchdown, falling) and
  ``invalid_estimate_ticks`` invalid estimates in a row put the drives in safe damping
  (``TaskReferences.safe``) and the state ``safe``;
- in safe mode only ``stand_double`` is accepted, and only once the robot stands again (both
  soles loaded, pelvis upright, DCM inside the support): the stand behaviour starts afresh;
- capture steps in a row without standing settled in between are limited to
  ``capture.max_steps`` (:class:`StepBudget`).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

from thor_wbc.behavior.capture import support_distance
from thor_wbc.behavior.config import BehaviorConfig
from thor_wbc.behavior.interface import (Behavior, BehaviorInput, BehaviorStatus, Outcome, ReferenceBoard,
                                         RequestResult)
from thor_wbc.behavior.hands import HandTeleop
from thor_wbc.behavior.stand import STAND_REQUESTS, StandBehavior, StandPhase
from thor_wbc.behavior.walk import WALK_REQUESTS, WalkBehavior
from thor_wbc.references import TaskReferences
from thor_wbc.trajectories import quat_to_matrix

BEHAVIORS: dict[str, type[Behavior]] = {"stand": StandBehavior, "walk": WalkBehavior}
"""The behaviours a supervisor can run, by name (a new behaviour registers here)."""
REQUESTS = ("safe", *STAND_REQUESTS, *WALK_REQUESTS, "release_hands")
"""Every ``SetBehavior`` name the supervisor knows."""


class StepBudget:
    """Capture steps in a row without standing settled in between (``capture.max_steps``)."""

    def __init__(self, max_steps: int) -> None:
        self.max_steps, self.in_a_row = max_steps, 0

    def spend(self) -> bool:
        """Take one step from the budget; False (nothing taken) when it is spent."""
        if self.in_a_row >= self.max_steps:
            return False
        self.in_a_row += 1
        return True

    def reset(self) -> None:
        self.in_a_row = 0


class Supervisor:
    """Runs the behaviours; see the module docstring.

    Args:
        config: :class:`BehaviorConfig`.
        upper_body_posture: (18,) upper-body joint targets [rad] (default: as measured at start).
        dynamics: robot dynamics the hand targets measure the palm with (default: built from the
            MJCF at the first hand target).
    """

    def __init__(self, config: BehaviorConfig, upper_body_posture: Sequence[float] | None = None,
                 dynamics=None) -> None:
        self.config = config
        self.board = ReferenceBoard()
        self.budget = StepBudget(config.capture.max_steps)
        self.stand = StandBehavior(config, self.board, upper_body_posture, budget=self.budget.spend)
        self.hands = HandTeleop(config.hands, self.board, dynamics)
        self.walk = WalkBehavior(config, self.board, budget=self.budget.spend)
        self.active: Behavior = self.stand
        self.safe = False
        self._t = self._safe_since = 0.0
        self._invalid = 0
        self._message = ""
        self._last: BehaviorInput | None = None
        self._goal_plan = None
        self.walks = 0
        """Walks started since start."""

    # ------------------------------------------------------------------ outputs
    @property
    def refs(self) -> TaskReferences | None:
        return self.board.refs

    @property
    def state(self) -> str:
        return "safe" if self.safe else self.active.state

    @property
    def status(self) -> BehaviorStatus:
        if self.safe:
            return BehaviorStatus(self.active.name, "safe", self._t - self._safe_since, False, self._message)
        return BehaviorStatus(self.active.name, self.active.state, self._t - self.active.entered, True,
                              self.active.message, self.active.progress)

    @property
    def capture_steps(self) -> int:
        """Capture steps taken since start."""
        return self.stand.capture_steps

    def dcm_error(self) -> float:
        """|ξ − ξ_r| of the stand behaviour's reference at the last input [m]."""
        return self.stand.dcm_error()

    # ------------------------------------------------------------------ plans
    def on_plan(self, plan) -> None:
        """A plan from the planner: the answer to a replan request, or a new goal's."""
        if plan.request_stamp is not None:
            if self.active is self.walk and not self.safe:
                self.walk.on_plan(plan)
            return
        self._goal_plan = plan
        self.active.message = (f"plan {plan.plan_id} for goal ({plan.footsteps.goal.x:.3f}, "
                               f"{plan.footsteps.goal.y:.3f}) received")

    def on_plan_rejected(self, stamp: float | None, reason: str) -> None:
        """The planner refused the pending replan request of ``stamp`` (None: no answer came)."""
        if self.active is self.walk and not self.safe:
            self.walk.on_plan_rejected(stamp, reason)

    def take_replan_requests(self) -> list:
        """Replan requests to send to the planner (made since the last call)."""
        return self.active.take_replan_requests()

    @property
    def awaiting_plan(self) -> bool:
        """A replan was requested and is not answered yet (lockstep: wait for it)."""
        return not self.safe and self.active.awaiting_plan

    # ------------------------------------------------------------------ start and step
    def start(self, inp: BehaviorInput) -> TaskReferences:
        """Stand in double support from the first valid estimate; returns the references."""
        self._t, self._last = inp.t, inp
        self.stand.start(inp)
        self.active = self.stand
        return self.refs

    def step(self, inp: BehaviorInput) -> TaskReferences:
        """Advance the active behaviour by one state sample; returns the (possibly new) references."""
        if self.refs is None:
            raise RuntimeError("call start() first")
        self._t, self._last = inp.t, inp
        if not inp.valid:
            self._invalid += 1
            if self._invalid >= self.config.invalid_estimate_ticks and not self.safe:
                self._go_safe(f"{self._invalid} consecutive invalid state estimates"
                              + (f" (the last: {inp.reason})" if inp.reason else ""))
            return self.refs
        self._invalid = 0
        if self.safe:
            return self.refs
        if self._goal_plan is not None and self.config.walk.walk_on_plan:
            self._walk(self._goal_plan, inp)
        outcome = self.active.step(inp)
        if outcome is Outcome.FAILED:
            self._go_safe(self.active.message)
        elif outcome is Outcome.SUCCEEDED:
            message = self.active.message
            self.stand.start(inp)
            self.active = self.stand
            self.stand.message = f"{message}; standing in double support"
        if self.active.settled:
            self.budget.reset()
        return self.refs

    def _walk(self, plan, inp: BehaviorInput) -> RequestResult:
        """Start walking ``plan`` (a goal's) from standing, or reject it with the reason."""
        self._goal_plan = None
        goal = plan.footsteps.goal
        what = f"walk to ({goal.x:.3f}, {goal.y:.3f}, {goal.yaw:.3f}) (plan {plan.plan_id})"
        if self.active is not self.stand or self.stand.phase is not StandPhase.DOUBLE_SUPPORT:
            why = f"not standing still in double support (state {self.state})"
        elif self.stand.dcm_error() > self.config.max_dcm_error:
            why = f"DCM error {self.stand.dcm_error():.3f} m > max_dcm_error {self.config.max_dcm_error} m"
        else:
            self.walk.set_plan(plan)
            self.walk.start(inp)
            self.active = self.walk
            self.walks += 1
            return RequestResult(True, what)
        self.active.message = f"rejected {what}: {why}"
        return RequestResult(False, f"{what}: {why}")

    # ------------------------------------------------------------------ requests
    def request(self, name: str) -> RequestResult:
        """Handle a ``SetBehavior`` request (nothing changes when it is rejected)."""
        if self.refs is None:
            return RequestResult(False, "behaviour not started (no valid state estimate yet)")
        if name not in REQUESTS:
            return self._reject(name, f"unknown behaviour {name!r}; known: {list(REQUESTS)}")
        if name == "safe":
            self._go_safe("safe requested")
            return RequestResult(True, "safe damping")
        if self.safe:
            if name == "stand_double":
                return self._recover(name)
            return self._reject(name, "in safe mode: only stand_double (once the robot stands again) leaves it")
        if name == "release_hands":
            return self.hands.release()
        if name in self.active.requests:
            return self.active.request(name)
        if name == "walk":
            if self._goal_plan is None:
                return self._reject(name, "no footstep plan to walk: send a goal on /goal_pose first")
            return self._walk(self._goal_plan, self._last)
        return self._reject(name, f"{name!r} is not taken while the {self.active.name} behaviour is in "
                                  f"'{self.active.state}'")

    def request_hand(self, side: str, frame: str, position, quat) -> RequestResult:
        """An operator's hand target (:class:`~thor_wbc.behavior.hands.HandTeleop`), taken at the
        last state sample; refused before the start and in safe mode."""
        if self.refs is None or self._last is None:
            return RequestResult(False, "behaviour not started (no valid state estimate yet)")
        if self.safe:
            return RequestResult(False, "in safe mode: no hand targets")
        result = self.hands.request(side, frame, position, quat, self._last)
        self.active.message = self._message = result.reason if result.accepted else f"rejected {result.reason}"
        return result

    def _reject(self, name: str, why: str) -> RequestResult:
        self.active.message = self._message = f"rejected {name!r}: {why}"
        return RequestResult(False, why)

    def _go_safe(self, why: str) -> None:
        if self.refs is not None and not self.refs.safe:
            self.board.publish(safe=True)
        self.safe, self._safe_since, self._message = True, self._t, why
        self._goal_plan = None

    def _recover(self, name: str) -> RequestResult:
        """``stand_double`` in safe mode: start again in double support if the robot stands.

        Standing: a valid estimate, both soles loaded (``touchdown_force`` each), the pelvis tilted
        at most ``recover_max_tilt`` and the DCM inside the support polygon of both soles, as
        after ``/sim/reset`` and ``/state_estimator/reset``. The references start afresh from the
        estimate (with the next revision); otherwise nothing changes.
        """
        inp, cfg = self._last, self.config
        again = "put the robot back on its feet (/sim/reset, then /state_estimator/reset) and request stand_double"
        if inp is None or not inp.valid:
            return self._reject(name, f"in safe mode with no valid state estimate: {again}")
        left, right = (float(f) for f in inp.foot_normal_force)
        if min(left, right) < cfg.touchdown_force:
            return self._reject(name, f"in safe mode: the soles carry {left:.0f} N and {right:.0f} N, not "
                                      f"{cfg.touchdown_force:g} N each: {again}")
        tilt = math.acos(min(1.0, max(-1.0, float(quat_to_matrix(inp.pelvis_quat)[2, 2]))))
        if tilt > cfg.recover_max_tilt:
            return self._reject(name, f"in safe mode: the pelvis is tilted {tilt:.2f} rad > recover_max_tilt "
                                      f"{cfg.recover_max_tilt:g} rad: {again}")
        outside = support_distance(inp.contact_positions, inp.dcm)
        if outside > 0.0:
            return self._reject(name, f"in safe mode: the DCM is {outside:.3f} m outside the support polygon of "
                                      f"both soles: {again}")
        self.safe = False
        self._invalid = 0
        self.budget.reset()
        self.stand.start(inp)
        self.active = self.stand
        self.stand.message = "left safe mode: standing in double support again"
        return RequestResult(True, "standing again: double support, references started afresh")

    def __repr__(self) -> str:
        return f"Supervisor(active={self.active.name!r}, state={self.state!r}, " \
               f"revision={self.refs.revision if self.refs else 0})"
