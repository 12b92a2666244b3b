"""``scripts/bench.py wbc``: per-tick cost and accuracy of the whole-body QP (Sec. 3).

Along a moving trajectory (arms, waist and neck swinging sinusoidally; sinusoidal
momentum-rate, arm and pelvis targets) of the THOR model, each tick runs
``RobotDynamics.update`` + QP assembly + OSQP update/solve + accuracy check (timed with
``time.perf_counter_ns``), with 8 contacts (double support) and with 4 (single support).
The exact DAQP solve of the same tick runs on its own dynamics object, timed separately,
to give the force and torque errors. TSID (``tsid==1.7.1``) runs as a peer in its own venv
(``scripts/setup_tsid_venv.sh``) through ``scripts/benchmarks/_tsid_peer.py``.
"""
from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks import BenchResult
from thor_wbc.params import REPO_ROOT, load_params

DESCRIPTION = "whole-body QP tick time (dynamics + OSQP) and accuracy vs DAQP, TSID peer"
TSID_PYTHON = REPO_ROOT / ".venv-tsid" / "bin" / "python"
TSID_PEER = Path(__file__).with_name("_tsid_peer.py")
GOAL_MEDIAN_US, GOAL_FORCE_N, GOAL_TORQUE_NM = 500.0, 1.0, 0.5
SWING_FOOT = "r_sole_center"


@dataclass
class TickInput:
    """State and task targets of one tick of :func:`moving_trajectory`."""

    q: np.ndarray
    v: np.ndarray
    momentum_rate: np.ndarray   # ḣ_d (6,), N and Nm
    arms: np.ndarray            # q̈_d of the arm joints, rad/s²
    pelvis: np.ndarray          # [r̈; ω̇]_d of the pelvis (6,)


def left_stance_posture(dyn) -> np.ndarray:
    """``q_nominal`` with the left foot moved (hip roll / ankle roll) under the CoM, right knee bent.

    The left sole stays flat; used for single support on the left foot (4 contacts).
    """
    names = list(dyn.joint_names)
    q = np.array(dyn.q_nominal, dtype=float)
    for joint, angle in (("r_hip_pitch", -0.3), ("r_knee_pitch", 0.6), ("r_ankle_pitch", -0.3)):
        q[7 + names.index(joint)] += angle
    hip, ankle = 7 + names.index("l_hip_roll"), 7 + names.index("l_ankle_roll")
    v = np.zeros(dyn.nv)
    for _ in range(4):  # Newton-like steps on the lateral offset sole - CoM (leg length ~0.85 m)
        dyn.update(q, v)
        offset = dyn.position("l_sole_center")[1] - dyn.com[1]
        q[hip] -= offset / 0.85
        q[ankle] += offset / 0.85
    return q


def moving_trajectory(dyn, ticks: int, dt: float = 0.002, amplitude: float = 0.4,
                      frequency: float = 0.5, q_base: np.ndarray | None = None) -> Iterator[TickInput]:
    """Sinusoidal upper-body motion about ``q_base`` (default ``dyn.q_nominal``; feet and pelvis stay put).

    Arm, waist and neck joints follow ``q_nom + a sin(2π f t)`` (``v`` consistent); the arm
    acceleration targets are its second derivative, the momentum-rate target and the
    pelvis angular-acceleration target are sinusoids of a few N / Nm / rad/s².
    """
    names = dyn.joint_names
    upper = np.array([i for i, n in enumerate(names) if any(k in n for k in
                      ("shoulder", "elbow", "wrist", "waist", "neck"))])
    arms = np.array([i for i, n in enumerate(names) if any(k in n for k in ("shoulder", "elbow", "wrist"))])
    w = 2.0 * np.pi * frequency
    phase = np.linspace(0.0, np.pi, upper.size)
    arm_phase = phase[np.searchsorted(upper, arms)]
    q0 = np.array(dyn.q_nominal if q_base is None else q_base, dtype=float)
    for k in range(ticks):
        t = k * dt
        q = q0.copy()
        v = np.zeros(dyn.nv)
        q[7 + upper] += amplitude * np.sin(w * t + phase)
        v[6 + upper] = amplitude * w * np.cos(w * t + phase)
        yield TickInput(
            q=q, v=v,
            momentum_rate=np.array([20 * np.sin(3 * t), 10 * np.cos(2 * t), 5 * np.sin(t),
                                    2 * np.sin(4 * t), 3 * np.cos(3 * t), 1.0]),
            arms=-amplitude * w * w * np.sin(w * t + arm_phase),
            pelvis=np.array([0, 0, 0, 0.5 * np.sin(2 * t), 0.5 * np.cos(2 * t), 0.2 * np.sin(t)]),
        )


def apply_targets(qp, tick: TickInput) -> None:
    """Set the targets of the default tasks (:func:`thor_wbc.wbc.defaults.default_tasks`)."""
    qp.task("momentum_rate").set_target(tick.momentum_rate)
    qp.task("arms").set_target(tick.arms)
    qp.task("pelvis").set_target(tick.pelvis)


def _stats(values_ns: np.ndarray) -> tuple[float, float, float]:
    us = values_ns / 1e3
    return float(us.min()), float(np.median(us)), float(np.percentile(us, 99))


def run_case(n_contacts: int, ticks: int, warmup: int) -> dict:
    """Time ``ticks`` OSQP ticks along the moving trajectory and compare each with DAQP's exact solve."""
    from thor_wbc.dynamics.model import RobotDynamics
    from thor_wbc.robot import CONTACT_SITES
    from thor_wbc.wbc.defaults import build_qp

    dyn, dyn_exact = RobotDynamics.from_mjcf(), RobotDynamics.from_mjcf()
    contacts = CONTACT_SITES["left"] + CONTACT_SITES["right"] if n_contacts == 8 else CONTACT_SITES["left"]
    swing = () if n_contacts == 8 else (SWING_FOOT,)  # paper: swing-foot task in single support
    qp = build_qp(dyn, backend="osqp", swing_feet=swing)
    exact = build_qp(dyn_exact, backend="daqp", swing_feet=swing)
    qp.set_contacts(contacts)
    exact.set_contacts(contacts)
    q_base = None if n_contacts == 8 else left_stance_posture(dyn)
    tick_ns = np.zeros(ticks, dtype=np.int64)
    parts = np.zeros((ticks, 4), dtype=np.int64)
    exact_ns = np.zeros(ticks, dtype=np.int64)
    iters = np.zeros(ticks, dtype=np.int64)
    f_err, t_err = np.zeros(ticks), np.zeros(ticks)
    fallbacks = 0
    for k, tick in enumerate(moving_trajectory(dyn, ticks + warmup, q_base=q_base)):
        apply_targets(qp, tick)
        apply_targets(exact, tick)
        t0 = time.perf_counter_ns()
        res = qp.solve(tick.q, tick.v)
        t1 = time.perf_counter_ns()
        ref = exact.solve(tick.q, tick.v)
        if k < warmup:
            continue
        i = k - warmup
        tick_ns[i] = t1 - t0
        tm = res.timing
        parts[i] = (tm.dynamics_ns, tm.assembly_ns, tm.solve_ns, tm.check_ns)
        exact_ns[i] = ref.timing.solve_ns
        iters[i] = res.iterations
        fallbacks += res.fallback_used
        f_err[i] = np.max(np.abs(res.forces - ref.forces))
        t_err[i] = np.max(np.abs(res.tau - ref.tau))
    mn, med, p99 = _stats(tick_ns)
    return {
        "contacts": n_contacts, "ticks": ticks, "min_us": mn, "median_us": med, "p99_us": p99,
        "dynamics_median_us": float(np.median(parts[:, 0]) / 1e3),
        "assembly_median_us": float(np.median(parts[:, 1]) / 1e3),
        "solve_median_us": float(np.median(parts[:, 2]) / 1e3),
        "check_median_us": float(np.median(parts[:, 3]) / 1e3),
        "iterations_median": float(np.median(iters)), "iterations_max": int(iters.max()),
        "exact_solve_median_us": float(np.median(exact_ns) / 1e3),
        "force_error_max_n": float(f_err.max()), "torque_error_max_nm": float(t_err.max()),
        "fallback_ticks": fallbacks,
    }


def _run_tsid(n_contacts: int, ticks: int, warmup: int) -> dict:
    """TSID peer in its venv; ``{"measured": False, "reason": ...}`` if it cannot run."""
    if not TSID_PYTHON.exists():
        return {"measured": False, "reason": f"TSID venv missing: run scripts/setup_tsid_venv.sh "
                                             f"(creates {TSID_PYTHON.parent.parent})"}
    import tempfile

    from thor_wbc.dynamics.model import RobotDynamics
    from thor_wbc.robot import CONTACT_SITES, MODEL_PATH

    dyn = RobotDynamics.from_mjcf()
    q_base = None if n_contacts == 8 else left_stance_posture(dyn)
    ticks_in = list(moving_trajectory(dyn, ticks + warmup, q_base=q_base))
    params = load_params("wbc_controller")
    with tempfile.TemporaryDirectory() as tmp:
        traj = Path(tmp) / "trajectory.npz"
        np.savez(traj, **{name: np.array([getattr(t, name) for t in ticks_in])
                          for name in ("q", "v", "momentum_rate", "arms", "pelvis")})
        spec = {
            "model": str(MODEL_PATH), "trajectory": str(traj), "warmup": warmup,
            "contacts": list(CONTACT_SITES["left"] + CONTACT_SITES["right"] if n_contacts == 8
                             else CONTACT_SITES["left"]),
            "weights": params["qp"]["weights"], "tau_max": dyn.tau_max.tolist(),
            "mu": params["qp"]["contact"]["friction_coefficient"],
            "force_regularization": params["qp"]["regularization"]["contact_force"],
            "swing_foot": None if n_contacts == 8 else SWING_FOOT,
            # pinocchio 3.4's MJCF parser drops the sites of the welded sole bodies: hand the
            # peer each contact frame as (parent joint, placement in that joint) from pin 4.1
            "frames": {f: {"joint": int(dyn.model.frames[dyn.frame_id(f)].parentJoint),
                           "placement": dyn.model.frames[dyn.frame_id(f)].placement.homogeneous.tolist()}
                       for f in CONTACT_SITES["left"] + CONTACT_SITES["right"] + (SWING_FOOT,)},
        }
        spec_file = Path(tmp) / "spec.json"
        spec_file.write_text(json.dumps(spec))
        proc = subprocess.run([str(TSID_PYTHON), str(TSID_PEER), str(spec_file)],
                              capture_output=True, text=True, timeout=900)
    if proc.returncode != 0:
        return {"measured": False, "reason": f"TSID peer failed: {proc.stderr.strip()[-600:]}"}
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["measured"] = True
    return out


def add_arguments(parser) -> None:
    parser.add_argument("--ticks", type=int, default=1000, help="measured ticks per case (>= 1000)")
    parser.add_argument("--warmup", type=int, default=20, help="ticks discarded before measuring")
    parser.add_argument("--no-tsid", action="store_true", help="skip the TSID peer")


def run(args) -> BenchResult:
    rows, figures, goals = [], {}, {}
    for n_contacts in (8, 4):
        case = run_case(n_contacts, args.ticks, args.warmup)
        peer = ({"measured": False, "reason": "--no-tsid"} if args.no_tsid
                else _run_tsid(n_contacts, args.ticks, args.warmup))
        case["tsid"] = peer
        figures[f"contacts_{n_contacts}"] = case
        rows.append([f"ours osqp N={n_contacts}", case["min_us"], case["median_us"], case["p99_us"],
                     case["iterations_median"], case["fallback_ticks"], case["force_error_max_n"],
                     case["torque_error_max_nm"]])
        rows.append([f"  exact daqp solve N={n_contacts}", float("nan"), case["exact_solve_median_us"],
                     float("nan"), float("nan"), "", 0.0, 0.0])
        if peer["measured"]:
            ratio = peer["median_us"] / case["median_us"]
            case["tsid_over_ours_median"] = ratio
            rows.append([f"  tsid N={n_contacts} (x{ratio:.2f} of ours)", peer["min_us"],
                         peer["median_us"], peer["p99_us"], float("nan"), "", float("nan"), float("nan")])
        else:
            rows.append([f"  tsid N={n_contacts}: not measured", float("nan"), float("nan"),
                         float("nan"), float("nan"), "", float("nan"), float("nan")])
            figures.setdefault("notes", []).append(peer["reason"])
    c8 = figures["contacts_8"]
    goals["median tick 8 contacts"] = (c8["median_us"] <= GOAL_MEDIAN_US,
                                       f"{c8['median_us']:.0f} us (goal <= {GOAL_MEDIAN_US:.0f})")
    worst_f = max(figures[k]["force_error_max_n"] for k in ("contacts_8", "contacts_4"))
    worst_t = max(figures[k]["torque_error_max_nm"] for k in ("contacts_8", "contacts_4"))
    goals["force error vs exact"] = (worst_f <= GOAL_FORCE_N, f"{worst_f:.2g} N (goal <= {GOAL_FORCE_N})")
    goals["torque error vs exact"] = (worst_t <= GOAL_TORQUE_NM, f"{worst_t:.2g} Nm (goal <= {GOAL_TORQUE_NM})")
    for note in figures.get("notes", []):
        print(f"note: {note}")
    return BenchResult(
        title=("Whole-body QP tick: RobotDynamics.update + assembly + OSQP + check (us); "
               "N=4 is left single support with a right swing-foot task"),
        columns=["case", "min", "median", "p99", "iters", "fallbacks", "max |df| N", "max |dtau| Nm"],
        rows=rows, figures=figures, goals=goals)
