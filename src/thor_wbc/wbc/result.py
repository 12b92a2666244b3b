"""Outcome of one whole-body QP tick (Sec. 3.5: q̈_a, ρ_a and τ_a of Eq. 18)."""
from __future__ import annotations

import copy
import enum
from dataclasses import dataclass, field

import numpy as np


class WbcStatus(enum.Enum):
    """Status of a tick. Only ``OK`` solutions may be sent to the robot."""

    OK = "ok"
    INACCURATE = "inaccurate"      # solver finished but an accuracy figure exceeds its limit
    INFEASIBLE = "infeasible"      # constraints (13)-(16) cannot all hold
    MAX_ITER = "max_iter"          # iteration limit reached
    FAILED = "failed"              # any other solver failure


@dataclass
class Accuracy:
    """Accuracy figures computed every tick from the dense problem, physical units.

    Attributes:
        centroidal_force: max |force residual| of Eq. (13), N.
        centroidal_moment: max |moment residual| of Eq. (13), Nm.
        force_bound: max violation of ρ ≥ 0, N.
        torque_limit: max violation of |τ_a| ≤ τ_max, Nm.
        joint_limit: max violation of the q̈ bounds of Eq. (14), rad/s².
        dual_residual: relative stationarity residual ‖Px + q + Gᵀy‖∞ of the KKT conditions.
        complementarity: relative max |y_i|·(distance to the bound y_i claims active).
    """

    centroidal_force: float = np.nan
    centroidal_moment: float = np.nan
    force_bound: float = np.nan
    torque_limit: float = np.nan
    joint_limit: float = np.nan
    dual_residual: float = np.nan
    complementarity: float = np.nan


@dataclass
class Timing:
    """Wall-clock time of the tick's stages, ns (``time.perf_counter_ns``)."""

    dynamics_ns: int = 0
    assembly_ns: int = 0
    solve_ns: int = 0
    check_ns: int = 0

    @property
    def total_ns(self) -> int:
        return self.dynamics_ns + self.assembly_ns + self.solve_ns + self.check_ns


@dataclass
class WbcResult:
    """Solution of one tick. Arrays are preallocated and OVERWRITTEN by the next ``solve``
    of the same contact set: use :meth:`copy` to keep one.

    Attributes:
        qdd: (nv,) admissible accelerations q̈_a (base in the local pelvis frame, then joints).
        rho: (4N,) pyramid coefficients ρ_a, N (Eq. 11).
        forces: (N, 3) world-frame contact forces f_c = β_c ρ_c, N.
        tau: (n,) joint torques τ_a, lower rows of Eq. (18), Nm.
        contact_frames: names of the N contacts (row order of ``forces``).
        contact_positions: (N, 3) contact points r_c of this tick, world frame, m (same rows).
        status: :class:`WbcStatus`.
        message: human-readable reason when not OK.
        accuracy: :class:`Accuracy` figures.
        iterations: backend iterations.
        polished: OSQP polishing succeeded.
        backend: name of the backend whose solution this is.
        fallback_used: the primary backend failed the accuracy check and ``backend`` is the
            fallback (see :class:`~thor_wbc.wbc.WholeBodyQP`); ``message`` says why.
        timing: :class:`Timing`.
    """

    qdd: np.ndarray
    rho: np.ndarray
    forces: np.ndarray
    tau: np.ndarray
    contact_frames: tuple[str, ...]
    contact_positions: np.ndarray
    status: WbcStatus = WbcStatus.FAILED
    message: str = ""
    accuracy: Accuracy = field(default_factory=Accuracy)
    iterations: int = 0
    polished: bool = False
    backend: str = ""
    fallback_used: bool = False
    timing: Timing = field(default_factory=Timing)

    @property
    def ok(self) -> bool:
        return self.status is WbcStatus.OK

    def copy(self) -> "WbcResult":
        return copy.deepcopy(self)
