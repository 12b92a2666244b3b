"""Behaviour core (paper Sec. 4.1-4.2, Fig. 4): ROS-free state machines that turn operator
requests and the state estimate into task references for the whole-body controller.

Public API::

    from thor_wbc.behavior import Supervisor, BehaviorConfig, BehaviorInput
    sup = Supervisor(BehaviorConfig.from_params(), upper_body_posture)
    refs = sup.start(BehaviorInput.from_estimate(est))      # stand, double support
    sup.request("stand_left")                               # -> RequestResult(accepted, reason)
    sup.on_plan(plan)                                       # a goal's plan: walk it (Fig. 4)
    refs = sup.step(BehaviorInput.from_estimate(est))       # every tick; new object on change
    for request in sup.take_replan_requests(): ...          # to the planner; answers via on_plan

Behaviours (:class:`StandBehavior`, :class:`WalkBehavior`) implement
:class:`~thor_wbc.behavior.interface.Behavior`; their shared motions are in
:mod:`thor_wbc.behavior.primitives`. See docs/controller.md.
"""
from thor_wbc.behavior.config import BehaviorConfig, BehaviorConfigError, WalkConfig
from thor_wbc.behavior.geometry import foot_pose
from thor_wbc.behavior.interface import (Behavior, BehaviorInput, BehaviorStatus, Outcome, ReferenceBoard,
                                         RequestResult, WalkProgress)
from thor_wbc.behavior.stand import StandBehavior, StandPhase
from thor_wbc.behavior.supervisor import BEHAVIORS, REQUESTS, StepBudget, Supervisor
from thor_wbc.behavior.walk import WalkBehavior, WalkPhase

__all__ = ["BEHAVIORS", "Behavior", "BehaviorConfig", "BehaviorConfigError", "BehaviorInput", "BehaviorStatus",
           "Outcome", "REQUESTS", "ReferenceBoard", "RequestResult", "StandBehavior", "StandPhase", "StepBudget",
           "Supervisor", "WalkBehavior", "WalkConfig", "WalkPhase", "WalkProgress", "foot_pose"]
