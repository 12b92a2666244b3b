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
from thor_wbc.drives.mechanisms import LinearMechanism, ParallelMechanism, inverse_statics
from thor_wbc.drives.sea import SeaPlant, SeaSpec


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
        self._jac = np.zeros((len(pairs), 2, 2))
        self._tau_acc = np.zeros(self.n)
        self.reset(np.zeros(self.n))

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
        if not np.all(np.isfinite(x)):
            bad = [self.joint_names[k] for k in np.flatnonzero(~np.isfinite(x))]
            raise DriveInputError(f"{name}: non-finite values for {bad}")
        return x

    def _kinematics(self, q: NDArray) -> tuple[NDArray, NDArray]:
        ell_par, jac_par = self.parallel.kinematics(q[self.par_idx])
        ell_lin, _ = self.linear.kinematics(q[self.lin_idx])
        return np.concatenate([ell_par.ravel(), ell_lin]), jac_par

    def step(self, q: NDArray, qd: NDArray, tau_cmd: NDArray, qd_cmd: NDArray,
             q_cmd: NDArray, dt: float) -> NDArray:
        """Advance the drives by ``dt`` (a whole number of 2 kHz drive periods).

        Args:
            q, qd: joint angles (rad) and velocities (rad/s) from the simulator (n,).
            tau_cmd: torque setpoints τ*_a (Nm); qd_cmd: velocity setpoints q̇*_a (rad/s);
                q_cmd: position setpoints q*_a (rad) — all (n,).
            dt: step (s); the joint state is extrapolated with ``qd`` inside it.

        Returns:
            Joint torques applied by the actuators, averaged over the step (n,) (Nm).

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
        enabled = self.mode == DriveMode.ENABLED
        damping = self.mode >= DriveMode.DAMPING
        tau_eff = np.where(enabled, tau_cmd, np.where(damping, -self.b_safe * qd, 0.0))
        qd_eff = np.where(enabled, qd_cmd, 0.0)
        kq_err = np.where(enabled, self.k_q * (q_cmd - q), 0.0)
        if self.ideal:
            np.clip(tau_eff, -self.tau_max, self.tau_max, out=self.tau)
            self.tau_measured[:] = self.tau
            return self.tau
        self._tau_acc[:] = 0.0
        for k in range(ticks):
            self._tick(q + qd * (k * self.dt), qd, tau_eff, qd_eff, kq_err)
            self._tau_acc += self.tau
        self.tau[:] = self._tau_acc / ticks
        return self.tau

    def _tick(self, q: NDArray, qd: NDArray, tau_eff: NDArray, qd_eff: NDArray,
              kq_err: NDArray) -> None:
        """One drive period: impedance law, force loops, SEA plants, rotary drives."""
        ell, jac = self._kinematics(q)
        r = self.linear.r
        qd_par = qd[self.par_idx]
        ell_dot = np.concatenate([np.einsum("mij,mj->mi", jac, qd_par).ravel(), r * qd[self.lin_idx]])
        tau_j = tau_eff + kq_err
        if not self.actuator_damping:
            tau_j = tau_j + self.b_q * (self.eta * qd_eff - qd)
        np.clip(tau_j, -self.tau_max, self.tau_max, out=tau_j)
        f_ref = self.f_ref
        f_ref[: self.n_par] = inverse_statics(jac, tau_j[self.par_idx]).ravel()
        f_ref[self.n_par:] = tau_j[self.lin_idx] / r
        if self.actuator_damping:
            ell_dot_star = np.concatenate([np.einsum("mij,mj->mi", jac, qd_eff[self.par_idx]).ravel(),
                                           r * qd_eff[self.lin_idx]])
            f_ref += self.b_l * (self.eta * ell_dot_star - self.plant.xd)
        np.clip(f_ref, -self.spec.peak_force, self.spec.peak_force, out=f_ref)
        f_meas = self.plant.measured_force()
        off = self.mode[self.sea_joints] == DriveMode.DISABLED
        current = self.force_control.step(f_ref, f_meas, self.plant.current)
        if off.any():
            current[off] = 0.0
            self.force_control.reset(off, f_meas)
        f = self.plant.step(current, ell, ell_dot, self.dt)
        self._joint_torque(jac, f, self.tau)
        self._joint_torque(jac, f_meas, self.tau_measured)
        rot = self.rot_idx
        mode = self.mode[rot]
        fb = np.where(mode == DriveMode.ENABLED, self.k_v * (qd_eff[rot] - qd[rot]), 0.0)
        t = np.clip(tau_eff[rot] + fb, -self.tau_max[rot], self.tau_max[rot])
        self.tau[rot] = t
        self.tau_measured[rot] = t

    def _joint_torque(self, jac: NDArray, f: NDArray, out: NDArray) -> None:
        """``τ = J_ℓᵀ f`` for the SEA joints, written into ``out``."""
        fp = f[: self.n_par].reshape(-1, 2)
        out[self.par_idx] = np.einsum("mij,mi->mj", jac, fp)
        out[self.lin_idx] = self.linear.r * f[self.n_par:]
