"""Bench ``drive``: SEA identification, hip-pitch torque tracking on a swinging fixed-base
leg with and without the DOB (paper Fig. 6), and the closed-loop force bandwidth at 200 N.

1. System identification (Sec. 5.1.2): fixed-end fixture, noise current, H1 estimate,
   Eq. (25) fit — compared with ``drives.nominal_plant`` in ``params/drives.yaml``.
2. Swing (Sec. 5.1.3, Fig. 6): the THOR left leg with the pelvis fixed (pinocchio
   ``buildReducedModel`` locking every other joint; a 3-link leg if the model is missing)
   follows minimum-jerk hip/knee/ankle-pitch swing trajectories. The torque command is the
   fixed-base RNEA torque plus a light PD, sent to the :class:`DriveBank` (SEAs, Eq. (26)
   with zero gains, i.e. pure torque control); the leg is integrated with ABA under the
   SEA torques, so the actuators' load side moves with the joints.
3. Force bandwidth: fixed-end SEA, 200 N sine sweep, −3 dB frequency (paper ≈ 30 Hz).
"""
from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from benchmarks import BenchResult
from thor_wbc.drives import sysid
from thor_wbc.drives.bank import DriveBank
from thor_wbc.drives.force_control import ForceController, ForceGains, NominalPlant
from thor_wbc.drives.sea import SeaPlant, SeaSpec
from thor_wbc.params import PARAMS_DIR, load_params

DESCRIPTION = "SEA sysid, hip-pitch torque tracking with/without DOB (Fig. 6), force bandwidth at 200 N"
LEG = ("l_hip_pitch", "l_knee_pitch", "l_ankle_pitch")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cycles", type=int, default=2, help="swing cycles to simulate")
    parser.add_argument("--segment", type=float, default=0.5, help="min-jerk segment duration (s)")
    parser.add_argument("--kp", type=float, default=100.0, help="swing PD stiffness (Nm/rad)")
    parser.add_argument("--kd", type=float, default=10.0, help="swing PD damping (Nm s/rad)")
    parser.add_argument("--amplitude", type=float, default=200.0, help="bandwidth test amplitude (N)")


def _leg_model() -> tuple[Any, str]:
    import pinocchio as pin
    try:
        from thor_wbc.robot import MODEL_PATH
        full = pin.buildModelFromMJCF(str(MODEL_PATH))
        lock = [j for j in range(1, full.njoints) if full.names[j] not in LEG]
        return pin.buildReducedModel(full, lock, pin.neutral(full)), f"THOR model {MODEL_PATH.name} (left leg, pelvis fixed)"
    except (ImportError, OSError, ValueError):
        model = pin.Model()
        parent, placement = 0, pin.SE3.Identity()
        for name, length, mass in zip(LEG, (0.42, 0.42, 0.08), (6.0, 3.0, 1.2)):
            parent = model.addJoint(parent, pin.JointModelRY(), placement, name)
            inertia = pin.Inertia.FromCylinder(mass, 0.04, length)
            inertia.lever = np.array([0.0, 0.0, -length / 2])
            model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
            placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, -length]))
        return model, "simple 3-link leg (THOR model not available)"


def _min_jerk(waypoints: np.ndarray, seg: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Piecewise minimum-jerk trajectory through cyclic waypoints (K, n) -> q, qd, qdd (T, n)."""
    k = len(waypoints)
    idx = (t // seg).astype(int) % k
    s = (t % seg) / seg
    a, b = waypoints[idx], waypoints[(idx + 1) % k]
    d = b - a
    p = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    v = ((30 * s**2 - 60 * s**3 + 30 * s**4) / seg)[:, None]
    acc = ((60 * s - 180 * s**2 + 120 * s**3) / seg**2)[:, None]
    return a + d * p, d * v, d * acc


def _swing(params: dict[str, Any], dob: bool, args: argparse.Namespace) -> dict[str, Any]:
    import pinocchio as pin
    from thor_wbc.robot import JOINT_NAMES
    model, source = _leg_model()
    data = model.createData()
    drives = dict(params, impedance=dict(params["impedance"], mode="joint_damping", k_q_Nmprad=0.0, b_q_Nmsprad=0.0))
    bank = DriveBank(drives, JOINT_NAMES)
    bank.set_dob(dob)
    dt = bank.dt
    cols = [JOINT_NAMES.index(n) for n in LEG]
    wp = np.array([[0.0, 0.1, 0.0], [-0.6, 1.2, 0.2], [-0.35, 0.3, -0.1]])
    t = np.arange(0.0, args.cycles * len(wp) * args.segment, dt)
    qd_ref, vd_ref, ad_ref = _min_jerk(wp, args.segment, t)
    q, v = qd_ref[0].copy(), vd_ref[0].copy()
    Q, V = np.zeros(bank.n), np.zeros(bank.n)
    Q[cols] = q
    tau0 = pin.rnea(model, data, q, v, ad_ref[0])
    T0 = np.zeros(bank.n)
    T0[cols] = tau0
    bank.reset(Q, T0)
    zero = np.zeros(bank.n)
    tau_cmd_log, tau_act_log, q_log = np.empty(len(t)), np.empty(len(t)), np.empty(len(t))
    Tc = np.zeros(bank.n)
    for k in range(len(t)):
        tau_ff = pin.rnea(model, data, qd_ref[k], vd_ref[k], ad_ref[k])
        tau_c = tau_ff + args.kp * (qd_ref[k] - q) + args.kd * (vd_ref[k] - v)
        Q[cols], V[cols], Tc[cols] = q, v, tau_c
        tau = bank.step(Q, V, Tc, zero, Q, dt)
        tau_cmd_log[k], tau_act_log[k], q_log[k] = tau_c[0], tau[cols[0]], q[0] - qd_ref[k, 0]
        a = pin.aba(model, data, q, v, tau[cols])
        v = v + dt * a
        q = q + dt * v
    err = tau_act_log - tau_cmd_log
    skip = int(0.2 / dt)
    return {"source": source, "rms": float(np.sqrt(np.mean(err[skip:] ** 2))),
            "max": float(np.max(np.abs(err[skip:]))), "peak_torque": float(np.max(np.abs(tau_cmd_log))),
            "q_err_max": float(np.max(np.abs(q_log[skip:]))), "duration": float(t[-1])}


def _sine_gain(params: dict[str, Any], f_hz: float, amp: float, dob: bool) -> float:
    spec = SeaSpec.from_params(params["sea"])
    dt = 1.0 / float(params["rate_hz"])
    plant = SeaPlant(spec, 1, seed=3)
    plant.reset(0.0)
    fc = ForceController(ForceGains.from_params(params["force_control"]),
                         NominalPlant.from_params(params["nominal_plant"]), spec.peak_current, dt, 1, dob)
    n_per = max(int(round(1.0 / (f_hz * dt))), 1)
    cycles = max(4, int(np.ceil(0.6 * f_hz)))
    t = np.arange(2 * cycles * n_per) * dt
    ref = amp * np.sin(2 * np.pi * f_hz * t)
    y = np.empty(len(t))
    z, r = np.zeros(1), np.empty(1)
    for k in range(len(t)):
        r[0] = ref[k]
        plant.step(fc.step(r, plant.measured_force(), plant.current), z, z, dt)
        y[k] = plant.force[0]
    half = len(t) // 2
    e = np.exp(-2j * np.pi * f_hz * t[half:])
    return float(abs(np.sum(y[half:] * e)) / abs(np.sum(ref[half:] * e)))


def _bandwidth(params: dict[str, Any], amp: float, dob: bool) -> tuple[float, list[tuple[float, float]]]:
    freqs = [2.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 50.0, 60.0, 80.0, 100.0]
    curve = []
    for f in freqs:
        g_db = 20 * np.log10(_sine_gain(params, f, amp, dob))
        curve.append((f, g_db))
        if g_db < -3.0:
            (f0, g0), (f1, g1) = curve[-2], curve[-1]
            return f0 + (f1 - f0) * (-3.0 - g0) / (g1 - g0), curve
    return float("nan"), curve


def run(args: argparse.Namespace) -> BenchResult:
    params = load_params("sim_bridge", PARAMS_DIR / "drives.yaml")["drives"]
    spec = SeaSpec.from_params(params["sea"])
    sp = params["sysid"]
    t0 = time.perf_counter()
    fit, _ = sysid.identify(spec, 1.0 / params["rate_hz"], sp["duration_s"], sp["rms_current_A"],
                            sp["bias_current_A"], tuple(sp["band_hz"]), seed=sp["seed"])
    stored = NominalPlant.from_params(params["nominal_plant"])
    swing = {dob: _swing(params, dob, args) for dob in (False, True)}
    bw = {dob: _bandwidth(params, args.amplitude, dob) for dob in (False, True)}
    elapsed = time.perf_counter() - t0
    rows = [
        ["sysid: DC gain γ (N/A)", fit.dc_gain, stored.dc_gain, spec.gamma],
        ["sysid: m_L (kg)", fit.mass, stored.mass, spec.sprung_mass],
        ["sysid: b_L (N s/m)", fit.damping, stored.damping, spec.transmission_damping],
        ["sysid: f_n (Hz)", fit.natural_frequency_hz, stored.natural_frequency_hz,
         float(np.sqrt(spec.spring_stiffness / spec.sprung_mass) / (2 * np.pi))],
        ["swing hip torque RMS err (Nm)", swing[False]["rms"], swing[True]["rms"], ""],
        ["swing hip torque max err (Nm)", swing[False]["max"], swing[True]["max"], ""],
        ["swing hip angle max err (rad)", swing[False]["q_err_max"], swing[True]["q_err_max"], ""],
        [f"force bandwidth @ {args.amplitude:g} N (Hz)", bw[False][0], bw[True][0], "paper ≈ 30"],
    ]
    ratio = swing[True]["rms"] / swing[False]["rms"]
    goals = {
        "sysid_matches_params": (abs(fit.dc_gain / stored.dc_gain - 1) < 0.05 and abs(fit.mass / stored.mass - 1) < 0.1,
                                 f"fit γ={fit.dc_gain:.1f} N/A, m_L={fit.mass:.1f} kg vs stored "
                                 f"{stored.dc_gain:.1f}, {stored.mass:.1f}"),
        "dob_reduces_torque_error": (ratio < 0.6, f"RMS with DOB / without = {ratio:.2f} (goal < 0.6)"),
        "force_bandwidth_30hz": (bw[True][0] >= 30.0, f"-3 dB at {bw[True][0]:.1f} Hz with DOB (goal ≥ 30 Hz)"),
    }
    return BenchResult(
        title=f"SEA drive bench — {swing[True]['source']}, peak hip torque {swing[True]['peak_torque']:.0f} Nm, "
              f"{swing[True]['duration']:.1f} s swing ({elapsed:.1f} s wall)",
        columns=["quantity", "identified / no DOB", "stored / with DOB", "true plant / ref"],
        rows=rows,
        figures={"sysid": {"dc_gain": fit.dc_gain, "mass": fit.mass, "damping": fit.damping},
                 "swing_rms_no_dob": swing[False]["rms"], "swing_rms_dob": swing[True]["rms"],
                 "swing_max_no_dob": swing[False]["max"], "swing_max_dob": swing[True]["max"],
                 "bandwidth_hz_no_dob": bw[False][0], "bandwidth_hz_dob": bw[True][0],
                 "bandwidth_curve_dob": bw[True][1], "model": swing[True]["source"]},
        goals=goals,
    )
