"""Fixed-base gravity compensation with joint damping: the bring-up controller.

With the base held (hanging robot), the joint torques that hold a configuration are the
gravity part of Eq. (1), ``tau = [H(q) qdd + C(q, qd)]_n`` at ``qd = qdd = 0``, i.e. pinocchio's
RNEA with zero velocity and acceleration (:meth:`RobotDynamics.rnea`). The base orientation
comes from the IMU, so the compensation stays right when the pelvis is tilted. The command
also asks the drives for joint damping toward zero velocity, ``b_q (0 - qd)`` (Eq. 26 with
``qd* = 0``), evaluated by the drives at their own rate, and optionally a weak stiffness
``k_q`` toward the configuration of the first sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.params import ParamDoc
from thor_wbc.robot import JOINT_NAMES, SEA_JOINTS

Vector = NDArray[np.float64]
GROUPS = ("legs", "waist", "arms", "neck")
_GROUP_TEXT = {"legs": "the leg (SEA) joints", "waist": "the waist joints", "arms": "the arm joints",
               "neck": "the neck joints"}
PARAM_DOCS: dict[str, ParamDoc] = {}
"""Description, unit and range of every parameter of section ``gravity_comp``: gains by joint group."""
for _group in GROUPS:
    PARAM_DOCS[f"damping.{_group}"] = ParamDoc(
        f"joint damping b_q toward zero velocity of {_GROUP_TEXT[_group]}, asked of the drives "
        "(Eq. 26 with q̇* = 0)", "N m s/rad", ge=0)
    PARAM_DOCS[f"stiffness.{_group}"] = ParamDoc(
        f"joint stiffness k_q of {_GROUP_TEXT[_group]} toward the first sample's pose (0: pure gravity "
        "compensation)", "N m/rad", ge=0)


class GravityCompError(ValueError):
    """Bad gains or a malformed sensor input."""


def joint_group(name: str) -> str:
    """The gain group of a joint: legs (the SEA joints), waist, neck or arms."""
    if name in SEA_JOINTS:
        return "legs"
    for prefix in ("waist", "neck"):
        if name.startswith(prefix):
            return prefix
    return "arms"


def per_joint(gains: dict[str, Any], what: str) -> Vector:
    """(n,) gain vector from ``{group: value}`` (every group of :data:`GROUPS` required)."""
    missing = [g for g in GROUPS if g not in gains]
    if missing:
        raise GravityCompError(f"{what}: missing groups {missing}")
    out = np.array([float(gains[joint_group(j)]) for j in JOINT_NAMES])
    if not np.all(np.isfinite(out)) or np.any(out < 0):
        raise GravityCompError(f"{what}: gains must be finite and >= 0, got {gains}")
    return out


@dataclass
class GravityCompCommand:
    """One command: setpoints per joint (stack order), as in ``thor_msgs/JointCommand``."""

    effort: Vector
    velocity: Vector
    position: Vector
    stiffness: Vector
    damping: Vector


class GravityCompensator:
    """Compute gravity-compensation commands from joint angles and the pelvis orientation.

    Args:
        dynamics: the robot model (pinocchio).
        damping: (n,) joint damping b_q [Nm s/rad].
        stiffness: (n,) joint stiffness k_q [Nm/rad] toward the first sample's configuration.
    """

    def __init__(self, dynamics: RobotDynamics, damping: ArrayLike, stiffness: ArrayLike) -> None:
        self.dyn = dynamics
        n = dynamics.n
        self._q = np.array(dynamics.q_nominal, dtype=float)
        self._q[:3] = 0.0
        self._zero = np.zeros(dynamics.nv)
        self.cmd = GravityCompCommand(np.zeros(n), np.zeros(n), np.zeros(n),
                                      np.asarray(stiffness, dtype=float).copy(),
                                      np.asarray(damping, dtype=float).copy())
        self.hold: Vector | None = None

    @classmethod
    def from_params(cls, params: dict[str, Any], dynamics: RobotDynamics | None = None) -> "GravityCompensator":
        """Build from the ``gravity_comp`` parameters (``damping`` and ``stiffness`` by group)."""
        dyn = dynamics or RobotDynamics.from_mjcf()
        return cls(dyn, per_joint(params["damping"], "damping"), per_joint(params["stiffness"], "stiffness"))

    def reset(self) -> None:
        """Forget the held configuration (the next sample is held)."""
        self.hold = None

    def compute(self, q_joints: ArrayLike, imu_quat_wxyz: ArrayLike) -> GravityCompCommand:
        """Command for joint angles ``q_joints`` (n,) [rad] and pelvis orientation (w, x, y, z).

        Raises:
            GravityCompError: wrong shapes, NaN, or a quaternion far from unit norm.
        """
        qj = np.asarray(q_joints, dtype=float)
        quat = np.asarray(imu_quat_wxyz, dtype=float)
        if qj.shape != (self.dyn.n,) or quat.shape != (4,):
            raise GravityCompError(f"expected {self.dyn.n} joint angles and a 4-quaternion, "
                                   f"got shapes {qj.shape}, {quat.shape}")
        norm = math.sqrt(float(quat @ quat))
        if not (np.all(np.isfinite(qj)) and math.isfinite(norm)) or abs(norm - 1.0) > 1e-2:
            raise GravityCompError(f"non-finite joint angles or bad IMU quaternion (norm {norm:.4g})")
        q = self._q
        q[3:6] = quat[1:] / norm
        q[6] = quat[0] / norm
        q[7:] = qj
        if self.hold is None:
            self.hold = qj.copy()
            self.cmd.position[:] = self.hold
        self.cmd.effort[:] = self.dyn.rnea(q, self._zero, self._zero)[6:]
        return self.cmd
