"""``bench.py loop``: achieved control rate and per-node latency of the full stack.

All nodes run as separate processes (sim_bridge, state_estimator, behavior, wbc_controller)
through the runner, in lockstep and in real-time mode (:mod:`benchmarks.loop.stack`). A probe
takes the publishers' own send times of each hop of the loop (:mod:`benchmarks.loop.probe`), so
each node's latency is

    t_send(output for stamp k) − t_send(input for stamp k)

sensor stamp → estimate (state_estimator), → behaviour status (behavior), → joint command
(wbc_controller: from the behaviour status in lockstep, where it waits for that answer, from the
estimate in real time, where it does not), and the whole loop sensor → command. The control rate
is commands per wall second, and the fraction answered is commands per sensor sample, both
counted in the same window (from the 20th command on: start-up is left out). Each node's count
of skipped stale samples (real time: a newer one was already queued) and the mean wall time of
its ROS-free core per answered sample (``core ms``: the compute; the rest of a hop is messaging
and waiting for a CPU) come from the stats record the node writes at shutdown
(:mod:`thor_wbc.ros.node_stats`). Real time runs with ``runner.timing_overrides`` (what
``run_stack.py --realtime --rate-hz R`` sets), at each rate of ``--rates``; the true pelvis pose
(``/ground_truth/odom``, evaluation only, judged by :func:`thor_wbc.evaluation.has_fallen`) tells
whether the robot stayed standing. Goal: a 500 Hz loop that keeps up with real time.
``--sustained`` answers the question the other way round: the highest control rate that keeps
up on this machine, searched by bisection over the rates the physics step allows
(:mod:`benchmarks.loop.rates`). Real-time runs minutes apart on a shared machine differ by up to
20 points answered: ``--repeat N`` runs each rate N times and judges the median run
(:mod:`benchmarks.loop.verdict`).

Before the stack runs, each stage's own cost is timed with no ROS in between
(:func:`benchmarks.loop.stages.in_process_stages_us`: simulator, estimator, behaviour and
controller as function calls, ``ClosedLoop``), printed and put in the JSON as ``in_process_us``.

Real-time figures depend on the machine, so the bench first times the whole-body QP tick in
this one process (``bench.py wbc``'s 8-contact case, 200 ticks) and reports it with them:
the README's figures came from a machine where that tick took ~465 µs. On a slower machine
``--time-scale`` runs the same loop slowed down (sim_bridge ``realtime.time_scale``).
"""
from __future__ import annotations

import argparse
import os
from dataclasses import dataclass, field

from benchmarks import BenchResult
from benchmarks.loop.rates import SUSTAINED_MIN_HZ, highest_sustained, physics_rate, physics_rates, physics_step
from benchmarks.loop.stack import NODES, measure
from benchmarks.loop.stages import README_REFERENCE_US, in_process_stages_us, machine_reference_us
from benchmarks.loop.verdict import keeps_up, median_run, why_behind
from thor_wbc.params import load_params

DESCRIPTION = "full stack as processes: control rate and per-node latency, lockstep and real time (goal 500 Hz)"
COLUMNS = ["mode", "rate", "hop", "core ms", "median ms", "p99 ms", "cmd/s", "answered", "skipped", "CoM z min/end"]
ROW_HOPS = ("state_estimator", "behavior", "wbc_controller", "loop")
"""The table's rows of one run, in order."""


def _time_scale(text: str) -> float:
    from thor_wbc.ros.runner import RunnerError, check_time_scale
    try:
        return check_time_scale(float(text))
    except RunnerError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _repeat(text: str) -> int:
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"--repeat must be at least 1, got {n}")
    return n


def _pin(text: str) -> dict[str, frozenset[int]]:
    """One ``--cpus NODE=CPUS``, checked against the loop's nodes and this machine's CPUs."""
    from thor_wbc.ros.runner import RunnerError, cpu_layout, parse_pins
    try:
        pin = parse_pins([text])
        cpu_layout(NODES, True, pin)
    except RunnerError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return pin


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=10.0, help="wall seconds measured per mode")
    parser.add_argument("--modes", nargs="+", default=["lockstep", "realtime"], choices=["lockstep", "realtime"])
    rates = parser.add_mutually_exclusive_group()
    rates.add_argument("--rates", nargs="+", type=float, default=None,
                       help="control rates [Hz] measured in real-time mode (default: the params' rate and half "
                            "of it; lockstep: the params' rate)")
    rates.add_argument("--sustained", action="store_true",
                       help="real time: find the highest control rate that keeps up, by bisection over the rates "
                            f"the physics step allows, from the params' rate down to {SUSTAINED_MIN_HZ:g} Hz "
                            "(one run of --seconds per rate tried, or --repeat)")
    parser.add_argument("--repeat", type=_repeat, default=1, metavar="N",
                        help="real time: run each rate N times and judge the median run by the fraction answered "
                             "(runs minutes apart on a shared machine differ by up to 20 points)")
    parser.add_argument("--time-scale", type=_time_scale, default=1.0,
                        help="real time slowed to this many sim seconds per wall second, (0, 1] "
                             "(sim_bridge realtime.time_scale; for a machine too slow for real time)")
    parser.add_argument("--no-pin", action="store_true",
                        help="real time without the default CPU layout (runner.cpu_layout: the controller "
                             "alone on the last CPU, the rest elsewhere): the OS schedules every node anywhere")
    parser.add_argument("--drive-mode", choices=["ideal", "sea"], default=None,
                        help="sim_bridge drive_mode (default: params, ideal); sea: SEA drives over the CAN bus")
    parser.add_argument("--cpus", action="append", type=_pin, default=[], metavar="NODE=CPUS",
                        help="real time: put NODE on CPUS instead of the default layout (repeatable, as "
                             "run_stack.py --cpus), e.g. state_estimator=1")


def table_rows(mode: str, r: dict) -> list[list]:
    """The table's rows of one run's figures ``r`` (one per :data:`ROW_HOPS`)."""
    rows = []
    for name in ROW_HOPS:
        skipped, core = r["skipped"].get(name), r["core_ms"].get(name)
        last = name == "loop"
        rows.append([mode, f"{r['control_rate_hz']:g}", name, "" if core is None else f"{core:.2f}",
                     r[name]["median_ms"], r[name]["p99_ms"],
                     f"{r['rate_hz']:.0f}" if last else "",
                     f"{r['answered_fraction']:.2f}" if last and mode == "realtime" else "",
                     "" if skipped is None else str(skipped),
                     f"{r['com_z_min']:.3f}/{r['com_z_end']:.3f}" if last else ""])
    return rows


def realtime_line(r: dict, repeat: int) -> str:
    """One line on whether the real-time run ``r`` kept up (with its repeats' fractions answered)."""
    rate = r["control_rate_hz"]
    runs = f"; median of {', '.join(f'{a:.0%}' for a in r['answered_runs'])}" if repeat > 1 else ""
    why = why_behind(r)
    return (f"[bench loop]   {rate:g} Hz {'keeps up' if keeps_up(r) else 'does not keep up'}: "
            f"{r['rate_hz']:.0f} commands/s for {r['samples_per_s']:.0f} sensor samples/s "
            f"({r['answered_fraction']:.0%} answered{runs})" + (f": {why}" if why else ""))


@dataclass
class LoopSession:
    """The runs of one ``bench.py loop`` call: its options, and the figures and rows gathered so far.

    Attributes:
        args: the parsed options; domain: the ROS domain of the runs; base: the params' control rate [Hz].
        figures: the JSON figures (one entry per run: ``lockstep`` or ``realtime_<rate>hz``).
        rows: the table's rows.
    """

    args: argparse.Namespace
    domain: int
    base: float
    figures: dict = field(default_factory=dict)
    rows: list = field(default_factory=list)

    def measure(self, mode: str, rate: float | None) -> dict:
        """One run of ``--seconds`` (real time: the median of ``--repeat`` runs); its figures, also filed."""
        a = self.args
        pins = dict(item for pin in a.cpus for item in pin.items())
        repeat = a.repeat if mode == "realtime" else 1
        runs = []
        for k in range(repeat):
            print(f"[bench loop] {mode} at {rate or self.base:g} Hz: starting the stack and measuring "
                  f"{a.seconds:.0f} s" + (f" (run {k + 1} of {repeat})" if repeat > 1 else "") + " ...", flush=True)
            runs.append(measure(mode, a.seconds, self.domain, rate, a.time_scale, pin=not a.no_pin,
                                pins=pins, drive_mode=a.drive_mode))
        key = mode if rate is None else f"realtime_{rate:g}hz"
        r = self.figures[key] = median_run(runs) if mode == "realtime" else runs[0]
        r["time_scale"] = a.time_scale if mode == "realtime" else 1.0
        r["control_rate_hz"] = rate or self.base
        self.rows += table_rows(mode, r)
        if mode == "realtime":
            print(realtime_line(r, repeat), flush=True)
        return r


def lockstep_goal(session: LoopSession) -> dict[str, tuple[bool, str]]:
    r = session.measure("lockstep", None)
    return {"lockstep loop >= 500 Hz": (r["rate_hz"] >= 500, f"{r['rate_hz']:.0f} ticks/s "
                                        f"(real-time factor {r['rate_hz'] / 500:.2f})")}


def realtime_goals(session: LoopSession) -> dict[str, tuple[bool, str]]:
    """Runs at each of ``--rates`` (default: the params' rate and half of it), a goal each."""
    goals = {}
    for rate in session.args.rates or (session.base, session.base / 2):
        r = session.measure("realtime", rate)
        pace = "in real time" if r["time_scale"] == 1.0 else f"at {r['time_scale']:g}x real time"
        why = why_behind(r) if r["standing"] else ""
        goals[f"{rate:g} Hz {pace}, standing"] = (
            keeps_up(r), f"{r['rate_hz']:.0f} commands/s, {r['answered_fraction']:.0%} of sensor "
            f"samples answered, {'standing' if r['standing'] else 'FELL'} (CoM z {r['com_z_end']:.3f} m)"
            + (f"; {why}" if why else ""))
    return goals


def sustained_search(session: LoopSession) -> float | None:
    """``--sustained``: the highest physics rate from the params' down that keeps up (None: none does)."""
    candidates = physics_rates(physics_step(), session.base, SUSTAINED_MIN_HZ)
    sustained = highest_sustained(candidates, lambda hz: keeps_up(session.measure("realtime", hz)))
    session.figures["sustained_rate_hz"] = sustained or 0.0
    return sustained


def sustained_goal(session: LoopSession, sustained: float | None) -> dict[str, tuple[bool, str]]:
    figures, base, scale = session.figures, session.base, session.args.time_scale
    tried = sorted((r["control_rate_hz"] for k, r in figures.items() if k.startswith("realtime_")), reverse=True)
    pace = "real time" if scale == 1.0 else f"{scale:g}x real time"
    text = f"highest rate that keeps up: {sustained:g} Hz" if sustained else f"not even {min(tried):g} Hz keeps up"
    return {f"{base:g} Hz sustained in {pace}": (
        sustained is not None and sustained >= base,
        text + " (tried " + ", ".join(f"{hz:g}" for hz in tried) + " Hz)")}


def title(figures: dict, drives: str) -> str:
    """The table's heading: the loop, the drives, the machine reference and the real-time CPU layout."""
    layouts = [r["cpus"] for k, r in figures.items() if k.startswith("realtime")]   # the same in every run
    pinning = ("" if not layouts else "; real time unpinned" if not layouts[0] else
               "; real time pinned: " + ", ".join(f"{n} on CPU {','.join(map(str, c))}" for n, c in layouts[0].items()))
    return ("Control loop, 4 processes (sim_bridge → state_estimator → behavior beside wbc_controller); "
            f"{drives} drives; machine reference: QP tick {figures['reference_qp_tick_us']:.0f} µs{pinning}")


def in_process_figures() -> dict:
    """The machine reference and the in-process stage costs, printed; the JSON's entries for them."""
    reference = machine_reference_us()
    print(f"[bench loop] this machine: whole-body QP tick {reference:.0f} µs median in one process "
          f"(README's real-time figures: ~{README_REFERENCE_US:.0f} µs)", flush=True)
    stages = in_process_stages_us()
    print("[bench loop] in one process, median per call: "
          + ", ".join(f"{n} {us:.0f} µs" for n, us in stages.items()), flush=True)
    return {"reference_qp_tick_us": reference, "in_process_us": stages}


def run(args: argparse.Namespace) -> BenchResult:
    if args.rates:
        step = physics_step()
        try:
            args.rates = [physics_rate(hz, step) for hz in args.rates]
        except ValueError as exc:
            raise SystemExit(f"bench.py loop --rates: {exc}") from None
    session = LoopSession(args, int(os.environ.get("ROS_DOMAIN_ID", "42")),
                          float(load_params("sim_bridge")["control_rate_hz"]), in_process_figures())
    goals, sustained = {}, None
    for mode in args.modes:
        if mode == "lockstep":
            goals.update(lockstep_goal(session))
        elif args.sustained:
            sustained = sustained_search(session)
        else:
            goals.update(realtime_goals(session))
    if args.sustained and "realtime" in args.modes:
        goals.update(sustained_goal(session, sustained))
    drives = args.drive_mode or load_params("sim_bridge")["drive_mode"]
    session.figures["drive_mode"] = drives
    return BenchResult(title=title(session.figures, drives), columns=COLUMNS, rows=session.rows,
                       figures=session.figures, goals=goals)
