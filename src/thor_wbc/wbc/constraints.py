"""Linear constraints of the whole-body QP, Eqs. (13)-(16) with (18), in scaled variables.

Decision vector (Sec. 3.2): ``x = [q̈ (nv); ρ̃ (4N)]`` with ``ρ = s ρ̃`` (``s``: force scale
in N, so the optimiser sees O(1) forces). Each constraint fills its own block of rows of
the preallocated ``G, l, u`` (``l ≤ G x ≤ u``); rows are scaled to O(1) units
(equalities by ``1/(m g)``, torque rows by ``1/τ_max``). Accuracy is always checked in
physical units by :mod:`thor_wbc.wbc.accuracy`.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from thor_wbc.wbc.backends.base import INFINITY


@dataclass
class TickTerms:
    """Quantities of one tick shared by the constraints (owned and filled by the QP).

    Attributes:
        dyn: robot dynamics, already updated for (q, v).
        q, v: configuration (nq,) and velocity (nv,) of this tick.
        JTB: (nv, 4N) Σ_c J_cᵀ β_c S_c of Eq. (18), unscaled (Nm or N per N of ρ).
        Wbeta: (6, 4N) Σ_c W_c β_c S_c of Eq. (13): [β; (r_c - x)× β].
        force_scale: s in N per unit of ρ̃.
    """

    dyn: object
    q: np.ndarray
    v: np.ndarray
    JTB: np.ndarray
    Wbeta: np.ndarray
    force_scale: float


class Constraint(ABC):
    """A block of ``nrows`` rows of ``l ≤ G x ≤ u``."""

    name: str
    nrows: int
    equality: bool = False

    @abstractmethod
    def pattern(self, out: np.ndarray) -> None:
        """Mark in ``out`` (nrows, nx) bool the entries that may be non-zero at any tick."""

    @abstractmethod
    def fill(self, t: TickTerms, G: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        """Write this tick's rows into the views ``G`` (nrows, nx), ``l``, ``u`` (nrows,)."""


class CentroidalDynamicsConstraint(Constraint):
    """Eq. (13): ``A q̈ + Ȧq̇ = Σ_c W_c β_c ρ_c + w_g`` (6 rows, N and Nm, scaled by 1/(m g)).

    ``w_g = [0, 0, -m g, 0, 0, 0]`` (gravity about the CoM, Eq. 2).
    """

    name = "centroidal_dynamics"
    nrows = 6
    equality = True

    def __init__(self, nv: int, n_rho: int, mass: float, gravity: float) -> None:
        self.nv, self.n_rho = nv, n_rho
        self.row_scale = 1.0 / (mass * gravity)
        self.w_g = np.array([0.0, 0.0, -mass * gravity, 0.0, 0.0, 0.0])

    def pattern(self, out: np.ndarray) -> None:
        out[:, :] = True  # CMM and contact wrench maps are dense

    def fill(self, t: TickTerms, G, l, u) -> None:
        k = self.row_scale
        np.multiply(t.dyn.A, k, out=G[:, : self.nv])
        np.multiply(t.Wbeta, -k * t.force_scale, out=G[:, self.nv:])
        np.subtract(self.w_g, t.dyn.Adot_v, out=l)
        l *= k
        u[:] = l


class JointLimitConstraint(Constraint):
    """Eq. (14): ``q_lo ≤ q + T q̇ + ½T² q̈ ≤ q_hi`` as bounds on the actuated q̈ (rad/s²).

    Args:
        q_lower, q_upper: (n,) joint position limits (rad).
        horizon: T in s (paper: ≈ 0.15 s), the time constant of the approach to a limit.
    """

    name = "joint_limits"
    equality = False

    def __init__(self, q_lower: np.ndarray, q_upper: np.ndarray, horizon: float) -> None:
        self.nrows = q_lower.size
        self.q_lower = np.asarray(q_lower, float).copy()
        self.q_upper = np.asarray(q_upper, float).copy()
        self.T = float(horizon)
        self._gain = 2.0 / self.T ** 2
        self._pred = np.zeros(self.nrows)
        self._rows = np.arange(self.nrows)
        self._cols = self._rows + 6

    def pattern(self, out: np.ndarray) -> None:
        out[self._rows, self._cols] = True

    def fill(self, t: TickTerms, G, l, u) -> None:
        G[self._rows, self._cols] = 1.0
        n = self.nrows
        # prediction q + T q̇ of the actuated joints (q: 7 base coordinates, v: 6)
        np.multiply(t.v[6:], self.T, out=self._pred)
        self._pred += t.q[7: 7 + n]
        np.subtract(self.q_lower, self._pred, out=l)
        l *= self._gain
        np.subtract(self.q_upper, self._pred, out=u)
        u *= self._gain


class TorqueLimitConstraint(Constraint):
    """Eq. (15) through the lower n rows of Eq. (18): ``-τ_max ≤ H_n q̈ - (Σ J_cᵀβ_c)_n ρ + C_n ≤ τ_max``.

    Rows are divided by τ_max (fraction of the limit). ``tau_max`` (n,) in Nm, symmetric.
    """

    name = "torque_limits"
    equality = False

    def __init__(self, tau_max: np.ndarray, H_pattern: np.ndarray, JTB_pattern: np.ndarray) -> None:
        self.tau_max = np.asarray(tau_max, float).copy()
        if np.any(self.tau_max <= 0.0):
            raise ValueError(f"torque limits must be > 0, got {self.tau_max}")
        self.nrows = self.tau_max.size
        self._inv = 1.0 / self.tau_max
        self._H_pattern = H_pattern[6:]
        self._JTB_pattern = JTB_pattern[6:]

    def pattern(self, out: np.ndarray) -> None:
        nv = self._H_pattern.shape[1]
        out[:, :nv] = self._H_pattern
        out[:, nv:] = self._JTB_pattern

    def fill(self, t: TickTerms, G, l, u) -> None:
        nv = t.dyn.nv
        inv = self._inv[:, None]
        np.multiply(t.dyn.H[6:], inv, out=G[:, :nv])
        np.multiply(t.JTB[6:], inv, out=G[:, nv:])
        G[:, nv:] *= -t.force_scale
        np.subtract(-1.0, np.multiply(t.dyn.C[6:], self._inv, out=l), out=l)
        np.add(2.0, l, out=u)  # (τ_max - C)/τ_max = 2 + (-τ_max - C)/τ_max


class ContactForceBounds(Constraint):
    """Eq. (16): ``ρ ≥ 0`` (with Eq. 11 this is the friction pyramid)."""

    name = "contact_force_bounds"
    equality = False

    def __init__(self, nv: int, n_rho: int) -> None:
        self.nv = nv
        self.nrows = n_rho
        self._rows = np.arange(n_rho)
        self._cols = self._rows + nv

    def pattern(self, out: np.ndarray) -> None:
        out[self._rows, self._cols] = True

    def fill(self, t: TickTerms, G, l, u) -> None:
        G[self._rows, self._cols] = 1.0
        l[:] = 0.0
        u[:] = INFINITY
