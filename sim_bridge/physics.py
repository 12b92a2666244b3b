"""MuJoCo wrapper: state access and the physics steps of one control period.

Each physics step is split as ``mj_step1`` (position/velocity stages at the current state)
→ drive torques from the current joint state → ``mj_step2`` (acceleration stage and
integration). After the last step of a control period ``mj_step1`` runs once more, so the
kinematics, position and velocity sensors describe the state at the sample time ``t_k``;
acceleration-stage sensors (accelerometer, F/T) are those of the last physics step
(``t_k - dt``, with the torque that was applied), as a real sensor sampled at ``t_k`` would
see them. The next period starts with ``mj_step2``-ready data, so nothing is computed twice.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim_bridge.actuation import DrivePath
from sim_bridge.disturbances import PushLimits, PushQueue
from sim_bridge.errors import SimConfigError
from sim_bridge.model import BuiltModel


def _index(arr: NDArray, adr: NDArray[np.int_]) -> NDArray | None:
    """A view of ``arr[adr]`` when ``adr`` is contiguous (zero-copy hot path), else ``None``."""
    if np.all(np.diff(adr) == 1):
        return arr[int(adr[0]):int(adr[-1]) + 1]
    return None


class SimPhysics:
    """A compiled model, its data, and stepping.

    Args:
        built: the model and index maps (:func:`sim_bridge.model.build_model`).
        control_period: control period [s]; must be a whole number of physics steps.
        push_limits: limits of accepted pushes.

    Raises:
        SimConfigError: the control period is not a multiple of the physics time step.
    """

    def __init__(self, built: BuiltModel, control_period: float, push_limits: PushLimits) -> None:
        self.built = built
        self.model = built.model
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        steps = control_period / self.dt
        self.substeps = int(round(steps))
        if self.substeps < 1 or abs(steps - self.substeps) > 1e-6:
            near = sorted({1.0 / (k * self.dt) for k in (math.floor(steps), math.ceil(steps)) if k >= 1},
                          reverse=True)
            raise SimConfigError(f"control period {control_period:.9g} s ({1.0 / control_period:.6g} Hz) is not a "
                                 f"whole number of physics steps of {self.dt} s; control rates near it that are: "
                                 + ", ".join(f"{hz!r} Hz" for hz in near))
        self.n = len(built.qpos_adr)
        self.pushes = PushQueue(self.model, push_limits)
        self._q = _index(self.data.qpos, built.qpos_adr)
        self._qd = _index(self.data.qvel, built.dof_adr)
        self._ctrl = _index(self.data.ctrl, built.actuator_ids)
        if self._q is None or self._qd is None or self._ctrl is None:
            raise SimConfigError("the actuated joints/actuators must be contiguous in qpos/qvel/ctrl")
        self.tau_max = self.model.actuator_ctrlrange[built.actuator_ids, 1].copy()
        self.reset()

    @property
    def q(self) -> NDArray[np.float64]:
        """(n,) true joint angles [rad] (a view: do not modify)."""
        return self._q

    @property
    def qd(self) -> NDArray[np.float64]:
        """(n,) true joint rates [rad/s] (a view: do not modify)."""
        return self._qd

    def reset(self) -> None:
        """Standing keyframe, zero velocity, no pushes; kinematics and sensors computed."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.built.stand_qpos
        self.pushes.clear(self.data)
        mujoco.mj_forward(self.model, self.data)

    def step_control_period(self, drives: DrivePath) -> None:
        """Advance one control period: ``substeps`` physics steps, one drive update each."""
        m, d, ctrl = self.model, self.data, self._ctrl
        pushes = self.pushes
        for _ in range(self.substeps):
            ctrl[:] = drives.torque(self._q, self._qd)
            pushes.apply(d)
            mujoco.mj_step2(m, d)
            pushes.after_step(d)
            mujoco.mj_step1(m, d)
        drives.end_control_period()
