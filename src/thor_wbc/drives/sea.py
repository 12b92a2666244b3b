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
with ``ℓ̇`` inside a step. One step of all actuators is the compiled :func:`sea_plant_step`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from thor_wbc.params import doc


@dataclass(frozen=True)
class SeaSpec:
    """Physical parameters of one SEA (Table 1 and the friction/mass assumptions, ``drives.sea``);
    each field's meaning, unit and range is its :func:`~thor_wbc.params.doc` metadata."""

    ball_screw_pitch: float = field(metadata=doc(
        "ball-screw lead p (Table 1: 2 mm)", "m/rev", gt=0, name="ball_screw_pitch_m"))
    pulley_ratio: float = field(metadata=doc("motor pulley ratio N (Table 1: 3)", "-", gt=0))
    torque_constant: float = field(metadata=doc(
        "motor torque constant K_t (Table 1: 0.0255 Nm/A)", "N m/A", gt=0, name="torque_constant_NmpA"))
    screw_efficiency: float = field(metadata=doc(
        "ball-screw efficiency η_s (assumed): γ = η_s K_t N 2π / p of Eq. (25) (216 N/A)", "-", gt=0, le=1))
    spring_stiffness: float = field(metadata=doc(
        "spring stiffness k_S of Eq. (25) (Table 1: 655 N/mm)", "N/m", gt=0, name="spring_stiffness_Npm"))
    sprung_mass: float = field(metadata=doc(
        "lumped sprung mass m_L of Eq. (25): reflected rotor, ball screw and motor housing (assumed)", "kg",
        gt=0, name="sprung_mass_kg"))
    transmission_damping: float = field(metadata=doc(
        "transmission damping b_L of Eq. (25) (assumed; open-loop ζ ≈ 0.09)", "N s/m", ge=0,
        name="transmission_damping_Nspm"))
    stiction: float = field(metadata=doc(
        "breakaway (stiction) friction F_s (Sec. 5.1.2: ~200 N)", "N", ge=0, name="stiction_N"))
    coulomb: float = field(metadata=doc("sliding (Coulomb) friction F_c (assumed)", "N", ge=0, name="coulomb_N"))
    stribeck_velocity: float = field(metadata=doc(
        "Stribeck velocity v_s: friction decays from F_s to F_c as exp(−(ẋ/v_s)²) (assumed)", "m/s", gt=0,
        name="stribeck_velocity_mps"))
    max_velocity: float = field(metadata=doc(
        "maximum velocity v_max, zero force on the force-speed line (Table 1: 0.2 m/s)", "m/s", gt=0,
        name="max_velocity_mps"))
    stall_force: float = field(metadata=doc(
        "F_stall of the force-speed line |γ i| ≤ F_stall (1 − |ẋ|/v_max) when motoring (assumed: the full "
        "peak force up to 0.1 m/s)", "N", gt=0, name="stall_force_N"))
    peak_force: float = field(metadata=doc(
        "peak force F_peak: the current limit F_peak / γ (Table 1 maximum force: 2225 N)", "N", gt=0,
        name="peak_force_N"))
    continuous_force: float = field(metadata=doc(
        "continuous force F_cont: the current is derated to F_cont / γ while the I²t state exceeds it "
        "(Table 1: 640 N)", "N", gt=0, name="continuous_force_N"))
    thermal_time_constant: float = field(metadata=doc(
        "time constant τ_th of the I²t thermal state (assumed)", "s", gt=0, name="thermal_time_constant_s"))
    force_noise: float = field(metadata=doc(
        "std dev of the spring-deflection force sensor noise (assumed)", "N", ge=0, name="force_noise_N"))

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


# layout of SeaPlant.constants, the scalars sea_plant_step reads
_K_S, _M_L, _B_L, _GAMMA, _F_S, _F_C, _V_S, _V_MAX, _I_STALL, _I_PEAK, _I_CONT, _TAU_TH, _V_KNEE = range(13)


@njit(cache=True, inline="always")
def saturate_current(current: float, xd: float, thermal: float, c: NDArray) -> float:
    """Current limit (derated to the continuous rating while the I²t state exceeds it), then
    the force-speed envelope ``|i| ≤ (F_stall/γ)(1 − |ẋ|/v_max)`` when motoring (A)."""
    i_lim = c[_I_CONT] if thermal > c[_I_CONT] * c[_I_CONT] else c[_I_PEAK]
    i = min(max(current, -i_lim), i_lim)
    speed = abs(xd)
    if speed > c[_V_KNEE] and i * xd > 0.0:       # below the knee the envelope cannot bind
        env = c[_I_STALL] * min(max(1.0 - speed / c[_V_MAX], 0.0), 1.0)
        i = min(max(i, -env), env)
    return i


@njit(cache=True, inline="always")
def sea_plant_step(current_cmd: NDArray, ell: NDArray, ell_dot: NDArray, dt: float, c: NDArray,
                   x: NDArray, xd: NDArray, ell_end: NDArray, current: NDArray, friction: NDArray,
                   thermal: NDArray, force: NDArray) -> None:
    """One step of ``m`` plants (module docstring) with the currents ``current_cmd`` (A) held.

    ``ell``, ``ell_dot`` are the load lengths (m) and rates (m/s) at the start of the step;
    ``c`` the constants of :attr:`SeaPlant.constants`; the state arrays are updated in place
    and ``force`` receives the spring force at the end of the step (N).
    """
    for k in range(current_cmd.shape[0]):
        i = saturate_current(current_cmd[k], xd[k], thermal[k], c)
        current[k] = i
        thermal[k] += dt / c[_TAU_TH] * (i * i - thermal[k])
        v = xd[k]
        v_free = v + dt / c[_M_L] * (c[_GAMMA] * i - c[_K_S] * (x[k] - ell[k]) - c[_B_L] * v)
        # friction bound F_c + (F_s − F_c) exp(−(v/v_s)²), applied as an impulse
        r = v / c[_V_S]
        bound = (c[_F_C] + (c[_F_S] - c[_F_C]) * math.exp(-r * r)) * dt / c[_M_L]
        v_new = max(abs(v_free) - bound, 0.0)
        if v_free < 0.0:
            v_new = -v_new
        friction[k] = (v_free - v_new) * c[_M_L] / dt
        xd[k] = v_new
        x[k] += v_new * dt
        ell_end[k] = ell[k] + ell_dot[k] * dt
        force[k] = c[_K_S] * (x[k] - ell_end[k])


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
        self._force = np.zeros(m)     # spring force at the end of the last step (N)
        self._noise = np.zeros((0, m))   # sensor noise drawn ahead, one row per reading
        self._noise_row = 0
        # |ẋ| up to which the force-speed line allows the full peak current (no clipping)
        v_knee = spec.max_velocity * (1.0 - spec.peak_force / spec.stall_force)
        self.constants = np.array([
            spec.spring_stiffness, spec.sprung_mass, spec.transmission_damping, self.gamma, spec.stiction,
            spec.coulomb, spec.stribeck_velocity, spec.max_velocity, spec.stall_force / self.gamma,
            spec.peak_current, spec.continuous_current, spec.thermal_time_constant, v_knee])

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

    def sensor_noise(self) -> NDArray:
        """The force-sensor noise of the next reading (m,) (N), drawn 256 readings at a time
        (the same sequence as one draw per reading)."""
        if self._noise_row == len(self._noise):
            self._noise = self._rng.normal(0.0, self.spec.force_noise, (256, self.m))
            self._noise_row = 0
        self._noise_row += 1
        return self._noise[self._noise_row - 1]

    def measured_force(self, out: NDArray | None = None) -> NDArray:
        """Spring-deflection force sensor reading (true force + Gaussian noise) (N).

        Args:
            out: (m,) array to write the reading into (a new array if ``None``).
        """
        out = np.empty(self.m) if out is None else out
        np.subtract(self.x, self.ell, out=out)
        out *= self.spec.spring_stiffness
        if self.spec.force_noise > 0.0:
            out += self.sensor_noise()
        return out

    def saturate(self, current: NDArray, out: NDArray | None = None) -> NDArray:
        """Apply the current limit (thermal derating) and the force-speed envelope (A).

        Args:
            current: requested currents (m,) (A).
            out: (m,) array for the result (a new array if ``None``); may be ``current``.
        """
        out = np.empty(self.m) if out is None else out
        for k in range(self.m):
            out[k] = saturate_current(float(current[k]), float(self.xd[k]), float(self.thermal[k]), self.constants)
        return out

    def state_args(self) -> tuple[NDArray, ...]:
        """The arrays :func:`sea_plant_step` takes after ``dt``."""
        return (self.constants, self.x, self.xd, self.ell, self.current, self.friction, self.thermal, self._force)

    def step(self, current: NDArray, ell: NDArray, ell_dot: NDArray, dt: float) -> NDArray:
        """Advance by ``dt`` with motor current ``current`` (A) held.

        Args:
            current: commanded motor currents (m,) (A), saturated here.
            ell, ell_dot: load-side actuator length (m) and rate (m/s) at the start of
                the step, from the joint state through the mechanism ``ℓ(q)``, ``J_ℓ q̇``.
            dt: step (s).

        Returns:
            Spring force on the load at the end of the step (m,) (N), an internal array
            overwritten by the next step.
        """
        args = [np.asarray(a, dtype=float) for a in (current, ell, ell_dot)]
        if any(a.shape != (self.m,) for a in args):
            raise ValueError(f"SEA plant: expected ({self.m},) inputs, got {[a.shape for a in args]}")
        sea_plant_step(*args, float(dt), *self.state_args())
        return self._force
