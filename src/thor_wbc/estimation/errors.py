"""Exceptions of the state estimator (bad configuration or malformed sensor input)."""
from __future__ import annotations


class EstimatorConfigError(ValueError):
    """A state-estimator parameter is missing, not finite or out of range."""


class JointNameError(ValueError):
    """Joint names/length of a joint-state message do not match the robot's joints."""


class ContactNameError(ValueError):
    """A contact request names a point the estimator does not know, or has mismatched lengths."""
