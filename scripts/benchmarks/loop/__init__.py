"""``bench.py loop``: achieved control rate and per-node latency of the full stack.

All nodes run as separate processes (sim_bridge, state_estimator, behavior, wbc_controller)
through the runner, in lockstep and in real-time mode. A probe subscribes to each hop of the
loop and takes the publishers' own send times (DDS source timestamps, one clock for all
processes on this machine: when the probe takes a message does not matter, so it takes them
every ``PROBE_POLL_S`` instead of waking for each), so each node's latency is

    t_send(output for stamp k) − t_send(input for stamp k)

sensor stamp → estimate (state_estimator), → behaviour status (behavior), → joint command
(wbc_controller: from the behaviour status in lockstep, where it waits for that answer, from the
estimate in real time, where it does not), and the whole loop sensor → command. The control rate
is commands per wall second, and the fraction answered is commands per sensor sample, both
counted in the same window (from the 20th command on: start-up is left out). The probe
subscribes raw and reads only the stamps from the CDR bytes (woken for every message, it took
~20 % of the simulator's CPU at 500 Hz). Each node's count of skipped stale samples (real time:
a newer one was already queued) and the mean wall time of its ROS-free core per answered sample
(``core ms``: the compute; the rest of a hop is messaging and waiting for a CPU) are read from
its shutdown log line. Real time runs with ``runner.timing_overrides`` (what ``run_stack.py
--realtime --rate-hz R`` sets), at each rate of ``--rates``; the true CoM height
(``/ground_truth/com``, evaluation only) tells whether the robot was still standing at the end.
Goal: a 500 Hz loop that keeps up with real time. ``--sustained`` answers the question the other
way round: the highest control rate that keeps up on this machine, searched by bisection over
the rates the physics step allows (:func:`physics_rates`, :func:`highest_sustained`). Real-time
runs minutes apart on a shared machine differ by up to 20 points answered: ``--repeat N`` runs
each rate N times and judges the median run (:func:`median_run`).

Before the stack runs, each stage's own cost is timed with no ROS in between
(:func:`in_process_stages_us`: simulator, estimator, behaviour and controller as function calls,
``ClosedLoop``), printed and put in the JSON as ``in_process_us``.

Real-time figures depend on the machine, so the bench first times the whole-body QP tick in
this one process (``bench.py wbc``'s 8-contact case, 200 ticks) and reports it with them:
the README's figures came from a machine where that tick took ~465 µs. On a slower machine
``--time-scale`` runs the same loop slowed down (sim_bridge ``realtime.time_scale``).
"""
from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from thor_wbc.bench import BenchResult
from thor_wbc.params import PARAMS_DIR, REPO_ROOT, load_params

DESCRIPTION = "full stack as processes: control rate and per-node latency, lockstep and real time (goal 500 Hz)"
NODES = ("sim_bridge", "state_estimator", "behavior", "wbc_controller")
HOPS = (("/joint_states", "header"), ("/state/robot", "sensor_stamp"), ("/behavior/status", "sensor_stamp"),
        ("/joint_command", "sensor_stamp"))
STANDING_COM_FRACTION = 0.85
"""Still standing at the end: true CoM height above this fraction of its start (0.908 m)."""
REFERENCE_TICKS = 200
"""Whole-body QP ticks timed in this process as the machine's speed reference."""
README_REFERENCE_US = 465.0
"""That reference on the machine where the README's real-time figures were measured."""
PROBE_POLL_S = 0.02
"""The probe takes what is queued this often (its readers keep 0.5 s at 500 Hz)."""
SUSTAINED_MIN_HZ = 100.0
"""``--sustained`` searches the control rates from the params' rate down to this one."""
KEEP_UP_RATE = 0.98
"""A real-time run keeps up: commands per wall second at least this fraction of the (scaled) rate ..."""
KEEP_UP_ANSWERED = 0.95
"""... and more than this fraction of the sensor samples answered, the robot still standing."""
_STATS = re.compile(r"answered (\d+) samples, skipped (\d+) stale")
_CORE = re.compile(r"[:,] core (\d+) us x\d+")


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


def median_run(runs: Sequence[dict]) -> dict:
    """Of real-time runs (:func:`_measure`'s figures), the median by fraction answered (of an even
    number, the better of the middle two), with every run's fraction as ``answered_runs``."""
    ordered = sorted(runs, key=lambda r: r["answered_fraction"])
    chosen = dict(ordered[len(ordered) // 2])
    chosen["answered_runs"] = [r["answered_fraction"] for r in runs]
    return chosen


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


def _measure(mode: str, seconds: float, domain: int, rate_hz: float | None = None,
             time_scale: float = 1.0, pin: bool = True,
             pins: dict[str, frozenset[int]] | None = None, drive_mode: str | None = None) -> dict:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    from thor_msgs.msg import BehaviorStatus, JointCommand, RobotState

    from thor_wbc.ros.queues import take_queued
    from thor_wbc.ros.convert import cdr_stamp_ns
    from thor_wbc.ros.qos import qos
    from thor_wbc.ros.runner import ProcessSpec, StackRunner, cpu_layout, default_command, timing_overrides

    realtime = mode == "realtime"
    overrides = timing_overrides(NODES, realtime=realtime, rate_hz=rate_hz,
                                 time_scale=time_scale if realtime else None)
    if drive_mode is not None:
        overrides.setdefault("sim_bridge", {})["drive_mode"] = drive_mode
    cpus = cpu_layout(NODES, realtime and pin, pins if realtime else None)
    specs = [ProcessSpec(n, default_command(n), overrides=overrides.get(n, {}), cpus=cpus.get(n)) for n in NODES]
    own_cpus = os.sched_getaffinity(0)
    if "sim_bridge" in cpus:   # this probe is one more busy process: keep it off the controller's CPU too
        os.sched_setaffinity(0, cpus["sim_bridge"])
    with tempfile.TemporaryDirectory(prefix="bench_loop_") as tmp:
        runner = StackRunner(specs, sorted(PARAMS_DIR.glob("*.yaml")), Path(tmp), domain, say=lambda *_: None)
        sent: dict[str, dict[int, int]] = {t: {} for t, _ in HOPS}
        com_z: list[float] = []   # true CoM height (evaluation only)
        try:
            runner.start()
            runner.wait_ready()
            os.environ["ROS_DOMAIN_ID"] = str(domain)
            context = rclpy.Context()
            rclpy.init(context=context, args=[])
            node = rclpy.create_node("bench_loop_probe", context=context)   # never spun: polled
            types = {"/joint_states": JointState, "/state/robot": RobotState, "/behavior/status": BehaviorStatus,
                     "/joint_command": JointCommand}
            # best effort: the writers need not wait for or resend to the probe (reliable writers
            # deliver to it all the same on this host); depth as the stream profile
            probe_qos = QoSProfile(depth=qos("stream").depth, reliability=ReliabilityPolicy.BEST_EFFORT)
            hops = [(node.create_subscription(types[topic], topic, lambda _: None, probe_qos, raw=True),
                     sent[topic], field) for topic, field in HOPS]
            com_sub = node.create_subscription(PointStamped, "/ground_truth/com", lambda _: None, probe_qos)

            def take() -> None:
                for sub, table, field in hops:
                    for data, info in take_queued(sub, with_info=True):
                        table.setdefault(cdr_stamp_ns(data, field), info["source_timestamp"])
                com_z.extend(m.point.z for m in take_queued(com_sub))

            t_end = time.monotonic() + seconds
            t_start = None
            n_start = 0
            window_ns: list[int] = []       # newest sensor stamp at the window's start and end
            while time.monotonic() < t_end:
                time.sleep(PROBE_POLL_S)
                take()
                runner.check()
                if t_start is None and len(sent["/joint_command"]) > 20 and sent["/joint_states"]:
                    # the window starts here (start-up left out)
                    t_start, n_start = time.monotonic(), len(sent["/joint_command"])
                    window_ns = [max(sent["/joint_states"])]
            wall = time.monotonic() - (t_start or time.monotonic())
            n_cmd = len(sent["/joint_command"]) - n_start
            if window_ns:
                window_ns.append(max(sent["/joint_states"]))
            node.destroy_node()
            rclpy.try_shutdown(context=context)
        finally:
            runner.stop()
            os.sched_setaffinity(0, own_cpus)
        skipped, core_ms = {}, {}
        for spec in specs:
            text = spec.log_path.read_text(errors="replace") if spec.log_path.exists() else ""
            found, core = _STATS.findall(text), _CORE.findall(text)
            skipped[spec.name] = int(found[-1][1]) if found else None
            core_ms[spec.name] = int(core[-1]) * 1e-3 if core else None
        z = np.array(com_z or [np.nan])
        standing = bool(z[-1] > STANDING_COM_FRACTION * z[0])
        if not standing:   # keep the node logs of a run that fell: they say why
            kept = REPO_ROOT / "out" / f"bench-loop-{mode}-{time.strftime('%Y%m%d-%H%M%S')}"
            shutil.copytree(tmp, kept)
            print(f"[bench loop] the robot fell; node logs kept in {kept}", flush=True)
    stamps = sorted(set(sent["/joint_states"]) & set(sent["/joint_command"]))[20:]
    n_samples, n_answered = (window_counts(sent["/joint_states"], sent["/joint_command"], *window_ns)
                             if len(window_ns) == 2 else (0, 0))
    def lat(a: str, b: str) -> np.ndarray:
        return np.array([sent[b][s] - sent[a][s] for s in stamps if s in sent[a] and s in sent[b]]) * 1e-6
    sim_span = (stamps[-1] - stamps[0]) * 1e-9 if len(stamps) > 1 else 0.0
    out = {"mode": mode, "control_rate_hz": rate_hz, "commands": n_cmd, "rate_hz": n_cmd / wall if wall > 0 else 0.0,
           "com_z_start": float(z[0]), "com_z_min": float(np.min(z)), "com_z_end": float(z[-1]),
           "standing": standing,
           "sim_seconds": sim_span, "answered_fraction": n_answered / max(1, n_samples),
           "samples_per_s": n_samples / wall if wall > 0 else 0.0,
           "skipped": skipped, "core_ms": core_ms,
           "cpus": {n: sorted(c) for n, c in cpus.items()}}
    for name, a, b in (*node_hops(realtime), ("loop", "/joint_states", "/joint_command")):
        v = lat(a, b)
        out[name] = {"median_ms": float(np.median(v)) if len(v) else float("nan"),
                     "p99_ms": float(np.percentile(v, 99)) if len(v) else float("nan")}
    return out


def node_hops(realtime: bool) -> tuple[tuple[str, str, str], ...]:
    """(node, input topic, output topic) of each node's latency, keyed by the sensor stamp.

    The controller's input is the behaviour's answer where it waits for it (lockstep), else the
    estimate (real time: ``wait_for_behavior`` false in ``runner.REALTIME_OVERRIDES``; the
    behaviour answers only at 100 Hz, and often after the command of the same sample).
    """
    from thor_wbc.ros.runner import REALTIME_OVERRIDES
    waits = not realtime or REALTIME_OVERRIDES["wbc_controller"].get("wait_for_behavior") != "false"
    return (("state_estimator", "/joint_states", "/state/robot"),
            ("behavior", "/state/robot", "/behavior/status"),
            ("wbc_controller", "/behavior/status" if waits else "/state/robot", "/joint_command"))


def window_counts(sensor_ns: Iterable[int], command_ns: Iterable[int], first: int, last: int) -> tuple[int, int]:
    """Sensor samples with a stamp in (``first``, ``last``] [ns], and how many of them a command answered.

    The samples are counted from the stamps' span and period (sim time: exact even where the
    probe lost sensor messages, which a best-effort reader may); the answered ones are the
    commands whose sensor stamp lies in the window.
    """
    stamps = sorted(sensor_ns)
    if len(stamps) < 2 or last <= first:
        return 0, 0
    period = float(np.median(np.diff(stamps)))
    return round((last - first) / period), sum(1 for s in command_ns if first < s <= last)


def keeps_up(run: dict) -> bool:
    """Did the real-time ``run`` (:func:`_measure`'s figures) keep up, standing?

    At least :data:`KEEP_UP_RATE` of its control rate (times the time scale) in commands per wall
    second, more than :data:`KEEP_UP_ANSWERED` of the sensor samples answered, and the robot
    still standing at the end.
    """
    return (run["rate_hz"] >= KEEP_UP_RATE * run["control_rate_hz"] * run["time_scale"]
            and run["answered_fraction"] > KEEP_UP_ANSWERED and run["standing"])


def why_behind(run: dict) -> str:
    """Why a real-time ``run`` that did not :func:`keep up <keeps_up>` fell short, and what to try ("" when
    it kept up): the simulator behind the wall clock (its CPU is saturated), or the control chain
    not answering every sample, naming the nodes that share the CPU of the one at fault."""
    if keeps_up(run):
        return ""
    if not run["standing"]:
        return "the robot fell (the node logs are kept, see above)"
    rate = run["control_rate_hz"] * run["time_scale"]
    cpus = {n: tuple(c) for n, c in run["cpus"].items()}

    def where(node: str) -> str:
        if node not in cpus:
            return "unpinned"
        others = sorted(n for n, c in cpus.items() if n != node and c == cpus[node])
        return f"on CPU {','.join(map(str, cpus[node]))}" + (f", shared with {', '.join(others)}" if others else "")

    if run["samples_per_s"] < KEEP_UP_RATE * rate:
        return (f"the simulator fell behind the wall clock ({run['samples_per_s']:.0f} of {rate:g} sensor "
                f"samples/s): its CPU is saturated ({where('sim_bridge')}); try a lower --rates, "
                "--cpus NODE=CPUS to move a node off it, or --time-scale")
    core = run["core_ms"].get("wbc_controller")
    load = f", its core {core:.2f} ms per tick of a {1e3 / rate:.2f} ms period" if core else ""
    return (f"the chain answered {run['answered_fraction']:.0%} of the samples (the controller "
            f"{where('wbc_controller')}{load}); try a lower --rates or --cpus NODE=CPUS")


def physics_rates(timestep: float, high_hz: float, low_hz: float) -> list[float]:
    """The control rates [Hz] a physics step of ``timestep`` [s] allows, from ``high_hz`` down to ``low_hz``.

    sim_bridge needs a control period of a whole number k of physics steps: the rates are
    1 / (k ``timestep``), highest first (2 kHz physics: 500, 400, 333.3, 285.7, 250, ... Hz).
    """
    k_first = max(1, math.ceil(1.0 / (high_hz * timestep) - 1e-9))
    k_last = math.floor(1.0 / (low_hz * timestep) + 1e-9)
    return [1.0 / (k * timestep) for k in range(k_first, k_last + 1)]


RATE_SNAP = 0.01
"""``--rates`` within this fraction of a rate the physics step allows means that rate (333.3 → 2000/6)."""


def physics_rate(rate_hz: float, timestep: float) -> float:
    """The rate :func:`physics_rates` allows nearest to ``rate_hz``, if within :data:`RATE_SNAP` of it.

    Raises:
        ValueError: no such rate near ``rate_hz`` (the message names the nearest ones).
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"control rate {rate_hz:g} Hz: must be a positive number")
    k = max(1, round(1.0 / (rate_hz * timestep)))
    exact = 1.0 / (k * timestep)
    if abs(exact - rate_hz) > RATE_SNAP * rate_hz:
        near = sorted({1.0 / (j * timestep) for j in (k - 1, k, k + 1) if j >= 1}, reverse=True)
        raise ValueError(f"control rate {rate_hz:g} Hz is not a whole number of {timestep * 1e3:g} ms physics "
                         f"steps; rates near it: {', '.join(f'{hz:g}' for hz in near)} Hz")
    return exact


def highest_sustained(rates: Sequence[float], sustained: Callable[[float], bool]) -> float | None:
    """The highest of ``rates`` (highest first) at which ``sustained(rate)`` holds; None if at none.

    The highest rate is tried first (the goal; one run when it keeps up), then the rest by
    bisection, taking a rate that keeps up to mean that every lower one does too: ~log2 of the
    number of rates runs, each one ``sustained`` call.
    """
    if not rates:
        return None
    if sustained(rates[0]):
        return rates[0]
    lo, hi = 1, len(rates)            # rates[:lo] fail; rates[hi:] keep up (assumed, or measured)
    while lo < hi:
        mid = (lo + hi) // 2
        if sustained(rates[mid]):
            hi = mid
        else:
            lo = mid + 1
    return rates[lo] if lo < len(rates) else None


def physics_step() -> float:
    """sim_bridge's physics time step [s] (the MuJoCo model's ``opt.timestep``)."""
    from sim_bridge.model import ModelOptions, build_model
    return float(build_model(ModelOptions()).model.opt.timestep)


def machine_reference_us() -> float:
    """Median whole-body QP tick [µs] in this process, 8 contacts (``bench.py wbc``'s case)."""
    from thor_wbc.bench.wbc import run_case
    return run_case(8, REFERENCE_TICKS, warmup=20)["median_us"]


IN_PROCESS_SECONDS = 2.0
"""Sim time of the in-process stage timing (after 0.5 s of settling)."""


def in_process_stages_us(seconds: float = IN_PROCESS_SECONDS) -> dict[str, float]:
    """Median wall time per call [µs] of each stage of the loop with no ROS in between.

    ``ClosedLoop("ideal")`` (the same cores as the four nodes, as function calls) stands for
    ``seconds`` of sim time at the params' rate; every tick runs all four stages. What a node
    adds to its stage in the ROS graph is messaging and waiting for a CPU.
    """
    from sim_bridge.closed_loop import ClosedLoop

    loop = ClosedLoop("ideal")
    loop.run(0.5)
    stages = {"sim_bridge": (loop.sim, "step"), "state_estimator": (loop.estimator, "step"),
              "behavior": (loop.behavior, "step"), "wbc_controller": (loop.controller, "tick")}
    times: dict[str, list[int]] = {name: [] for name in stages}
    for name, (obj, method) in stages.items():
        inner = getattr(obj, method)

        def timed(*args, _inner=inner, _out=times[name], **kwargs):
            t0 = time.perf_counter_ns()
            result = _inner(*args, **kwargs)
            _out.append(time.perf_counter_ns() - t0)
            return result
        setattr(obj, method, timed)    # this loop's instances only
    try:
        loop.run(seconds)
    finally:
        loop.close()
    return {name: float(np.median(v)) * 1e-3 for name, v in times.items()}


def run(args: argparse.Namespace) -> BenchResult:
    pins = dict(item for pin in args.cpus for item in pin.items())
    if args.rates:
        step = physics_step()
        try:
            args.rates = [physics_rate(hz, step) for hz in args.rates]
        except ValueError as exc:
            raise SystemExit(f"bench.py loop --rates: {exc}") from None
    domain = int(os.environ.get("ROS_DOMAIN_ID", "42"))
    reference = machine_reference_us()
    print(f"[bench loop] this machine: whole-body QP tick {reference:.0f} µs median in one process "
          f"(README's real-time figures: ~{README_REFERENCE_US:.0f} µs)", flush=True)
    stages = in_process_stages_us()
    print("[bench loop] in one process, median per call: "
          + ", ".join(f"{n} {us:.0f} µs" for n, us in stages.items()), flush=True)
    rows, figures = [], {"reference_qp_tick_us": reference, "in_process_us": stages}
    base = float(load_params("sim_bridge")["control_rate_hz"])            # rate None: the params' rate

    def measure(mode: str, rate: float | None) -> dict:
        """One run of ``args.seconds`` (real time: the median of ``--repeat`` runs): its figures, and its rows."""
        key = mode if rate is None else f"realtime_{rate:g}hz"
        repeat = args.repeat if mode == "realtime" else 1
        runs = []
        for k in range(repeat):
            print(f"[bench loop] {mode} at {rate or base:g} Hz: starting the stack and measuring {args.seconds:.0f} s"
                  + (f" (run {k + 1} of {repeat})" if repeat > 1 else "") + " ...", flush=True)
            runs.append(_measure(mode, args.seconds, domain, rate, args.time_scale, pin=not args.no_pin,
                                 pins=pins, drive_mode=args.drive_mode))
        r = figures[key] = median_run(runs) if mode == "realtime" else runs[0]
        r["time_scale"] = args.time_scale if mode == "realtime" else 1.0
        rate = r["control_rate_hz"] = rate or base
        for name in ("state_estimator", "behavior", "wbc_controller", "loop"):
            skipped, core = r["skipped"].get(name), r["core_ms"].get(name)
            last = name == "loop"
            rows.append([mode, f"{rate:g}", name, "" if core is None else f"{core:.2f}",
                         r[name]["median_ms"], r[name]["p99_ms"],
                         f"{r['rate_hz']:.0f}" if last else "",
                         f"{r['answered_fraction']:.2f}" if last and mode == "realtime" else "",
                         "" if skipped is None else str(skipped),
                         f"{r['com_z_min']:.3f}/{r['com_z_end']:.3f}" if last else ""])
        if mode == "realtime":
            print(f"[bench loop]   {rate:g} Hz {'keeps up' if keeps_up(r) else 'does not keep up'}: "
                  f"{r['rate_hz']:.0f} commands/s for {r['samples_per_s']:.0f} sensor samples/s "
                  f"({r['answered_fraction']:.0%} answered"
                  + (f"; median of {', '.join(f'{a:.0%}' for a in r['answered_runs'])}" if repeat > 1 else "")
                  + ")" + (f": {why}" if (why := why_behind(r)) else ""), flush=True)
        return r

    goals = {}
    sustained = None
    for mode in args.modes:
        if mode == "lockstep":
            r = measure(mode, None)
            goals["lockstep loop >= 500 Hz"] = (r["rate_hz"] >= 500, f"{r['rate_hz']:.0f} ticks/s "
                                                f"(real-time factor {r['rate_hz'] / 500:.2f})")
        elif args.sustained:
            candidates = physics_rates(physics_step(), base, SUSTAINED_MIN_HZ)
            sustained = highest_sustained(candidates, lambda hz: keeps_up(measure(mode, hz)))
            figures["sustained_rate_hz"] = sustained or 0.0
        else:
            for rate in args.rates or (base, base / 2):
                r = measure(mode, rate)
                pace = "in real time" if r["time_scale"] == 1.0 else f"at {r['time_scale']:g}x real time"
                goals[f"{rate:g} Hz {pace}, standing"] = (
                    keeps_up(r), f"{r['rate_hz']:.0f} commands/s, {r['answered_fraction']:.0%} of sensor "
                    f"samples answered, {'standing' if r['standing'] else 'FELL'} (CoM z {r['com_z_end']:.3f} m)"
                    + (f"; {why}" if r["standing"] and (why := why_behind(r)) else ""))
    if args.sustained and "realtime" in args.modes:
        tried = sorted((r["control_rate_hz"] for k, r in figures.items() if k.startswith("realtime_")), reverse=True)
        pace = "real time" if args.time_scale == 1.0 else f"{args.time_scale:g}x real time"
        goals[f"{base:g} Hz sustained in {pace}"] = (
            sustained is not None and sustained >= base,
            (f"highest rate that keeps up: {sustained:g} Hz" if sustained else
             f"not even {min(tried):g} Hz keeps up") + " (tried " + ", ".join(f"{hz:g}" for hz in tried) + " Hz)")
    layouts = [r["cpus"] for k, r in figures.items() if k.startswith("realtime")]   # the same in every run
    pinning = ("" if not layouts else "; real time unpinned" if not layouts[0] else
               "; real time pinned: " + ", ".join(f"{n} on CPU {','.join(map(str, c))}" for n, c in layouts[0].items()))
    drives = args.drive_mode or load_params("sim_bridge")["drive_mode"]
    figures["drive_mode"] = drives
    return BenchResult(title=("Control loop, 4 processes (sim_bridge → state_estimator → behavior → wbc_controller); "
                              f"{drives} drives; machine reference: QP tick {reference:.0f} µs{pinning}"),
                       columns=["mode", "rate", "hop", "core ms", "median ms", "p99 ms", "cmd/s", "answered", "skipped",
                                "CoM z min/end"],
                       rows=rows, figures=figures, goals=goals)
