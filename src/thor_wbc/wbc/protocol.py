"""The part of the robot-dynamics contract the whole-body QP uses (duck-typed).

Implemented by :class:`thor_wbc.dynamics.model.RobotDynamics`; written as a Protocol so
the QP can be exercised on any pinocchio model wrapped the same way.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np


class RobotModel(Protocol):
    """Per-tick rigid-body quantities, all for the state passed to :meth:`update`.

    ``nv = 6 + n`` (floating base then the ``n`` actuated joints), pinocchio conventions.
    """

    model: Any  # pinocchio.Model (used only for the kinematic tree / frame names)
    nq: int
    nv: int
    n: int
    mass: float
    q_lower: np.ndarray
    q_upper: np.ndarray
    tau_max: np.ndarray
    H: np.ndarray        # (nv, nv) joint-space inertia, Eq. (1)
    C: np.ndarray        # (nv,) Coriolis + centrifugal + gravity, Eq. (1)
    A: np.ndarray        # (6, nv) centroidal momentum matrix [linear; angular], Eq. (3)
    Adot_v: np.ndarray   # (6,) Ȧ q̇, Eq. (3)
    com: np.ndarray      # (3,) CoM x, world

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Raises :class:`thor_wbc.dynamics.conventions.StateError` for a bad q or v."""
    def frame_id(self, frame: str) -> int: ...
    def point_kinematics(self, frame_ids: Sequence[int], J_out: np.ndarray,
                         jdot_v_out: np.ndarray, r_out: np.ndarray) -> None: ...
    def point_jacobian(self, frame: str) -> np.ndarray: ...
    def point_jdot_v(self, frame: str) -> np.ndarray: ...
    def position(self, frame: str) -> np.ndarray: ...
    def frame_jacobian(self, frame: str) -> np.ndarray: ...
    def frame_jdot_v(self, frame: str) -> np.ndarray: ...
