"""Walking: a gait sweep (step duration × stride × drive model) of the in-process closed loop.

Each run is a fresh :class:`~sim_bridge.closed_loop.ClosedLoop` (SimCore → StateEstimator →
Supervisor ↔ PlannerSession → WholeBodyController at 500 Hz) whose gait is set in the planner
parameters: ``step_duration`` T, ``max_step_length`` = the stride (foot to foot) and a final
transfer as long as a double support (``double_support_fraction`` · T). After :data:`SETTLE` s of
standing the goal ``stride · (steps − 1)`` straight ahead of the stance centre is given: ``steps``
steps, the last one squaring the feet up. A run ends :data:`AFTER` s after the supervisor is back
in the stand behaviour's double support, or at a fall, in safe mode, or ``steps · T +``
:data:`TIMEOUT_MARGIN` s after the goal. A run that raises (e.g. the planner rejects the gait) is
a failure with the reason.

Success: no fall, the walk finished ("walk done") and the final stance centre is within
:data:`GOAL_POSITION_TOLERANCE` / :data:`GOAL_YAW_TOLERANCE` of the goal. Figures per run:

- speed: displacement of the stance centre / time from the goal to the last landing (none after a fall);
- foothold error: max |commanded − landed| sole centre (xy) over the landings;
- DCM RMS: |ξ_r − ξ_est| (xy) over the ticks the walk behaviour is active;
- peak joint speed: max encoder |q̇| of the SEA-driven leg joints from the goal on; its ratio is
  the fastest SEA's |ℓ̇| = |J_ℓ(q) q̇| (the drives' mechanisms) over the SEA no-load speed
  ``max_velocity_mps`` of ``params/drives.yaml``: above 1 the gait needs more than the real
  SEAs can do (the ideal drives do not limit it, the SEA model does);
- QP fallback ticks and their share of the ticks from the goal on, toe-offs, step adjustments.

Every gait runs, also after a slower one failed: the sweep is there to find the limits. The
paper's gait (Sec. 6.2: 3.5 s, 0.175 m) on SEA drives and the fastest successful speed per drive
model are reported separately.
"""
from __future__ import annotations

import copy
import functools
import math
import sys
import time

import numpy as np

from sim_bridge.core import default_drive_params
from benchmarks import BenchResult
from thor_wbc.behavior.geometry import mean_yaw, wrap
from thor_wbc.behavior.stand import StandPhase
from thor_wbc.behavior.walk import measured_feet
from sim_bridge.closed_loop import ClosedLoop
from thor_wbc.drives.bank import DriveBank
from thor_wbc.params import load_params
from thor_wbc.robot import JOINT_NAMES

DESCRIPTION = "walking: gait sweep (step duration x stride x drive), success, speed, tracking, joint speed"

DURATIONS = (3.5, 2.0, 1.2, 0.8, 0.6)
STRIDES = (0.175, 0.25, 0.35)
DRIVES = ("sea", "ideal")
STEPS = 10
PAPER_GAIT = ("sea", 3.5, 0.175)
"""(drive, step duration [s], stride [m]) of the paper's walking experiment (Sec. 6.2)."""
QUICK = (PAPER_GAIT, ("ideal", 1.2, 0.25))
QUICK_STEPS = 4
SETTLE = 1.0
"""Standing before the goal is given [s]."""
AFTER = 1.0
"""Standing watched after the walk [s]."""
TIMEOUT_MARGIN = 10.0
"""Sim time beyond ``steps · T`` after which a run is given up [s]."""
GOAL_POSITION_TOLERANCE = 0.05
"""Final stance centre within this of the goal [m] for a success."""
GOAL_YAW_TOLERANCE = math.radians(3.0)
"""Final stance yaw within this of the goal [rad] for a success."""
PROGRESS_EVERY = 20.0
"""Wall time between progress lines within a run [s]."""
RUN_KEYS = ("drive", "step_duration_s", "stride_m", "success", "steps", "speed_mps", "foothold_error_max_m",
            "dcm_rms_m", "peak_joint_speed_radps", "peak_joint_speed_ratio", "qp_fallback_ticks", "toe_offs",
            "fell", "wall_s")
"""Keys of every run record (a published contract; records also carry ``reason``,
``qp_fallback_share``, ``adjustments`` and ``peak_joint``)."""
PAPER_KEYS = ("success", "foothold_error_max_m", "dcm_rms_m", "qp_fallback_ticks", "qp_fallback_share")
"""Keys of ``paper_gait`` (a published contract)."""


def _floats(text: str, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise SystemExit(f"--{what}: expected comma-separated numbers, got {text!r}") from None
    if not values or any(not v > 0 for v in values):
        raise SystemExit(f"--{what}: expected positive numbers, got {text!r}")
    return values


def add_arguments(parser) -> None:
    parser.add_argument("--durations", default=",".join(f"{v:g}" for v in DURATIONS),
                        help="comma-separated step durations T [s]")
    parser.add_argument("--strides", default=",".join(f"{v:g}" for v in STRIDES),
                        help="comma-separated strides (max_step_length, foot to foot) [m]")
    parser.add_argument("--drives", default=",".join(DRIVES), help=f"comma-separated subset of {list(DRIVES)}")
    parser.add_argument("--steps", type=int, default=None,
                        help=f"steps per run, the last one squaring up (default {STEPS}; {QUICK_STEPS} with --quick)")
    parser.add_argument("--quick", action="store_true",
                        help=f"smoke test: only {QUICK} (drive, T, stride), {QUICK_STEPS} steps")


def gait_params(step_duration: float, stride: float) -> dict:
    """The planner parameters with the gait of a run (double support share as in the params)."""
    pp = copy.deepcopy(load_params("planner"))
    fs = pp["footsteps"]
    fs["step_duration"] = step_duration
    fs["max_step_length"] = stride
    fs["final_double_support_duration"] = fs["double_support_fraction"] * step_duration
    return pp


@functools.lru_cache(maxsize=1)
def _sea_speed():
    """The drive model's mechanisms (actuator speeds ℓ̇ = J_ℓ q̇) and the SEA no-load speed [m/s]."""
    return DriveBank(default_drive_params()["drives"], JOINT_NAMES)


class _Watch:
    """Figures gathered every tick from the goal on (call it after each :meth:`ClosedLoop.step`)."""

    def __init__(self, on_tick=None) -> None:
        self.on_tick = on_tick
        self.bank = _sea_speed()
        self.dcm_sq, self.dcm_n = 0.0, 0
        self.peak_qd, self.peak_joint, self.peak_rate = 0.0, "", 0.0
        self.landings, self.last_landing_t = 0, math.nan
        self.walked = False

    def __call__(self, loop: ClosedLoop) -> None:
        s, bank, b = loop.sim.sample, self.bank, loop.behavior
        qd = np.abs(s.qd[bank.sea_joints])
        k = int(np.argmax(qd))
        if qd[k] > self.peak_qd:
            self.peak_qd, self.peak_joint = float(qd[k]), JOINT_NAMES[bank.sea_joints[k]]
        _, jac = bank.parallel.kinematics(s.q[bank.par_idx])
        rates = np.einsum("mij,mj->mi", jac, s.qd[bank.par_idx])
        self.peak_rate = max(self.peak_rate, float(np.abs(rates).max()),
                             float(np.abs(bank.linear.r * s.qd[bank.lin_idx]).max()))
        if b.active is b.walk:
            self.walked = True
            e = loop.controller.diagnostics.dcm_reference[:2] - loop.estimator.estimate.dcm[:2]
            self.dcm_sq += float(e @ e)
            self.dcm_n += 1
        if len(b.walk.landings) != self.landings:
            self.landings, self.last_landing_t = len(b.walk.landings), loop.sim.time
        if self.on_tick is not None:
            self.on_tick(loop)


def stance_centre(loop: ClosedLoop) -> tuple[float, float, float]:
    """(x, y, yaw) of the estimated stance centre (mid-point of the sole centres)."""
    f = measured_feet(loop.estimator.estimate.contact_positions)
    left, right = f["left"], f["right"]
    return 0.5 * (left.x + right.x), 0.5 * (left.y + right.y), mean_yaw(left.yaw, right.yaw)


def blank_run(drive: str, step_duration: float, stride: float) -> dict:
    """A run record with nothing measured (a failure until filled in)."""
    rec = dict.fromkeys(RUN_KEYS)
    rec.update(drive=drive, step_duration_s=step_duration, stride_m=stride, success=False, steps=0,
               qp_fallback_ticks=0, toe_offs=0, fell=False, reason="", qp_fallback_share=None,
               adjustments=0, peak_joint="")
    return rec


def _walk(loop: ClosedLoop, watch: _Watch, t0: float, timeout: float, steps: int, log) -> str:
    """Tick until the walk is over; returns why it ended early ("" when it ended standing)."""
    b = loop.behavior
    next_log = time.perf_counter() + PROGRESS_EVERY
    while True:
        loop.step()
        watch(loop)
        if loop.stats.fell:
            return f"fell {loop.stats.fall_time - t0:.1f} s after the goal"
        if b.safe:
            return f"safe mode: {b.status.message}"
        if b.walks == 0:
            return f"walk not started: {b.stand.message}"
        if watch.walked and b.active is b.stand and b.stand.phase is StandPhase.DOUBLE_SUPPORT:
            loop.run(AFTER, on_tick=watch)
            return f"fell {loop.stats.fall_time - t0:.1f} s after the goal" if loop.stats.fell else ""
        if loop.sim.time - t0 >= timeout:
            return f"timeout after {timeout:.0f} s in state {b.state}"
        if time.perf_counter() >= next_log:
            next_log += PROGRESS_EVERY
            log(f"    {loop.sim.time - t0:6.1f} s sim: {len(b.walk.landings)}/{steps} steps, {b.state}")


def walk_run(drive: str, step_duration: float, stride: float, steps: int, log,
             sim_overrides: dict | None = None, on_tick=None) -> dict:
    """One walk of ``steps`` steps with this gait; its run record (never raises).

    ``sim_overrides`` replace sections of the sim parameters (e.g. ``terrain``); ``on_tick(loop)``
    is called after every tick from the goal on."""
    rec = blank_run(drive, step_duration, stride)
    wall = time.perf_counter()
    loop = None
    try:
        loop = ClosedLoop(drive, sim_overrides=sim_overrides, planner_params=gait_params(step_duration, stride))
        loop.run(SETTLE)
        if loop.stats.fell:
            raise RuntimeError("fell while standing before the walk")
        x0, y0, _ = stance_centre(loop)
        goal = (x0 + stride * (steps - 1), y0, 0.0)
        t0, ticks0, qp0 = loop.sim.time, loop.stats.ticks, loop.stats.qp_fallback_ticks
        watch = _Watch(on_tick)
        loop.walk_to(*goal)
        reason = _walk(loop, watch, t0, steps * step_duration + TIMEOUT_MARGIN, steps, log)
        walk, st = loop.behavior.walk, loop.stats
        x, y, yaw = stance_centre(loop)
        off, off_yaw = math.hypot(x - goal[0], y - goal[1]), abs(wrap(yaw - goal[2]))
        finished = not reason and walk.message.startswith("walk done")
        if not reason and not finished:
            reason = f"walk ended: {walk.message}"
        elif not reason and (off > GOAL_POSITION_TOLERANCE or off_yaw > GOAL_YAW_TOLERANCE):
            reason = f"stance centre {off:.3f} m / {math.degrees(off_yaw):.1f} deg off the goal"
        errors = [math.hypot(c.x - m.x, c.y - m.y) for c, m in walk.landings]
        walking = watch.last_landing_t - t0
        qp = st.qp_fallback_ticks - qp0
        rec.update(
            success=not reason, steps=len(walk.landings), fell=st.fell, reason=reason,
            speed_mps=math.hypot(x - x0, y - y0) / walking if walking > 0 and not st.fell else None,
            foothold_error_max_m=max(errors) if errors else None,
            dcm_rms_m=math.sqrt(watch.dcm_sq / watch.dcm_n) if watch.dcm_n else None,
            peak_joint_speed_radps=watch.peak_qd, peak_joint=watch.peak_joint,
            peak_joint_speed_ratio=watch.peak_rate / watch.bank.spec.max_velocity,
            qp_fallback_ticks=qp, qp_fallback_share=qp / max(st.ticks - ticks0, 1),
            toe_offs=walk.toe_offs, adjustments=walk.adjustments)
    except Exception as exc:                # a run that cannot be walked is a failed run, not a crash
        rec["reason"] = f"{type(exc).__name__}: {exc}"
    finally:
        if loop is not None:
            loop.close()
        rec["wall_s"] = time.perf_counter() - wall
    return rec


def fastest_speed(runs: list[dict]) -> dict[str, dict | None]:
    """Per drive model, the successful run with the highest average speed (None: no success)."""
    best: dict[str, dict | None] = dict.fromkeys(DRIVES)
    for r in runs:
        if r["success"] and r["speed_mps"] is not None and r["drive"] in best:
            if best[r["drive"]] is None or r["speed_mps"] > best[r["drive"]]["speed_mps"]:
                best[r["drive"]] = r
    return best


def _is_paper(r: dict) -> bool:
    drive, duration, stride = PAPER_GAIT
    return r["drive"] == drive and math.isclose(r["step_duration_s"], duration) and math.isclose(r["stride_m"], stride)


def summarize(runs: list[dict], steps: int) -> BenchResult:
    """The table, figures and goals of a sweep's run records."""
    paper = next((r for r in runs if _is_paper(r)), None)
    fastest = fastest_speed(runs)
    figures = {
        "paper_gait": {k: (paper[k] if paper is not None else None) for k in PAPER_KEYS},
        "fastest_speed_mps": {d: (r["speed_mps"] if r is not None else None) for d, r in fastest.items()},
        "steps": steps, "sea_max_velocity_mps": _sea_speed().spec.max_velocity, "runs": runs,
    }
    figures["paper_gait"]["success"] = bool(paper is not None and paper["success"])
    goals = {}
    if paper is not None:
        goals["paper gait (3.5 s, 0.175 m, SEA) walks to its goal"] = (
            paper["success"], paper["reason"] or f"foothold error max {_fmt(paper['foothold_error_max_m'])} m, "
                                                 f"DCM RMS {_fmt(paper['dcm_rms_m'])} m")
    for drive in sorted({r["drive"] for r in runs}, key=DRIVES.index):
        r = fastest[drive]
        goals[f"fastest successful {drive} gait"] = (
            r is not None, "none succeeded" if r is None else
            f"{r['speed_mps']:.3f} m/s at T = {r['step_duration_s']:g} s, stride {r['stride_m']:g} m")
    rows = [[r["drive"], r["step_duration_s"], r["stride_m"], "yes" if r["success"] else "NO", r["steps"],
             _fmt(r["speed_mps"]), _fmt(r["foothold_error_max_m"]), _fmt(r["dcm_rms_m"]),
             _fmt(r["peak_joint_speed_radps"]), _fmt(r["peak_joint_speed_ratio"]),
             f"{r['qp_fallback_ticks']} ({_fmt(r['qp_fallback_share'], '.1%')})", r["toe_offs"], r["wall_s"],
             _short(r["reason"])] for r in runs]
    return BenchResult(
        title=f"Walking, {steps} steps per run (speed ratio: fastest SEA over its "
              f"{_sea_speed().spec.max_velocity:g} m/s no-load speed)",
        columns=["drive", "T [s]", "stride [m]", "ok", "steps", "speed [m/s]", "foothold max [m]", "DCM RMS [m]",
                 "peak qd [rad/s]", "SEA speed ratio", "QP fallbacks", "toe-offs", "wall [s]", "why not"],
        rows=rows, figures=figures, goals=goals)


def _fmt(value, spec: str = ".4g") -> str:
    return "-" if value is None else format(value, spec)


def _short(text: str, width: int = 60) -> str:
    return "-" if not text else (text if len(text) <= width else text[:width - 3] + "...")


def run(args) -> BenchResult:
    if args.quick:
        gaits = list(QUICK)
        steps = QUICK_STEPS if args.steps is None else args.steps
    else:
        drives = tuple(d.strip() for d in args.drives.split(",") if d.strip())
        unknown = [d for d in drives if d not in DRIVES]
        if unknown or not drives:
            raise SystemExit(f"--drives: unknown {unknown}; choose from {list(DRIVES)}")
        gaits = [(d, t, s) for t in _floats(args.durations, "durations") for s in _floats(args.strides, "strides")
                 for d in drives]
        steps = STEPS if args.steps is None else args.steps
    if steps < 2:
        raise SystemExit("--steps must be >= 2 (the last step squares the feet up)")

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    start, runs = time.perf_counter(), []
    for i, (drive, duration, stride) in enumerate(gaits):
        log(f"[{time.perf_counter() - start:6.0f} s] run {i + 1}/{len(gaits)}: {drive}, T = {duration:g} s, "
            f"stride {stride:g} m, {steps} steps")
        r = walk_run(drive, duration, stride, steps, log)
        runs.append(r)
        log(f"  {'ok  ' if r['success'] else 'FAIL'} {r['steps']} steps, speed {_fmt(r['speed_mps'])} m/s, "
            f"foothold max {_fmt(r['foothold_error_max_m'])} m, DCM RMS {_fmt(r['dcm_rms_m'])} m, "
            f"peak qd {_fmt(r['peak_joint_speed_radps'])} rad/s ({r['peak_joint'] or '-'}, SEA speed ratio "
            f"{_fmt(r['peak_joint_speed_ratio'])}), {r['qp_fallback_ticks']} QP fallbacks, {r['toe_offs']} "
            f"toe-offs, {r['wall_s']:.0f} s wall" + (f": {r['reason']}" if r["reason"] else ""))
    result = summarize(runs, steps)
    result.figures["wall_time_s"] = time.perf_counter() - start
    return result
