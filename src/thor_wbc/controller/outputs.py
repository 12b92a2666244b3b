"""What one controller tick produces: the joint command and its diagnostics.

:class:`JointCommand` carries the fields of ``thor_msgs/JointCommand`` and
:class:`ControllerDiagnostics` those of ``thor_msgs/ControllerDiagnostics`` (ROS-free; the
node copies them into the messages). Both are preallocated and overwritten every tick.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from thor_wbc.robot import JOINT_NAMES

Vector = NDArray[np.float64]

MODE_IMPEDANCE, MODE_DAMPING, MODE_DISABLED = 0, 1, 2
"""``thor_msgs/JointCommand.MODE_*``."""

STATUS_OK, STATUS_INACCURATE, STATUS_INFEASIBLE, STATUS_FAILED = 0, 1, 2, 3
"""``thor_msgs/ControllerDiagnostics.STATUS_*``."""

N_JOINTS = len(JOINT_NAMES)


def _zeros(n: int = N_JOINTS):
    return field(default_factory=lambda: np.zeros(n))


@dataclass
class JointCommand:
    """Setpoints per joint in :data:`JOINT_NAMES` order (Sec. 5.1.1).

    Attributes:
        mode: MODE_IMPEDANCE, MODE_DAMPING or MODE_DISABLED.
        effort: τ*_a, notch-filtered torques (Eq. 23) [Nm].
        velocity: q̇*_a, leaky-integrated accelerations (Eq. 24) [rad/s].
        position: q*_a [rad] (only used where stiffness > 0).
        stiffness: k_q [Nm/rad]; damping: b_q [Nm s/rad] (the SEA drives use their own b_l, Eq. 27).
        sensor_stamp_ns: stamp of the sensor sample this command answers [ns].
    """

    mode: int = MODE_DAMPING
    effort: Vector = _zeros()
    velocity: Vector = _zeros()
    position: Vector = _zeros()
    stiffness: Vector = _zeros()
    damping: Vector = _zeros()
    sensor_stamp_ns: int = 0
    joint_names: tuple[str, ...] = JOINT_NAMES

    def copy_from(self, other: "JointCommand") -> None:
        self.mode, self.sensor_stamp_ns = other.mode, other.sensor_stamp_ns
        for name in ("effort", "velocity", "position", "stiffness", "damping"):
            np.copyto(getattr(self, name), getattr(other, name))


@dataclass
class ControllerDiagnostics:
    """Per-tick diagnostics (``thor_msgs/ControllerDiagnostics``), SI units, world frame.

    Attributes:
        sensor_stamp_ns: the sample the tick answered.
        status: STATUS_* (INACCURATE: the exact re-solve of the QP was used; INFEASIBLE/FAILED:
            the fallback command of the policy was sent, see :attr:`action`).
        status_text: solver status and the fallback taken.
        action: "qp", "hold" (last good command repeated), "damping" or "safe".
        fallback_count: ticks since start that used any fallback (exact re-solve, hold, damping).
        solve_time: QP assembly + solve + check wall time [s]; iterations: solver iterations.
        equality_residual: max |Eq. (13) residual| [N or Nm].
        dcm, dcm_reference, vrp_command, cop_admissible, momentum_rate_desired: (3,) ξ, ξ_r,
            r_vrp of Eq. (19), CoP of the optimised forces, l̇_d of Eq. (20).
        qdd_admissible: (36,) q̈_a (base in pinocchio's local convention, then joints).
        tau_admissible: (30,) τ_a of Eq. (18) before the notch.
        contact_names: active contacts; contact_forces: (N, 3) f_c = β_c ρ_c [N].
        qp_ok: the QP answer of this tick was used for the command.
    """

    sensor_stamp_ns: int = 0
    status: int = STATUS_FAILED
    status_text: str = "no tick yet"
    action: str = "damping"
    fallback_count: int = 0
    solve_time: float = 0.0
    iterations: int = 0
    equality_residual: float = float("nan")
    dcm: Vector = _zeros(3)
    dcm_reference: Vector = _zeros(3)
    vrp_command: Vector = _zeros(3)
    cop_admissible: Vector = _zeros(3)
    momentum_rate_desired: Vector = _zeros(3)
    qdd_admissible: Vector = _zeros(N_JOINTS + 6)
    tau_admissible: Vector = _zeros()
    contact_names: tuple[str, ...] = ()
    contact_forces: Vector = field(default_factory=lambda: np.zeros((0, 3)))
    qp_ok: bool = False
