"""Whole-body controller core (paper Sec. 4.1, 3, 5.1.1): ROS-free.

One tick = (state estimate, task references, active contacts) → joint command + diagnostics:
DCM PI law (Eqs. 19-20), pelvis and swing-foot PID (Eq. 22), joint PD (Eq. 21), the
whole-body QP (Eqs. 12-18), notch (Eq. 23) and leaky integrator (Eq. 24), with a defined
fallback for failed solves.

Public API::

    from thor_wbc.controller import WholeBodyController, TaskReferences
    ctrl = WholeBodyController.from_params()
    ctrl.set_references(refs)                 # on change (latched message)
    command, diagnostics = ctrl.tick(estimate)

See docs/controller.md.
"""
from thor_wbc.controller.config import ControllerConfig, ControllerConfigError, PIDGains
from thor_wbc.controller.controller import ControllerError, WholeBodyController
from thor_wbc.controller.outputs import (MODE_DAMPING, MODE_DISABLED, MODE_IMPEDANCE, STATUS_FAILED,
                                         STATUS_INACCURATE, STATUS_INFEASIBLE, STATUS_OK, ControllerDiagnostics,
                                         JointCommand)
from thor_wbc.references import (DCM_FOLLOW_PLAN, DCM_HOLD, UPPER_BODY_JOINTS, ReferenceError,
                                            TaskReferences, phase_of)

__all__ = [
    "ControllerConfig", "ControllerConfigError", "ControllerDiagnostics", "ControllerError", "DCM_FOLLOW_PLAN",
    "DCM_HOLD", "JointCommand", "MODE_DAMPING", "MODE_DISABLED", "MODE_IMPEDANCE", "PIDGains", "ReferenceError",
    "STATUS_FAILED", "STATUS_INACCURATE", "STATUS_INFEASIBLE", "STATUS_OK", "TaskReferences", "UPPER_BODY_JOINTS",
    "WholeBodyController", "phase_of",
]
