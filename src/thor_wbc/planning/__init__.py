"""Footstep and time-varying DCM trajectory planning (paper Sec. 4.2).

``FootstepPlanner.plan(goal, left_foot, right_foot) -> FootstepPlan`` and
``DCMPlanner.plan(footstep_plan, measured_dcm, measured_com, t0) -> DCMTrajectory``;
see ``docs/planning.md``.
"""
from thor_wbc.planning.dcm_planner import (DCMPlanError, DCMPlanner, DCMPlannerParams, DCMSample,
                                           DCMTrajectory, MPCParams)
from thor_wbc.planning.footsteps import (Footstep, FootstepParams, FootstepPlan, FootstepPlanError,
                                         FootstepPlanner, FootPose, Pose2D, SupportPhase, foot_corners)
from thor_wbc.planning.regions import CircleRegion, RectangleRegion, Region

__all__ = [
    "CircleRegion", "DCMPlanError", "DCMPlanner", "DCMPlannerParams", "DCMSample", "DCMTrajectory",
    "FootPose", "Footstep", "FootstepParams", "FootstepPlan", "FootstepPlanError", "FootstepPlanner",
    "MPCParams", "Pose2D", "RectangleRegion", "Region", "SupportPhase", "foot_corners",
]
