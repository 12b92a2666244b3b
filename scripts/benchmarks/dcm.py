"""Planning time of the footstep + time-varying DCM planner (paper Sec. 4.2: ~2 ms on an i7).

Pipeline per run: footsteps → nominal CoP/height → ω → reverse-time DCM integration →
preview MPC → forward CoM, for the horizon, preview and time step of
``params/planner.yaml`` (paper: 6.0 s, 0.5 s, 0.005 s). The measured DCM is offset from
the nominal plan so the MPC correction is active.
"""
from __future__ import annotations

import argparse
import time
from typing import Callable

import numpy as np

from benchmarks import BenchResult
from thor_wbc.planning import DCMPlanner, FootstepPlanner

DESCRIPTION = "footstep + time-varying DCM planning time (6 s horizon, 0.5 s preview, 5 ms step)"

GOAL_MEDIAN_MS = 0.5
LEFT, RIGHT = (0.0, 0.1, 0.0), (0.0, -0.1, 0.0)
GOAL = (1.0, 0.3, 0.5)
DCM_OFFSET = np.array([0.02, -0.01, 0.005])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--runs", type=int, default=300, help="timed runs per case (>= 200)")


def _time(fn: Callable[[], object], runs: int) -> np.ndarray:
    fn()                                                    # warm-up (imports, caches)
    out = np.empty(runs)
    for i in range(runs):
        t = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t
    return out * 1e3


def run(args: argparse.Namespace) -> BenchResult:
    runs = max(int(args.runs), 200)
    fsp = FootstepPlanner()
    dcm = DCMPlanner()
    p = dcm.params
    xi0 = np.array([0.0, 0.0, p.com_height])
    plan_flat = fsp.plan(GOAL, LEFT, RIGHT)
    step_up = lambda x, y: 0.1 if x > 0.1 else 0.0          # noqa: E731  10 cm platform
    plan_up = fsp.plan(GOAL, LEFT, RIGHT, terrain=step_up)

    def full_flat() -> object:
        return dcm.plan(fsp.plan(GOAL, LEFT, RIGHT), xi0 + DCM_OFFSET, xi0)

    def dcm_only() -> object:
        return dcm.plan(plan_flat, xi0 + DCM_OFFSET, xi0)

    def dcm_cold() -> object:
        dcm._mpc_cache.clear()
        return dcm.plan(plan_flat, xi0 + DCM_OFFSET, xi0)

    def full_up() -> object:
        dcm._mpc_cache.clear()
        return dcm.plan(fsp.plan(GOAL, LEFT, RIGHT, terrain=step_up), xi0 + DCM_OFFSET, xi0)

    cases = [("flat: footsteps + DCM", full_flat), ("flat: DCM planner only", dcm_only),
             ("flat: DCM, MPC gain recomputed", dcm_cold),
             ("10 cm step up: footsteps + DCM, MPC recomputed", full_up)]
    rows, figures = [], {}
    for name, fn in cases:
        ms = _time(fn, runs)
        stats = {"min_ms": float(ms.min()), "median_ms": float(np.median(ms)),
                 "p99_ms": float(np.percentile(ms, 99))}
        rows.append([name, stats["min_ms"], stats["median_ms"], stats["p99_ms"]])
        figures[name] = stats
    traj = dcm.plan(plan_flat, xi0 + DCM_OFFSET, xi0)
    up = dcm.plan(plan_up, xi0 + DCM_OFFSET, xi0)
    figures.update({"runs": runs, "samples": int(len(traj.t)), "horizon_s": float(traj.t[-1] - traj.t[0]),
                    "preview_s": p.mpc.preview, "dt_s": p.dt, "steps_in_plan": len(plan_flat.steps),
                    "step_up_min_omega2_minus_omegadot": float(np.min(up.omega ** 2 - up.omega_dot))})
    med = figures["flat: footsteps + DCM"]["median_ms"]
    goals = {"median planning time": (med <= GOAL_MEDIAN_MS,
                                      f"{med:.3f} ms median for footsteps + DCM (goal <= {GOAL_MEDIAN_MS} ms; "
                                      f"paper ~2 ms), {len(traj.t)} samples")}
    return BenchResult(title=f"DCM planning time ({runs} runs, {figures['horizon_s']:.1f} s horizon, "
                             f"{p.mpc.preview} s preview, {p.dt * 1e3:.0f} ms step)",
                       columns=["case", "min ms", "median ms", "p99 ms"], rows=rows,
                       figures=figures, goals=goals)
