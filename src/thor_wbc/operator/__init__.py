"""Operator goals (ROS-free): checking a walk goal and following it through the behaviour's status."""
from thor_wbc.operator.goals import GoalError, Status, check_standing, check_target
from thor_wbc.operator.tracker import Outcome, WalkFeedback, WalkResult, WalkTracker

__all__ = ["GoalError", "Outcome", "Status", "WalkFeedback", "WalkResult", "WalkTracker", "check_standing",
           "check_target"]
