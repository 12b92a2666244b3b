"""Whole-body QP of Sec. 3 (Eqs. 10-18): ROS-free tasks, constraints, backends and solver.

Public API::

    from thor_wbc.wbc import WholeBodyQP, WbcConfig, MomentumRateTask, ...
    from thor_wbc.wbc.defaults import build_qp
    qp = build_qp(dyn)                  # Table 2 tasks and weights from params/wbc_controller.yaml
    qp.set_contacts([...]); result = qp.solve(q, v)

See docs/wbc.md.
"""
from thor_wbc.wbc.config import AccuracyLimits, WbcConfig
from thor_wbc.wbc.contacts import Contact, friction_basis
from thor_wbc.wbc.errors import WbcError, WbcInputError, WbcSolveError
from thor_wbc.wbc.qp import WholeBodyQP, make_backend
from thor_wbc.wbc.result import Accuracy, Timing, WbcResult, WbcStatus
from thor_wbc.wbc.tasks import (ContactAccelerationTask, FrameAccelerationTask,
                                JointAccelerationTask, MomentumRateTask, Task)

__all__ = [
    "Accuracy", "AccuracyLimits", "Contact", "ContactAccelerationTask", "FrameAccelerationTask",
    "JointAccelerationTask", "MomentumRateTask", "Task", "Timing", "WbcConfig", "WbcError",
    "WbcInputError", "WbcResult", "WbcSolveError", "WbcStatus", "WholeBodyQP", "friction_basis",
    "make_backend",
]
