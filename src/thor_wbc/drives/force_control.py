"""SEA force loop of Fig. 5 (Sec. 5.1.2): PID + unity feed-forward + DOB + current notch.

Per actuator, with force reference ``f_a`` and spring-force measurement ``f``::

    e     = f_a − f
    u     = f_a / γ_n  +  K_p e + K_i ∫e + K_d s/(τ_d s + 1) e      (unity FF + PID, A)
    d̂     = Q_d(s) [ P_n⁻¹(s) f ]  −  Q_d(s) [ i ]                   (DOB, A)
    i     = sat( Q_n(s) [ u − d̂ ] )                                  (current notch, Eq. (23) form)

``P_n(s) = γ_n k_n / (m_n s² + b_n s + k_n)`` is the identified plant of Eq. (25) (see
:mod:`thor_wbc.drives.sysid`) and ``Q_d`` a second-order low-pass (≈30 Hz) that makes
``Q_d P_n⁻¹`` proper. The DOB compares the current actually applied in the previous sample
with the current the nominal model says produced the measured force, and feeds the
difference (friction, load motion, model error) back. Because it only uses ``P_n`` it is
decoupled from the PID gains, which can change online. All filters are Tustin
discretisations (:mod:`thor_wbc.drives.filters`) stepped in vectorised form.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thor_wbc.drives.filters import Biquad, LowPass2, NotchFilter, tustin


@dataclass(frozen=True)
class NominalPlant:
    """Identified Eq. (25) model P_n: DC gain γ_n (N/A), k_n (N/m), m_n (kg), b_n (N s/m)."""

    dc_gain: float
    stiffness: float
    mass: float
    damping: float

    @property
    def natural_frequency_hz(self) -> float:
        return math.sqrt(self.stiffness / self.mass) / (2.0 * math.pi)

    @property
    def damping_ratio(self) -> float:
        return self.damping / (2.0 * math.sqrt(self.stiffness * self.mass))

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> NominalPlant:
        return cls(float(p["dc_gain_NpA"]), float(p["stiffness_Npm"]),
                   float(p["mass_kg"]), float(p["damping_Nspm"]))


@dataclass(frozen=True)
class ForceGains:
    """Force-loop gains: K_p (A/N), K_i (A/(N s)), K_d (A s/N), derivative filter (Hz),
    DOB Q-filter break frequency (Hz) and damping ratio, current notch (Hz, Q)."""

    kp: float
    ki: float
    kd: float
    derivative_filter_hz: float
    q_filter_hz: float
    q_filter_zeta: float
    notch_hz: float
    notch_q: float

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> ForceGains:
        return cls(float(p["kp_ApN"]), float(p["ki_ApNs"]), float(p["kd_AspN"]),
                   float(p["derivative_filter_hz"]), float(p["dob"]["q_filter_hz"]),
                   float(p["dob"]["q_filter_zeta"]), float(p["current_notch"]["f_hz"]),
                   float(p["current_notch"]["Q"]))


class ForceController:
    """``m`` force loops of Fig. 5, stepped together at the drive rate.

    Args:
        gains: PID/DOB/notch settings. plant: identified model P_n.
        current_limit: |i| bound (A) of the output and of the integrator.
        dt: sample period (s). m: number of actuators.
        dob: whether the DOB path is active, scalar or (m,) bool (changeable via
            :attr:`dob_enabled`).
    """

    def __init__(self, gains: ForceGains, plant: NominalPlant, current_limit: float,
                 dt: float, m: int, dob: bool | NDArray = True) -> None:
        self.gains, self.plant, self.dt, self.m = gains, plant, float(dt), int(m)
        self.current_limit = float(current_limit)
        self.dob_enabled = np.broadcast_to(np.asarray(dob, dtype=bool), (m,)).copy()
        wq = 2.0 * math.pi * gains.q_filter_hz
        den_q = [1.0, 2.0 * gains.q_filter_zeta * wq, wq * wq]
        g = wq * wq / (plant.dc_gain * plant.stiffness)
        b, a = tustin([g * plant.mass, g * plant.damping, g * plant.stiffness], den_q, dt,
                      prewarp_hz=gains.q_filter_hz)
        self._q_inv_plant = Biquad(b, a, m)          # Q_d P_n^-1 : force -> current
        self._q_current = LowPass2(gains.q_filter_hz, gains.q_filter_zeta, dt, m)  # Q_d
        tau_d = 1.0 / (2.0 * math.pi * gains.derivative_filter_hz)
        b, a = tustin([gains.kd, 0.0], [tau_d, 1.0], dt)
        self._deriv = Biquad(b, a, m)
        self._notch = NotchFilter(gains.notch_hz, gains.notch_q, dt, m)
        self._integral = np.zeros(m)
        self.current = np.zeros(m)       # last commanded (saturated) current (A)
        self.disturbance = np.zeros(m)   # last DOB estimate d̂ (A)

    def reset(self, mask: NDArray | None = None, force: NDArray | float = 0.0) -> None:
        """Clear filter and integrator states (all, or the (m,) bool ``mask`` channels).

        The DOB filters start in the steady state of a constant measured ``force`` (N)
        held by the matching current ``force/γ_n``, so that ``d̂ = 0`` at the restart.
        """
        sel = slice(None) if mask is None else mask
        force = np.broadcast_to(np.asarray(force, dtype=float), (self.m,))
        self._q_inv_plant.reset(force, mask)
        self._q_current.reset(force / self.plant.dc_gain, mask)
        self._deriv.reset(0.0, mask)
        self._notch.reset(0.0, mask)
        self._integral[sel] = 0.0
        self.current[sel] = 0.0
        self.disturbance[sel] = 0.0

    def step(self, f_ref: NDArray, f_meas: NDArray, applied_current: NDArray | None = None) -> NDArray:
        """One sample of the force loop.

        Args:
            f_ref: reference actuator forces f_a (m,) (N).
            f_meas: measured spring forces (m,) (N).
            applied_current: current the plant really received last sample (A); defaults
                to this controller's own saturated output.

        Returns:
            Commanded motor currents (m,) (A), saturated to the current limit.
        """
        g = self.gains
        e = f_ref - f_meas
        self._integral += (g.ki * self.dt) * e
        np.clip(self._integral, -self.current_limit, self.current_limit, out=self._integral)
        u = f_ref / self.plant.dc_gain + g.kp * e + self._integral + self._deriv.step(e)
        i_prev = self.current if applied_current is None else applied_current
        d_hat = self._q_inv_plant.step(f_meas) - self._q_current.step(i_prev)
        self.disturbance[:] = d_hat
        u = np.where(self.dob_enabled, u - d_hat, u)
        i = self._notch.step(u)
        np.clip(i, -self.current_limit, self.current_limit, out=self.current)
        return self.current
