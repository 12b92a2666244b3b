"""Push recovery: the largest impulse the standing robot survives, per direction and support.

Each trial is a fresh in-process closed loop (:class:`sim_bridge.closed_loop.ClosedLoop`:
SimCore → StateEstimator → StandBehavior → WholeBodyController at 500 Hz): settle (and, in
single support, shift the weight and lift the other foot), push the pelvis horizontally with
a constant force for ``--push-duration`` at the side facing the push (0.1 m from the pelvis
origin), then watch ``--observe`` seconds. A trial is survived when no fall is detected
(:func:`thor_wbc.evaluation.has_fallen`), the behaviour is still ok *and* the robot
has recovered at the end: :func:`thor_wbc.evaluation.is_recovered` (a robot frozen in a deep bow has not recovered).

Search per direction (survival is assumed monotonic in the impulse): ``coarse`` steps the
impulse up by ``--step`` until the first fall; ``fine`` then bisects between the last survived
and the first failed impulse down to ``--resolution``. Goals (paper Sec. 6.1 reports 25 N s on
one foot): ≥ 50 N s in double support and ≥ 30 N s in single support in every direction.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from benchmarks import BenchResult
from sim_bridge.closed_loop import ClosedLoop
from thor_wbc.evaluation import is_recovered
from thor_wbc.params import load_params

DESCRIPTION = "push recovery: largest survived pelvis impulse per direction, double/single support"

DIRECTIONS = {"+x": (1, 0), "-x": (-1, 0), "+y": (0, 1), "-y": (0, -1),
              "+x+y": (1, 1), "+x-y": (1, -1), "-x+y": (-1, 1), "-x-y": (-1, -1)}
GOALS = {"double": 50.0, "single": 30.0}
PUSH_OFFSET = 0.1
"""Distance of the push point from the pelvis origin, on the side the push comes from [m]."""


def add_arguments(parser) -> None:
    parser.add_argument("--support", choices=("double", "single", "both"), default="both")
    parser.add_argument("--stance", choices=("left", "right"), default="left", help="single-support foot")
    parser.add_argument("--directions", default=",".join(DIRECTIONS),
                        help=f"comma-separated subset of {list(DIRECTIONS)}")
    parser.add_argument("--drive-mode", choices=("ideal", "sea"), default="ideal")
    parser.add_argument("--search", choices=("coarse", "fine"), default="fine")
    parser.add_argument("--step", type=float, default=10.0, help="coarse impulse step [N s]")
    parser.add_argument("--resolution", type=float, default=2.5, help="fine bisection resolution [N s]")
    parser.add_argument("--max-impulse", type=float, default=120.0, help="largest impulse tried [N s]")
    parser.add_argument("--push-duration", type=float, default=0.1, help="push duration [s]")
    parser.add_argument("--settle", type=float, default=0.5, help="double-support settling before the push [s]")
    parser.add_argument("--observe", type=float, default=3.0, help="time watched after the push [s]")
    parser.add_argument("--controller-params", default=None,
                        help="wbc_controller params file (default params/wbc_controller.yaml)")
    parser.add_argument("--behavior-params", default=None,
                        help="behavior params file (default params/behavior.yaml; e.g. capture steps off)")


def trial(args, support: str, direction: np.ndarray, impulse: float) -> tuple[bool, dict]:
    """One push; returns (survived, figures)."""
    behavior = load_params("behavior", args.behavior_params) if args.behavior_params else None
    loop = ClosedLoop(args.drive_mode, behavior_params=behavior, controller_path=args.controller_params)
    try:
        if support == "single":
            if not loop.reach_single_support(args.stance, settle=args.settle):
                raise RuntimeError(f"could not reach single support: {loop.behavior.status}")
            loop.run(0.3)
        else:
            loop.run(args.settle)
        force = np.r_[direction * impulse / args.push_duration, 0.0]
        loop.push(force, args.push_duration, point=np.r_[-PUSH_OFFSET * direction, 0.0])
        st = loop.run(args.push_duration + args.observe)
        recovered = is_recovered(loop.behavior.dcm_error(), st.pelvis_tilt)
        ok = not st.fell and loop.behavior.status.ok and recovered
        return ok, {"fell": st.fell, "fall_time": st.fall_time, "dcm_err_max": st.dcm_err_max,
                    "recovered": recovered, "max_pelvis_tilt": st.max_pelvis_tilt,
                    "fallback_ticks": st.fallback_ticks, "wall_time": st.wall_time, "state": loop.behavior.state,
                    "steps": loop.behavior.capture_steps}
    finally:
        loop.close()


def search(args, support: str, name: str, log) -> tuple[float, float, int]:
    """Largest survived and smallest failed impulse [N s] (inf: none failed) and the trial count."""
    d = np.asarray(DIRECTIONS[name], dtype=float)
    d /= np.linalg.norm(d)
    trials = 0

    def attempt(impulse: float) -> bool:
        nonlocal trials
        trials += 1
        ok, fig = trial(args, support, d, impulse)
        verdict = "survived" if ok else ("FELL    " if fig["fell"] else "NOT RECOVERED")
        log(f"  {support:6s} {name:5s} {impulse:6.1f} N s: {verdict} "
            f"({fig['steps']} capture steps, max DCM error {fig['dcm_err_max']:.3f} m, "
            f"max pelvis tilt {fig['max_pelvis_tilt']:.2f} rad, "
            f"{fig['wall_time']:.1f} s wall)")
        return ok

    survived, failed = 0.0, math.inf
    impulse = args.step
    while impulse <= args.max_impulse + 1e-9:
        if attempt(impulse):
            survived = impulse
            impulse += args.step
        else:
            failed = impulse
            break
    if args.search == "fine" and math.isfinite(failed):
        while failed - survived > args.resolution + 1e-9:
            mid = 0.5 * (survived + failed)
            if attempt(mid):
                survived = mid
            else:
                failed = mid
    return survived, failed, trials


def run(args) -> BenchResult:
    names = [n.strip() for n in args.directions.split(",") if n.strip()]
    unknown = [n for n in names if n not in DIRECTIONS]
    if unknown:
        raise SystemExit(f"unknown direction(s) {unknown}; choose from {list(DIRECTIONS)}")
    supports = ("double", "single") if args.support == "both" else (args.support,)
    for name in ("push_duration", "step", "resolution", "max_impulse", "observe"):
        if not getattr(args, name) > 0:
            raise SystemExit(f"--{name.replace('_', '-')} must be > 0")

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    rows, figures, goals = [], {"drive_mode": args.drive_mode, "search": args.search}, {}
    start = time.perf_counter()
    for support in supports:
        best: dict[str, float] = {}
        for name in names:
            log(f"[{time.perf_counter() - start:6.0f} s] {support} support, push {name}")
            survived, failed, n = search(args, support, name, log)
            best[name] = survived
            rows.append([support, name, survived, failed, n])
        figures[support] = best
        worst = min(best.values())
        goal = GOALS[support]
        goals[f"{support} support >= {goal:g} N s in every direction"] = (
            worst >= goal, f"worst {min(best, key=best.get)}: {worst:.1f} N s")
    figures["wall_time_s"] = time.perf_counter() - start
    return BenchResult(
        title=f"Push recovery ({args.drive_mode} drives, {args.search} search, {args.push_duration:g} s pushes "
              f"at the pelvis, single support on the {args.stance} foot)",
        columns=["support", "direction", "largest survived [N s]", "first fall [N s]", "trials"],
        rows=rows, figures=figures, goals=goals)
