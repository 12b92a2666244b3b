"""Behaviour core (paper Sec. 4.1-4.2, Fig. 4): ROS-free state machines that turn operator
requests and the state estimate into task references for the whole-body controller.

Public API::

    from thor_wbc.behavior import StandBehavior, BehaviorConfig, BehaviorInput
    beh = StandBehavior(BehaviorConfig.from_params())
    refs = beh.start(BehaviorInput.from_estimate(est))      # double support
    beh.request("stand_left")                               # -> RequestResult(accepted, reason)
    refs = beh.step(BehaviorInput.from_estimate(est))       # every tick; new object on change

See docs/controller.md.
"""
from thor_wbc.behavior.config import BehaviorConfig, BehaviorConfigError
from thor_wbc.behavior.stand import (REQUESTS, BehaviorInput, BehaviorStatus, RequestResult, StandBehavior,
                                     foot_pose)

__all__ = ["BehaviorConfig", "BehaviorConfigError", "BehaviorInput", "BehaviorStatus", "REQUESTS",
           "RequestResult", "StandBehavior", "foot_pose"]
