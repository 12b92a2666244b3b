"""Linear series-elastic actuator plant, Eq. (25), coupled to the joint motion (Sec. 5.1.2).

``m`` actuators are simulated together (arrays of length ``m``). Per actuator, with the
motor-side ("sprung") position ``x`` along the actuator axis (ball-screw nut, motor
housing and reflected rotor inertia lumped into ``m_L``) and the load-side actuator length
``ℓ(q)`` supplied by the joint mechanism (both measured from the zero-force length at
``q = 0``), the state equations are::

    f       = k_S (x − ℓ)                              spring force on the load (N)
    m_L ẍ   = γ i − f − b_L ẋ − F_fr(ẋ)                motor side
    γ       = η_s K_t N 2π / p                          current → ball-screw force (N/A)

with ``K_t`` the motor torque constant, ``N`` the pulley ratio, ``p`` the screw pitch and
``η_s`` the screw efficiency. With the load end fixed (``ℓ`` const) the current-to-force
transfer function is exactly Eq. (25), ``F/I = γ k_S / (m_L s² + b_L s + k_S)``. When the
joint moves, ``ℓ`` moves and the spring force changes with it, as on the robot.

Friction ``F_fr`` is Coulomb + stiction with a Stribeck decay,
``|F_fr| ≤ F_c + (F_s − F_c) exp(−(ẋ/v_s)²)``, applied as a bounded impulse per
integration step (velocity-level time stepping): the motor sticks whenever friction can
hold it, so ≈200 N of breakaway force is really needed, without a stiff smoothing term.

Limits: current ``|i| ≤ F_peak/γ`` (derated to ``F_cont/γ`` while an I²t thermal state
exceeds the continuous rating), and a linear force-speed envelope when motoring,
``|γ i| ≤ F_stall (1 − |ẋ|/v_max)`` (zero force at the maximum velocity ``v_max``).
The motor side is integrated with semi-implicit Euler; the load length is extrapolated
with ``ℓ̇`` inside a step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class SeaSpec:
    """Physical parameters of one SEA (Table 1 and the friction/mass assumptions).

    Attributes:
        ball_screw_pitch: screw lead p (m/rev). pulley_ratio: N. torque_constant: K_t (Nm/A).
        screw_efficiency: η_s. spring_stiffness: k_S (N/m). sprung_mass: m_L (kg).
        transmission_damping: b_L (N s/m). stiction, coulomb: F_s, F_c (N).
        stribeck_velocity: v_s (m/s). max_velocity: v_max (m/s). stall_force: F_stall (N).
        peak_force, continuous_force: F_peak, F_cont (N). thermal_time_constant: τ_th (s).
        force_noise: std of the spring-deflection force sensor noise (N).
    """

    ball_screw_pitch: float
    pulley_ratio: float
    torque_constant: float
    screw_efficiency: float
    spring_stiffness: float
    sprung_mass: float
    transmission_damping: float
    stiction: float
    coulomb: float
    stribeck_velocity: float
    max_velocity: float
    stall_force: float
    peak_force: float
    continuous_force: float
    thermal_time_constant: float
    force_noise: float

    @property
    def gamma(self) -> float:
        """DC gain γ of Eq. (25): ball-screw force per motor current (N/A)."""
        return (self.screw_efficiency * self.torque_constant * self.pulley_ratio
                * 2.0 * math.pi / self.ball_screw_pitch)

    @property
    def peak_current(self) -> float:
        """Current giving the peak force (A)."""
        return self.peak_force / self.gamma

    @property
    def continuous_current(self) -> float:
        """Current giving the continuous force (A)."""
        return self.continuous_force / self.gamma

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> SeaSpec:
        """Build from the ``drives.sea`` parameter dict (keys with unit suffixes)."""
        return cls(
            ball_screw_pitch=float(p["ball_screw_pitch_m"]),
            pulley_ratio=float(p["pulley_ratio"]),
            torque_constant=float(p["torque_constant_NmpA"]),
            screw_efficiency=float(p["screw_efficiency"]),
            spring_stiffness=float(p["spring_stiffness_Npm"]),
            sprung_mass=float(p["sprung_mass_kg"]),
            transmission_damping=float(p["transmission_damping_Nspm"]),
            stiction=float(p["stiction_N"]),
            coulomb=float(p["coulomb_N"]),
            stribeck_velocity=float(p["stribeck_velocity_mps"]),
            max_velocity=float(p["max_velocity_mps"]),
            stall_force=float(p["stall_force_N"]),
            peak_force=float(p["peak_force_N"]),
            continuous_force=float(p["continuous_force_N"]),
            thermal_time_constant=float(p["thermal_time_constant_s"]),
            force_noise=float(p["force_noise_N"]),
        )


class SeaPlant:
    """``m`` SEA plants (Eq. (25) with friction and limits), stepped together.

    Args:
        spec: physical parameters (shared by all actuators).
        m: number of actuators.
        seed: seed of the force-sensor noise generator.
    """

    def __init__(self, spec: SeaSpec, m: int, seed: int = 0) -> None:
        self.spec, self.m = spec, int(m)
        self.gamma = spec.gamma
        self.x = np.zeros(m)          # motor-side position (m)
        self.xd = np.zeros(m)         # motor-side velocity (m/s)
        self.ell = np.zeros(m)        # load-side length used last (m)
        self.current = np.zeros(m)    # applied (saturated) current (A)
        self.friction = np.zeros(m)   # friction force applied last step (N)
        self.thermal = np.zeros(m)    # low-passed i² (A²)
        self._rng = np.random.default_rng(seed)
        # |ẋ| up to which the force-speed line allows the full peak current (no clipping)
        self._v_knee = spec.max_velocity * (1.0 - spec.peak_force / spec.stall_force)
        self._w = np.zeros((4, m))    # work arrays of step()

    def reset(self, ell: NDArray | float = 0.0, force: NDArray | float = 0.0) -> None:
        """Start at rest with load length ``ell`` (m) and spring force ``force`` (N)."""
        self.ell[:] = ell
        self.x[:] = self.ell + np.asarray(force, dtype=float) / self.spec.spring_stiffness
        self.xd[:] = 0.0
        self.current[:] = 0.0
        self.friction[:] = 0.0
        self.thermal[:] = 0.0

    @property
    def force(self) -> NDArray:
        """True spring force on the load ``k_S (x − ℓ)`` (N)."""
        return self.spec.spring_stiffness * (self.x - self.ell)

    def measured_force(self, out: NDArray | None = None) -> NDArray:
        """Spring-deflection force sensor reading (true force + Gaussian noise) (N).

        Args:
            out: (m,) array to write the reading into (a new array if ``None``).
        """
        out = np.empty(self.m) if out is None else out
        np.subtract(self.x, self.ell, out=out)
        out *= self.spec.spring_stiffness
        if self.spec.force_noise > 0.0:
            out += self._rng.normal(0.0, self.spec.force_noise, self.m)
        return out

    def saturate(self, current: NDArray, out: NDArray | None = None) -> NDArray:
        """Apply the current limit (thermal derating) and the force-speed envelope (A).

        Args:
            current: requested currents (m,) (A).
            out: (m,) array for the result (a new array if ``None``); may be ``current``.
        """
        s = self.spec
        out = np.empty(self.m) if out is None else out
        ci = s.continuous_current
        if (self.thermal > ci * ci).any():
            i_lim = np.where(self.thermal > ci * ci, ci, s.peak_current)
            np.minimum(current, i_lim, out=out)
            np.maximum(out, -i_lim, out=out)
        else:
            np.minimum(current, s.peak_current, out=out)
            np.maximum(out, -s.peak_current, out=out)
        speed = np.abs(self.xd)
        if speed.max() > self._v_knee:          # the envelope can bind below the current limit
            env = s.stall_force / self.gamma * np.clip(1.0 - speed / s.max_velocity, 0.0, 1.0)
            motoring = out * self.xd > 0.0
            np.copyto(out, np.clip(out, -env, env), where=motoring)
        return out

    def step(self, current: NDArray, ell: NDArray, ell_dot: NDArray, dt: float) -> NDArray:
        """Advance by ``dt`` with motor current ``current`` (A) held.

        Args:
            current: commanded motor currents (m,) (A), saturated here.
            ell, ell_dot: load-side actuator length (m) and rate (m/s) at the start of
                the step, from the joint state through the mechanism ``ℓ(q)``, ``J_ℓ q̇``.
            dt: step (s).

        Returns:
            Spring force on the load at the end of the step (m,) (N).
        """
        s = self.spec
        i = self.saturate(current, out=self.current)
        v, w, t = self.xd, self._w[0], self._w[1]
        # thermal += dt/τ (i² − thermal)
        np.multiply(i, i, out=t)
        t -= self.thermal
        t *= dt / s.thermal_time_constant
        self.thermal += t
        # v_free = v + dt/m (γ i − k_S (x − ℓ) − b_L v)
        v_free = self._w[2]
        np.subtract(self.x, ell, out=t)
        t *= s.spring_stiffness
        np.multiply(i, self.gamma, out=w)
        w -= t
        np.multiply(v, s.transmission_damping, out=t)
        w -= t
        w *= dt / s.sprung_mass
        np.add(v, w, out=v_free)
        # friction bound F_c + (F_s − F_c) exp(−(v/v_s)²), applied as an impulse
        np.divide(v, s.stribeck_velocity, out=t)
        np.square(t, out=t)
        np.negative(t, out=t)
        np.exp(t, out=t)
        t *= s.stiction - s.coulomb
        t += s.coulomb
        t *= dt / s.sprung_mass
        v_new = self._w[3]
        np.abs(v_free, out=v_new)
        v_new -= t
        np.maximum(v_new, 0.0, out=v_new)
        np.sign(v_free, out=t)
        v_new *= t
        np.subtract(v_free, v_new, out=self.friction)
        self.friction *= s.sprung_mass / dt
        v[:] = v_new
        np.multiply(v_new, dt, out=t)
        self.x += t
        # ℓ at the end of the step
        np.multiply(ell_dot, dt, out=t)
        np.add(ell, t, out=self.ell)
        return self.force
