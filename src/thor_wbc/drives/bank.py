"""All 30 joint drives of the robot behind one façade (Sec. 5.1, Fig. 5).

:class:`DriveBank` turns the low-level setpoints sent by the whole-body controller
(torque ``τ*_a``, velocity ``q̇*_a``, position ``q*_a`` per joint) into the torques the
actuators really apply to the joints, at the drive rate (2 kHz):

- legs (12 joints, 12 linear SEAs): joint impedance of Eq. (27) (or Eq. (26)) through the
  mechanism Jacobian, ``f_a = J_ℓ^{-T}(τ*_a + k_q(q*_a − q)) + b_ℓ(η J_ℓ q̇*_a − ℓ̇_m)``
  with ``ℓ̇_m`` the motor-side (pre-transmission encoder) velocity, then the force loops of
  :mod:`~thor_wbc.drives.force_control` and the SEA plants of :mod:`~thor_wbc.drives.sea`,
  whose load side follows the joint through ``ℓ(q)``; the joint torque is ``τ = J_ℓᵀ f``.
  (Eq. (27) as printed adds the actuator damping force inside ``J_ℓ^{-T}(·)``; it is an
  actuator-space force, so it is added after the inverse statics here.)
- upper body (18 joints): stiff drives with high-gain velocity control,
  ``τ = sat(τ*_a + K_v (q̇*_a − q̇))``.
- ``model: ideal``: every joint is an ideal torque source, ``τ = sat(τ*_a)``.

Each joint has a mode (:class:`DriveMode`): ENABLED, DISABLED (no current, zero torque
command), DAMPING or FAULT (safe damping ``τ* = −b q̇``, velocity setpoint 0).

A drive period is two numba-compiled passes over the joints (:func:`_setpoints` once per
step, :func:`_sea_tick` per period) built from the mechanism, force-loop and plant kernels of
the modules above, so every equation is written once; the simulator runs them 2000 times per
simulated second (a bank step of one period: ~15 µs here, against ~100 µs as numpy array operations).
"""
from __future__ import annotations

import enum
from typing import Any, Sequence

import numpy as np
from numba import njit
from numpy.typing import NDArray

from thor_wbc.drives.force_control import ForceController, ForceGains, NominalPlant, force_loop_step
from thor_wbc.drives.mechanisms import (LinearMechanism, MechanismError, ParallelMechanism, inverse_statics,
                                        inverse_statics_into, parallel_kinematics)
from thor_wbc.drives.sea import SeaPlant, SeaSpec, sea_plant_step
from thor_wbc.finite import is_finite, why_not_finite


class DriveInputError(ValueError):
    """A setpoint or joint state is non-finite, mis-shaped, or the step is not a whole
    number of drive periods."""


class DriveConfigError(ValueError):
    """The drive parameters do not match the joint list."""


class DriveMode(enum.IntEnum):
    """Operating mode of one joint axis."""

    DISABLED = 0
    ENABLED = 1
    DAMPING = 2
    FAULT = 3


PARALLEL_PAIRS = (("hip_yaw", "hip_roll", "hip_yaw_roll"), ("ankle_pitch", "ankle_roll", "ankle_pitch_roll"))
LINEAR_JOINTS = ("hip_pitch", "knee_pitch")


def per_joint(table: dict[str, float], joint_names: Sequence[str], what: str) -> NDArray:
    """Look a per-joint value up by the name without ``l_``/``r_`` (whole, then first word)."""
    out = np.empty(len(joint_names))
    for k, name in enumerate(joint_names):
        base = name[2:] if name[:2] in ("l_", "r_") else name
        key = base if base in table else base.split("_")[0]
        if key not in table:
            raise DriveConfigError(f"no {what} for joint '{name}' (looked up '{base}', '{key}')")
        out[k] = float(table[key])
    return out


@njit(cache=True)
def _setpoints(q: NDArray, qd: NDArray, q_cmd: NDArray, tau_eff: NDArray, qd_eff: NDArray, g_en: NDArray,
               joint_law: NDArray, sea: NDArray, par_idx: NDArray, lin_idx: NDArray, tau_max: NDArray,
               rot: NDArray, rot_fb: NDArray, r: NDArray, tau_sea: NDArray, q_sea0: NDArray, q_sea: NDArray,
               qd_sea: NDArray, qd_pair: NDArray, rates: NDArray, tau: NDArray, tau_meas: NDArray) -> None:
    """What stays constant over the drive periods of one step: the SEA joints' torque
    setpoints (Eq. (27)/(26) before the inverse statics, clipped), their joint state and
    rates (the single-SEA columns of ``rates``; ``qd_pair`` for the pairs), and the rotary
    drives' velocity loops ``τ = sat(τ*_a + K_v (q̇*_a − q̇))`` into ``tau``/``tau_meas``.
    ``joint_law`` is ``(k_q, b_q, η, joint damping on?)``; the rest as in :class:`DriveBank`."""
    k_q, b_q, eta, joint_damping = joint_law[0], joint_law[1], joint_law[2], joint_law[3] != 0.0
    for s in range(sea.shape[0]):
        j = sea[s]
        t = tau_eff[j] + k_q * g_en[j] * (q_cmd[j] - q[j])
        if joint_damping:
            t += b_q * (eta * qd_eff[j] - qd[j])
        tau_sea[s] = min(max(t, -tau_max[j]), tau_max[j])
        q_sea0[s] = q[j]
        q_sea[s] = q[j]
        qd_sea[s] = qd[j]
    for m in range(par_idx.shape[0]):
        for i in range(2):
            qd_pair[m, i, 0] = qd[par_idx[m, i]]
            qd_pair[m, i, 1] = qd_eff[par_idx[m, i]]
    npar = 2 * par_idx.shape[0]
    for k in range(lin_idx.shape[0]):
        rates[0, npar + k] = r[k] * qd[lin_idx[k]]
        rates[1, npar + k] = r[k] * qd_eff[lin_idx[k]]
    for k in range(rot.shape[0]):
        j = rot[k]
        t = tau_eff[j] + (qd_eff[j] - qd[j]) * rot_fb[k]
        t = min(max(t, -tau_max[j]), tau_max[j])
        tau[j] = t
        tau_meas[j] = t


@njit(cache=True)
def _sea_tick(q_sea: NDArray, qd_pair: NDArray, rates: NDArray, tau_sea: NDArray, r: NDArray,
              mech_coef: NDArray, length0: NDArray, jac: NDArray, ell: NDArray, impedance: NDArray,
              noise: NDArray, sea_off: NDArray, f_ref: NDArray, f_meas: NDArray, fc: tuple, plant: tuple,
              dt: float, tau_true: NDArray, tau_meas: NDArray) -> int:
    """One drive period of the SEA joints (:meth:`DriveBank._tick`); returns −1, or the index
    of a mechanism whose Jacobian is singular (nothing is stepped then).

    ``q_sea`` (m,) joint angles in SEA order (4 pairs, then the single-SEA joints);
    ``qd_pair`` (M,2,2) [mechanism, joint, (q̇, q̇*_a)]; ``rates`` (2,m) rows ℓ̇, ℓ̇* (the
    single-SEA columns are filled by the caller, the pairs' here); ``tau_sea`` joint torque
    setpoints; ``impedance`` ``(b_ℓ, η, actuator damping on?, peak force)``; ``fc`` and
    ``plant`` the state tuples of :meth:`ForceController.kernel_args` and
    :meth:`SeaPlant.state_args`.
    """
    M = jac.shape[0]
    npar = 2 * M
    parallel_kinematics(mech_coef, length0, q_sea[:npar].reshape(M, 2), ell[:npar].reshape(M, 2), jac)
    for k in range(npar, q_sea.shape[0]):
        ell[k] = r[k - npar] * q_sea[k]
    singular = inverse_statics_into(jac, tau_sea[:npar].reshape(M, 2), f_ref[:npar].reshape(M, 2))
    if singular >= 0:
        return singular
    for m in range(M):
        for i in range(2):
            for c in range(2):
                rates[c, 2 * m + i] = jac[m, i, 0] * qd_pair[m, 0, c] + jac[m, i, 1] * qd_pair[m, 1, c]
    for k in range(npar, q_sea.shape[0]):
        f_ref[k] = tau_sea[k] / r[k - npar]
    b_l, eta, actuator_damping, peak = impedance[0], impedance[1], impedance[2] != 0.0, impedance[3]
    x, ell_plant, current_applied, xd = plant[1], plant[3], plant[4], plant[2]
    k_s = plant[0][0]
    for k in range(f_ref.shape[0]):
        if actuator_damping:             # + b_ℓ (η ℓ̇* − ẋ), an actuator-space force
            f_ref[k] += b_l * (eta * rates[1, k] - xd[k])
        f_ref[k] = min(max(f_ref[k], -peak), peak)
        f_meas[k] = k_s * (x[k] - ell_plant[k]) + noise[k]
    force_loop_step(f_ref, f_meas, current_applied, fc[0], fc[1], fc[2], fc[3], fc[4], fc[5], fc[6], fc[7], fc[8])
    current = fc[8]
    for k in range(current.shape[0]):
        if sea_off[k]:
            current[k] = 0.0
    sea_plant_step(current, ell, rates[0], dt, plant[0], plant[1], plant[2], plant[3], plant[4], plant[5],
                   plant[6], plant[7])
    f = plant[7]
    # τ = J_ℓᵀ f for the true and the measured forces
    for m in range(M):
        for j in range(2):
            tau_true[2 * m + j] = jac[m, 0, j] * f[2 * m] + jac[m, 1, j] * f[2 * m + 1]
            tau_meas[2 * m + j] = jac[m, 0, j] * f_meas[2 * m] + jac[m, 1, j] * f_meas[2 * m + 1]
    for k in range(npar, q_sea.shape[0]):
        tau_true[k] = r[k - npar] * f[k]
        tau_meas[k] = r[k - npar] * f_meas[k]
    return -1


class DriveBank:
    """The robot's drives, stepped together.

    Args:
        params: the ``drives`` parameter dict (``params/drives.yaml``, section sim_bridge).
        joint_names: the actuated joints in stack order (contract: 30 names).
    """

    def __init__(self, params: dict[str, Any], joint_names: Sequence[str]) -> None:
        self.joint_names = tuple(joint_names)
        self.n = len(self.joint_names)
        self.dt = 1.0 / float(params["rate_hz"])
        self.ideal = params["model"] == "ideal"
        if params["model"] not in ("sea", "ideal"):
            raise DriveConfigError(f"drives.model must be 'sea' or 'ideal', got {params['model']!r}")
        index = {name: k for k, name in enumerate(self.joint_names)}
        self.tau_max = per_joint(params["torque_limits_Nm"], self.joint_names, "torque limit")
        self.b_safe = per_joint(params["safe_damping_Nmsprad"], self.joint_names, "safe damping")
        imp = params["impedance"]
        if imp["mode"] not in ("actuator_damping", "joint_damping"):
            raise DriveConfigError(f"impedance.mode must be actuator_damping or joint_damping, got {imp['mode']!r}")
        self.actuator_damping = imp["mode"] == "actuator_damping"
        self.k_q, self.b_q = float(imp["k_q_Nmprad"]), float(imp["b_q_Nmsprad"])
        self.b_l, self.eta = float(imp["b_l_Nspm"]), float(imp["eta"])

        # --- leg mechanisms: parallel pairs (2 SEAs) and Hoeken single-SEA joints ---
        mech = params["mechanisms"]
        axes, pts, base, pairs = [], [], [], []
        for side, mirror in (("l_", 1.0), ("r_", -1.0)):
            for j0, j1, key in PARALLEL_PAIRS:
                if side + j0 not in index or side + j1 not in index:
                    raise DriveConfigError(f"joint list lacks {side + j0}/{side + j1}")
                flip = np.array([1.0, mirror, 1.0])
                # params hold each (2,3) geometry row-major as 6 numbers (rcl has no nested lists)
                axes.append(np.asarray(mech[key]["axes"], dtype=float).reshape(2, 3))
                pts.append(np.asarray(mech[key]["moving_points_m"], dtype=float).reshape(2, 3) * flip)
                base.append(np.asarray(mech[key]["base_points_m"], dtype=float).reshape(2, 3) * flip)
                pairs.append((index[side + j0], index[side + j1]))
        self.parallel = ParallelMechanism(axes, pts, base)
        self.par_idx = np.array(pairs, dtype=int)                       # (4,2) joint indices
        lin, arms = [], []
        for side in ("l_", "r_"):
            for j in LINEAR_JOINTS:
                if side + j not in index:
                    raise DriveConfigError(f"joint list lacks {side + j}")
                lin.append(index[side + j])
                arms.append(float(mech[f"{j}_moment_arm_m"]))
        self.linear = LinearMechanism(arms)
        self.lin_idx = np.array(lin, dtype=int)
        self.sea_joints = np.concatenate([self.par_idx.ravel(), self.lin_idx])
        self.n_sea = len(self.sea_joints)
        self.n_par = self.par_idx.size
        rotary = np.ones(self.n, dtype=bool)
        rotary[self.sea_joints] = False
        self.rot_idx = np.flatnonzero(rotary)
        self.k_v = per_joint(params["velocity_gains_Nmsprad"],
                             [self.joint_names[k] for k in self.rot_idx], "velocity gain")

        # --- SEA plants and force loops (one object each for all 12 SEAs) ---
        self.spec = SeaSpec.from_params(params["sea"])
        self.plant = SeaPlant(self.spec, self.n_sea, seed=int(params.get("seed", 0)))
        fcp = params["force_control"]
        self.force_control = ForceController(
            ForceGains.from_params(fcp), NominalPlant.from_params(params["nominal_plant"]),
            self.spec.peak_current, self.dt, self.n_sea, dob=bool(fcp["dob"]["enabled"]))

        self.mode = np.full(self.n, DriveMode.ENABLED, dtype=np.int8)
        self.tau = np.zeros(self.n)            # torque applied to the joints (Nm)
        self.tau_measured = np.zeros(self.n)   # drive-side torque measurement (Nm)
        self.f_ref = np.zeros(self.n_sea)      # actuator force references f_a (N)
        self._alloc_work()
        self.reset(np.zeros(self.n))

    def _alloc_work(self) -> None:
        """Preallocate the per-step work arrays (SEA arrays in ``sea_joints`` order)."""
        n, m, M = self.n, self.n_sea, self.parallel.M
        self._mode_key = b""                   # bytes of ``mode`` the gains below belong to
        self._g_en = np.zeros(n)               # 1 where ENABLED, else 0
        self._g_damp = np.zeros(n)             # −b_safe where DAMPING/FAULT, else 0
        self._sea_off = np.zeros(m, dtype=bool)
        self._any_off = False
        self._rot_fb = np.zeros(len(self.rot_idx))   # K_v where ENABLED, else 0
        self._tau_eff, self._qd_eff, self._tmp = np.zeros(n), np.zeros(n), np.zeros(n)
        self._tau_sea = np.zeros(m)            # clipped joint torque setpoints of the SEA joints
        self._q_sea0, self._q_sea, self._qd_sea = np.zeros(m), np.zeros(m), np.zeros(m)
        self._ell, self._f_meas, self._no_noise = np.zeros(m), np.zeros(m), np.zeros(m)
        self._jac = np.zeros((M, 2, 2))
        self._rates = np.zeros((2, m))         # rows ℓ̇ = J_ℓ q̇, ℓ̇* = J_ℓ q̇*_a
        self._qd_pair = np.zeros((M, 2, 2))    # [mechanism, joint, (q̇, q̇*_a)]
        self._torques = np.zeros((2, m))       # rows τ, τ_meas of the SEA joints
        self._tau_acc = np.zeros(n)
        self._joint_law = np.array([self.k_q, self.b_q, self.eta, float(not self.actuator_damping)])
        self._impedance = np.array([self.b_l, self.eta, float(self.actuator_damping), self.spec.peak_force])
        self._fc_args = self.force_control.kernel_args()
        self._plant_args = self.plant.state_args()

    # ------------------------------------------------------------------ state
    def reset(self, q: NDArray, tau: NDArray | None = None) -> None:
        """Put the SEAs at rest for joint angles ``q`` holding joint torques ``tau`` (Nm)."""
        q = self._check("q", q)
        ell, jac_par = self._kinematics(q)
        f = np.zeros(self.n_sea)
        if tau is not None:
            tau = self._check("tau", tau)
            f[: self.n_par] = inverse_statics(jac_par, tau[self.par_idx]).ravel()
            f[self.n_par:] = tau[self.lin_idx] / self.linear.r
        self.plant.reset(ell, f)
        self.force_control.reset(force=f)
        self.tau[:] = 0.0 if tau is None else tau
        self.tau_measured[:] = self.tau

    def set_mode(self, joints: Sequence[int] | NDArray | slice, mode: DriveMode) -> None:
        """Set the mode of some joint axes (indices into ``joint_names``)."""
        self.mode[joints] = DriveMode(mode)

    def set_dob(self, enabled: bool) -> None:
        """Switch the DOB path of every SEA force loop on or off."""
        self.force_control.dob_enabled[:] = enabled

    # ------------------------------------------------------------------ stepping
    def _check(self, name: str, x: NDArray) -> NDArray:
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise DriveInputError(f"{name}: expected shape ({self.n},), got {x.shape}")
        if not is_finite(x):
            raise DriveInputError(f"{name}: {why_not_finite(name, x, self.joint_names)}")
        return x

    def _kinematics(self, q: NDArray) -> tuple[NDArray, NDArray]:
        ell_par, jac_par = self.parallel.kinematics(q[self.par_idx])
        ell_lin, _ = self.linear.kinematics(q[self.lin_idx])
        return np.concatenate([ell_par.ravel(), ell_lin]), jac_par

    def _update_mode_gains(self) -> None:
        """Recompute the mode-dependent gains when ``mode`` changed since the last step."""
        key = self.mode.tobytes()
        if key == self._mode_key:
            return
        self._mode_key = key
        enabled = self.mode == DriveMode.ENABLED
        self._g_en[:] = enabled
        self._g_damp[:] = np.where(self.mode >= DriveMode.DAMPING, -self.b_safe, 0.0)
        self._sea_off[:] = self.mode[self.sea_joints] == DriveMode.DISABLED
        self._any_off = bool(self._sea_off.any())
        self._rot_fb[:] = np.where(enabled[self.rot_idx], self.k_v, 0.0)

    def step(self, q: NDArray, qd: NDArray, tau_cmd: NDArray, qd_cmd: NDArray,
             q_cmd: NDArray, dt: float) -> NDArray:
        """Advance the drives by ``dt`` (a whole number of 2 kHz drive periods).

        Args:
            q, qd: joint angles (rad) and velocities (rad/s) from the simulator (n,).
            tau_cmd: torque setpoints τ*_a (Nm); qd_cmd: velocity setpoints q̇*_a (rad/s);
                q_cmd: position setpoints q*_a (rad) — all (n,).
            dt: step (s); the joint state is extrapolated with ``qd`` inside it.

        Returns:
            Joint torques applied by the actuators, averaged over the step (n,) (Nm)
            (:attr:`tau`, updated in place).

        Raises:
            DriveInputError: non-finite or mis-shaped input, or ``dt`` is not a multiple
                of the drive period.
        """
        q, qd = self._check("q", q), self._check("qd", qd)
        tau_cmd, qd_cmd = self._check("tau_cmd", tau_cmd), self._check("qd_cmd", qd_cmd)
        q_cmd = self._check("q_cmd", q_cmd)
        ticks = int(round(dt / self.dt))
        if ticks < 1 or abs(ticks * self.dt - dt) > 1e-9:
            raise DriveInputError(f"dt={dt} s is not a multiple of the drive period {self.dt} s")
        self._update_mode_gains()
        # effective setpoints: ENABLED → command; DAMPING/FAULT → −b_safe q̇, q̇* = 0; DISABLED → 0
        tau_eff, qd_eff, tmp = self._tau_eff, self._qd_eff, self._tmp
        np.multiply(self._g_en, tau_cmd, out=tau_eff)
        np.multiply(self._g_damp, qd, out=tmp)
        tau_eff += tmp
        np.multiply(self._g_en, qd_cmd, out=qd_eff)
        if self.ideal:
            np.minimum(tau_eff, self.tau_max, out=self.tau)
            np.maximum(self.tau, -self.tau_max, out=self.tau)
            self.tau_measured[:] = self.tau
            return self.tau
        self._step_setpoints(q, qd, q_cmd)
        if ticks == 1:
            self._tick(self.tau)
            return self.tau
        self._tau_acc[:] = 0.0
        for k in range(ticks):
            if k:
                np.multiply(self._qd_sea, k * self.dt, out=self._q_sea)
                self._q_sea += self._q_sea0
            self._tick(self.tau)
            self._tau_acc += self.tau
        np.divide(self._tau_acc, ticks, out=self.tau)
        return self.tau

    def _step_setpoints(self, q: NDArray, qd: NDArray, q_cmd: NDArray) -> None:
        """What stays constant over the drive periods of one step (:func:`_setpoints`)."""
        _setpoints(q, qd, q_cmd, self._tau_eff, self._qd_eff, self._g_en, self._joint_law, self.sea_joints,
                   self.par_idx, self.lin_idx, self.tau_max, self.rot_idx, self._rot_fb, self.linear.r,
                   self._tau_sea, self._q_sea0, self._q_sea, self._qd_sea, self._qd_pair, self._rates,
                   self.tau, self.tau_measured)

    def _tick(self, tau_out: NDArray) -> None:
        """One drive period of the SEA joints at ``_q_sea``: Eq. (27) impedance, inverse
        statics, force loops, SEA plants (the compiled :func:`_sea_tick`); joint torques into
        ``tau_out`` and :attr:`tau_measured` (the rotary joints were set by :meth:`_step_setpoints`)."""
        noise = self.plant.sensor_noise() if self.spec.force_noise > 0.0 else self._no_noise
        singular = _sea_tick(self._q_sea, self._qd_pair, self._rates, self._tau_sea, self.linear.r,
                             self.parallel.coefficients, self.parallel.length0, self._jac, self._ell,
                             self._impedance, noise, self._sea_off, self.f_ref, self._f_meas,
                             self._fc_args, self._plant_args, self.dt, self._torques[0], self._torques[1])
        if singular >= 0:
            raise MechanismError(f"singular mechanism Jacobian (mechanism {singular}, "
                                 f"det = {np.linalg.det(self._jac[singular])})")
        if self._any_off:
            self.force_control.reset(self._sea_off, self._f_meas)
        tau_out[self.sea_joints] = self._torques[0]
        self.tau_measured[self.sea_joints] = self._torques[1]
