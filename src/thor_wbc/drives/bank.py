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
"""
from __future__ import annotations

import enum
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from thor_wbc.drives.force_control import ForceController, ForceGains, NominalPlant
from thor_wbc.drives.mechanisms import LinearMechanism, MechanismError, ParallelMechanism, inverse_statics
from thor_wbc.drives.sea import SeaPlant, SeaSpec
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
        self._tau_eff, self._qd_eff, self._tmp, self._kq_err = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
        self._tau_sea = np.zeros(m)            # clipped joint torque setpoints of the SEA joints
        self._q_sea0, self._q_sea, self._qd_sea = np.zeros(m), np.zeros(m), np.zeros(m)
        self._ell, self._f_meas, self._f_tmp = np.zeros(m), np.zeros(m), np.zeros(m)
        self._jac = np.zeros((M, 2, 2))
        self._det = np.zeros(M)
        self._det_abs = np.zeros(M)
        # rates: row 0 ℓ̇ = J_ℓ q̇, row 1 ℓ̇* = J_ℓ q̇*_a; (M,2,2) views [mechanism, SEA, row]
        self._rates = np.zeros((2, m))
        self._rates_par = self._rates[:, : self.n_par].reshape(2, M, 2).transpose(1, 2, 0)
        self._qd_pair = np.zeros((M, 2, 2))    # [mechanism, joint, (q̇, q̇*_a)]
        # rows (f, f_meas) and (τ, τ_meas) per SEA; (M,2,2) views [mechanism, SEA/joint, row]
        self._forces = np.zeros((2, m))
        self._forces_par = self._forces[:, : self.n_par].reshape(2, M, 2).transpose(1, 2, 0)
        self._torques = np.zeros((2, m))
        self._torques_par = self._torques[:, : self.n_par].reshape(2, M, 2).transpose(1, 2, 0)
        self._tau_acc = np.zeros(n)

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
        """What stays constant over the drive periods of one step: the SEA joints' torque
        setpoints (Eq. (27)/(26) before the inverse statics), the joint and setpoint
        rates of the SEA joints, and the rotary drives' velocity loops."""
        sea, tau_eff, qd_eff, tmp = self.sea_joints, self._tau_eff, self._qd_eff, self._tmp
        tau_j = tmp
        tau_j[:] = tau_eff
        if self.k_q != 0.0:
            kq_err = np.subtract(q_cmd, q, out=self._kq_err)
            kq_err *= self.k_q
            kq_err *= self._g_en
            tau_j += kq_err
        if not self.actuator_damping:
            tau_j += self.b_q * (self.eta * qd_eff - qd)
        np.take(tau_j, sea, out=self._tau_sea)
        ts = self._tau_sea
        np.minimum(ts, self.tau_max[sea], out=ts)
        np.maximum(ts, -self.tau_max[sea], out=ts)
        np.take(q, sea, out=self._q_sea0)
        self._q_sea[:] = self._q_sea0
        np.take(qd, sea, out=self._qd_sea)
        npar, M = self.n_par, self.parallel.M
        self._qd_pair[:, :, 0] = self._qd_sea[:npar].reshape(M, 2)
        self._qd_pair[:, :, 1] = qd_eff[self.par_idx]
        r = self.linear.r
        np.multiply(r, self._qd_sea[npar:], out=self._rates[0, npar:])
        np.multiply(r, qd_eff[self.lin_idx], out=self._rates[1, npar:])
        # rotary drives: τ = sat(τ*_a + K_v (q̇*_a − q̇)), K_v = 0 unless ENABLED
        rot = self.rot_idx
        t = (qd_eff[rot] - qd[rot]) * self._rot_fb
        t += tau_eff[rot]
        np.minimum(t, self.tau_max[rot], out=t)
        np.maximum(t, -self.tau_max[rot], out=t)
        self.tau[rot] = t
        self.tau_measured[rot] = t

    def _tick(self, tau_out: NDArray) -> None:
        """One drive period of the SEA joints at ``_q_sea``: Eq. (27) impedance, inverse
        statics, force loops, SEA plants; joint torques into ``tau_out`` and
        :attr:`tau_measured` (the rotary joints were set by :meth:`_step_setpoints`)."""
        npar, M = self.n_par, self.parallel.M
        ell, jac, rates, f_ref = self._ell, self._jac, self._rates, self.f_ref
        r = self.linear.r
        self.parallel.kinematics_into(self._q_sea[:npar].reshape(M, 2), ell[:npar].reshape(M, 2), jac)
        np.multiply(r, self._q_sea[npar:], out=ell[npar:])
        np.matmul(jac, self._qd_pair, out=self._rates_par)              # ℓ̇, ℓ̇* of the pairs
        # f_a = J_ℓ^{-T} τ (explicit 2×2 inverse), f_a = τ / r on the single-SEA joints
        det, ts = self._det, self._tau_sea
        j00, j01, j10, j11 = jac[:, 0, 0], jac[:, 0, 1], jac[:, 1, 0], jac[:, 1, 1]
        np.multiply(j00, j11, out=det)
        det -= j01 * j10
        if np.abs(det, out=self._det_abs).min() < 1e-8:
            raise MechanismError(f"singular mechanism Jacobian (det = {det})")
        t0, t1 = ts[0:npar:2], ts[1:npar:2]
        f0, f1 = f_ref[0:npar:2], f_ref[1:npar:2]
        np.multiply(j11, t0, out=f0)
        f0 -= j10 * t1
        f0 /= det
        np.multiply(j00, t1, out=f1)
        f1 -= j01 * t0
        f1 /= det
        np.divide(ts[npar:], r, out=f_ref[npar:])
        x_dot, tmp = self.plant.xd, self._f_tmp
        if self.actuator_damping:            # + b_ℓ (η ℓ̇* − ẋ), an actuator-space force
            np.multiply(rates[1], self.eta, out=tmp)
            tmp -= x_dot
            tmp *= self.b_l
            f_ref += tmp
        pk = self.spec.peak_force
        np.minimum(f_ref, pk, out=f_ref)
        np.maximum(f_ref, -pk, out=f_ref)
        f_meas = self.plant.measured_force(out=self._f_meas)
        current = self.force_control.step(f_ref, f_meas, self.plant.current)
        if self._any_off:
            current[self._sea_off] = 0.0
            self.force_control.reset(self._sea_off, f_meas)
        f = self.plant.step(current, ell, rates[0], self.dt)
        # τ = J_ℓᵀ f for the true and the measured forces
        fr, tq = self._forces, self._torques
        fr[0] = f
        fr[1] = f_meas
        np.matmul(jac.transpose(0, 2, 1), self._forces_par, out=self._torques_par)
        np.multiply(r, fr[:, npar:], out=tq[:, npar:])
        tau_out[self.sea_joints] = tq[0]
        self.tau_measured[self.sea_joints] = tq[1]
