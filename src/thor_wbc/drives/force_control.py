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
discretisations (:mod:`thor_wbc.drives.filters`); one sample of all loops is the compiled
:func:`force_loop_step`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from thor_wbc.drives.filters import Biquad, LowPass2, NotchFilter, biquad_channel, tustin
from thor_wbc.params import doc


@dataclass(frozen=True)
class NominalPlant:
    """Identified Eq. (25) model P_n (``drives.nominal_plant``, from ``scripts/bench.py drive``); each
    field's meaning, unit and range is its :func:`~thor_wbc.params.doc` metadata."""

    dc_gain: float = field(metadata=doc("DC gain γ_n of P_n, Eq. (25)", "N/A", gt=0, name="dc_gain_NpA"))
    stiffness: float = field(metadata=doc("stiffness k_n of P_n", "N/m", gt=0, name="stiffness_Npm"))
    mass: float = field(metadata=doc("mass m_n of P_n", "kg", gt=0, name="mass_kg"))
    damping: float = field(metadata=doc("damping b_n of P_n", "N s/m", ge=0, name="damping_Nspm"))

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
    """Force-loop gains and filters of Fig. 5 (``drives.force_control``); each field's meaning,
    unit and range is its :func:`~thor_wbc.params.doc` metadata."""

    kp: float = field(metadata=doc("proportional gain K_p on the force error", "A/N", ge=0, name="kp_ApN"))
    ki: float = field(metadata=doc("integral gain K_i", "A/(N s)", ge=0, name="ki_ApNs"))
    kd: float = field(metadata=doc("derivative gain K_d", "A s/N", ge=0, name="kd_AspN"))
    derivative_filter_hz: float = field(metadata=doc(
        "break frequency 1 / (2π τ_d) of the derivative's low-pass K_d s / (τ_d s + 1) (200 Hz made the "
        "current chatter at the Nyquist frequency of the 2 kHz loop)", "Hz", gt=0))
    q_filter_hz: float = field(metadata=doc(
        "break frequency of the DOB low-pass Q_d (paper: 30 Hz)", "Hz", gt=0, name="dob.q_filter_hz"))
    q_filter_zeta: float = field(metadata=doc(
        "damping ratio of Q_d", "-", gt=0, name="dob.q_filter_zeta"))
    notch_hz: float = field(metadata=doc(
        "frequency of the notch Q_n (Eq. (23) form) on the motor current (paper: a resonance near 300 Hz)",
        "Hz", gt=0, name="current_notch.f_hz"))
    notch_q: float = field(metadata=doc("Q of the motor-current notch Q_n", "-", gt=0, name="current_notch.Q"))

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> ForceGains:
        return cls(float(p["kp_ApN"]), float(p["ki_ApNs"]), float(p["kd_AspN"]),
                   float(p["derivative_filter_hz"]), float(p["dob"]["q_filter_hz"]),
                   float(p["dob"]["q_filter_zeta"]), float(p["current_notch"]["f_hz"]),
                   float(p["current_notch"]["Q"]))


@njit(cache=True)
def force_loop_step(f_ref: NDArray, f_meas: NDArray, applied: NDArray, gains: NDArray,
                    filt_coef: NDArray, filt_z: NDArray, notch_coef: NDArray, notch_z: NDArray,
                    integral: NDArray, dob: NDArray, disturbance: NDArray, current: NDArray) -> None:
    """One sample of ``m`` force loops (the block diagram in the module docstring).

    Args:
        f_ref, f_meas, applied: f_a (N), measured force (N), current applied last sample (A), (m,).
        gains: ``(K_p, K_i Δt, γ_n, current limit)``.
        filt_coef, filt_z: the ``3m`` stacked filters (derivative, ``Q_d P_n⁻¹``, ``Q_d``),
            :class:`~thor_wbc.drives.filters.Biquad` layout; notch_coef, notch_z: the current notch.
        integral, disturbance, current: per-loop state and outputs, updated in place.
        dob: (m,) bool, DOB path active.
    """
    m = f_ref.shape[0]
    kp, ki_dt, dc_gain, lim = gains[0], gains[1], gains[2], gains[3]
    for c in range(m):
        e = f_ref[c] - f_meas[c]
        integ = min(max(integral[c] + e * ki_dt, -lim), lim)
        integral[c] = integ
        derivative = biquad_channel(filt_coef, filt_z, c, e)
        from_force = biquad_channel(filt_coef, filt_z, m + c, f_meas[c])
        from_current = biquad_channel(filt_coef, filt_z, 2 * m + c, applied[c])
        u = f_ref[c] / dc_gain + kp * e + integ + derivative     # unity feed-forward + PID
        d_hat = from_force - from_current
        disturbance[c] = d_hat
        if dob[c]:
            u -= d_hat
        current[c] = min(max(biquad_channel(notch_coef, notch_z, c, u), -lim), lim)


class ForceController:
    """``m`` force loops of Fig. 5, stepped together at the drive rate.

    Args:
        gains: PID/DOB/notch settings. plant: identified model P_n.
        current_limit: |i| bound (A) of the output and of the integrator.
        dt: sample period (s). m: number of actuators.
        dob: whether the DOB path is active, scalar or (m,) bool (changeable via
            :attr:`dob_enabled`).

    The three filters fed by measured signals — the PID derivative ``K_d s/(τ_d s+1)`` of
    ``e``, ``Q_d P_n⁻¹`` of ``f`` and ``Q_d`` of ``i`` — are stacked into one
    :class:`~thor_wbc.drives.filters.Biquad` of ``3m`` channels (rows in that order), stepped
    by :func:`force_loop_step`.
    """

    def __init__(self, gains: ForceGains, plant: NominalPlant, current_limit: float,
                 dt: float, m: int, dob: bool | NDArray = True) -> None:
        self.gains, self.plant, self.dt, self.m = gains, plant, float(dt), int(m)
        self.current_limit = float(current_limit)
        self.dob_enabled = np.broadcast_to(np.asarray(dob, dtype=bool), (m,)).copy()
        tau_d = 1.0 / (2.0 * math.pi * gains.derivative_filter_hz)
        b_d, a_d = tustin([gains.kd, 0.0], [tau_d, 1.0], dt)                       # K_d s/(τ_d s+1)
        wq = 2.0 * math.pi * gains.q_filter_hz
        den_q = [1.0, 2.0 * gains.q_filter_zeta * wq, wq * wq]
        g = wq * wq / (plant.dc_gain * plant.stiffness)
        b_p, a_p = tustin([g * plant.mass, g * plant.damping, g * plant.stiffness], den_q, dt,
                          prewarp_hz=gains.q_filter_hz)                            # Q_d P_n^-1: force -> current
        q_d = LowPass2(gains.q_filter_hz, gains.q_filter_zeta, dt, 1)               # Q_d
        b_q = [q_d.b0[0], q_d.b1[0], q_d.b2[0]]
        a_q = [1.0, q_d.a1[0], q_d.a2[0]]
        self._filters = Biquad(np.repeat([b_d, b_p, b_q], m, axis=0),
                               np.repeat([a_d, a_p, a_q], m, axis=0), 3 * m)
        self._notch = NotchFilter(gains.notch_hz, gains.notch_q, dt, m)
        self._integral = np.zeros(m)
        self.kernel_gains = np.array([gains.kp, gains.ki * self.dt, plant.dc_gain, self.current_limit])
        self.current = np.zeros(m)       # last commanded (saturated) current (A)
        self.disturbance = np.zeros(m)   # last DOB estimate d̂ (A)

    def reset(self, mask: NDArray | None = None, force: NDArray | float = 0.0) -> None:
        """Clear filter and integrator states (all, or the (m,) bool ``mask`` channels).

        The DOB filters start in the steady state of a constant measured ``force`` (N)
        held by the matching current ``force/γ_n``, so that ``d̂ = 0`` at the restart.
        """
        sel = slice(None) if mask is None else mask
        force = np.broadcast_to(np.asarray(force, dtype=float), (self.m,))
        x0 = np.concatenate([np.zeros(self.m), force, force / self.plant.dc_gain])
        self._filters.reset(x0, None if mask is None else np.tile(np.asarray(mask, dtype=bool), 3))
        self._notch.reset(0.0, mask)
        self._integral[sel] = 0.0
        self.current[sel] = 0.0
        self.disturbance[sel] = 0.0

    def kernel_args(self) -> tuple[NDArray, ...]:
        """The arrays :func:`force_loop_step` takes after its three inputs (state updated in place)."""
        return (self.kernel_gains, self._filters.coef, self._filters.z, self._notch.coef, self._notch.z,
                self._integral, self.dob_enabled, self.disturbance, self.current)

    def step(self, f_ref: NDArray, f_meas: NDArray, applied_current: NDArray | None = None) -> NDArray:
        """One sample of the force loop.

        Args:
            f_ref: reference actuator forces f_a (m,) (N).
            f_meas: measured spring forces (m,) (N).
            applied_current: current the plant really received last sample (A); defaults
                to this controller's own saturated output.

        Returns:
            Commanded motor currents (m,) (A), saturated to the current limit (an internal
            array, overwritten by the next call).
        """
        f_ref, f_meas = np.asarray(f_ref, dtype=float), np.asarray(f_meas, dtype=float)
        applied = self.current if applied_current is None else np.asarray(applied_current, dtype=float)
        if not f_ref.shape == f_meas.shape == applied.shape == (self.m,):
            raise ValueError(f"force loop: expected ({self.m},) inputs, got {f_ref.shape}, {f_meas.shape}, "
                             f"{applied.shape}")
        force_loop_step(f_ref, f_meas, applied, *self.kernel_args())
        return self.current
