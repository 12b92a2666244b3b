"""Timing and CPU layout of a run: real time as one switch, rates, time scale, CPU pinning.

Pure functions of the run's options, used by :class:`thor_wbc.ros.runner.StackRunner` and
``scripts/run_stack.py`` (re-exported by :mod:`thor_wbc.ros.runner`).
"""
from __future__ import annotations

import math
import os
from collections.abc import Sequence


class RunnerError(RuntimeError):
    """The run could not be started or a node failed; the message says which and why."""



REALTIME_OVERRIDES: dict[str, dict[str, str]] = {
    "sim_bridge": {"mode": "realtime", "clock_period": "0.01", "ground_truth_period": "0.01"},
    "state_estimator": {"skip_stale": "true", "lockstep_inputs": "false", "odometry_period": "0.01",
                        "input_timeout": "0.03"},
    "behavior": {"skip_stale": "true", "step_period": "0.01", "hold_for_plan": "false"},
    "wbc_controller": {"skip_stale": "true", "wait_for_behavior": "false", "diagnostics_period": "0.01"},
}
"""Real time as one switch: the sim runs on the wall clock, and every node answers only the
newest sample. Without ``skip_stale`` a node slower than the sensor rate works through a
backlog: its latency grows without bound and the robot falls.

The rest saves CPU for the 500 Hz loop on 2 cores (``scripts/bench.py loop``); none of it changes
what a node computes from a sample, except that the estimator's Kalman input may be older:

* ``step_period`` 0.01 s: the behaviour (a supervisory state machine whose references are
  trajectories the controller samples by time) steps and answers at 100 Hz; the controller must
  not wait for it (``wait_for_behavior`` false), and the behaviour does not hold an answer until
  a replan has arrived (``hold_for_plan`` false): the new plan is taken when it comes.
* ``diagnostics_period`` 0.01 s: ``/wbc/diagnostics`` at 100 Hz (``/joint_command`` every tick).
  The estimator holds the last q̈_a as its Kalman input, so its ``input_timeout`` is raised from
  0.01 s to 0.03 s: the input's age (sample stamp minus the stamp the QP answered) is then up to
  ~30 ms at 500 Hz, and 0.01 s would drop the input for about a third of the samples.
* ``odometry_period`` 0.01 s: ``/state/odom`` at 100 Hz (``/state/robot`` every sample).
* ``clock_period`` 0.01 s: ``/clock`` at 100 Hz. Every node on sim time subscribes to it, and a
  received message costs a Python node ~0.2 ms of CPU, ~10 % of a CPU per node at 500 Hz. The stack's nodes
  compute from the samples' stamps; a node's own clock (log stamps, the planner's plan stamps)
  then lags sim time by up to 10 ms.
* ``ground_truth_period`` 0.01 s: ``/ground_truth/*`` (evaluation only: a bench's or a bag's
  reader) at 100 Hz; each costs the simulator a publish per sample.

The rates are in the topic contract (``interfaces.decimated``); the measurements behind each
choice are in docs/experiments/realtime.md."""


def check_time_scale(value: float) -> float:
    """``value`` as sim_bridge's ``realtime.time_scale`` (sim seconds per wall second).

    Raises:
        RunnerError: not in (0, 1] (NaN included).
    """
    if not 0.0 < value <= 1.0:
        raise RunnerError(f"time scale must be in (0, 1] sim seconds per wall second, got {value}")
    return float(value)


def timing_overrides(nodes: Sequence[str], realtime: bool = False, rate_hz: float | None = None,
                     time_scale: float | None = None) -> dict[str, dict[str, str]]:
    """Parameter overrides for real-time mode and/or another control rate, for ``nodes``.

    The control period appears in three nodes' parameters (sim_bridge ``control_rate_hz``,
    its CAN host's ``can.control_rate_hz``, the estimator's and controller's ``dt``); this
    keeps them consistent. ``time_scale`` (real time only) is sim_bridge's
    ``realtime.time_scale``: sim seconds per wall second.

    Raises:
        RunnerError: ``rate_hz`` not a positive finite number; ``time_scale`` outside (0, 1]
            or given without ``realtime``.
    """
    out: dict[str, dict[str, str]] = {}
    if realtime:
        for name, params in REALTIME_OVERRIDES.items():
            out.setdefault(name, {}).update(params)
    if time_scale is not None:
        if not realtime:
            raise RunnerError("a time scale applies to real-time mode only (add --realtime)")
        out.setdefault("sim_bridge", {})["realtime.time_scale"] = repr(check_time_scale(time_scale))
    if rate_hz is not None:
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise RunnerError(f"control rate must be a positive number of Hz, got {rate_hz}")
        rate = repr(float(rate_hz))
        out.setdefault("sim_bridge", {}).update({"control_rate_hz": rate, "can.control_rate_hz": rate})
        for name in ("state_estimator", "wbc_controller"):
            out.setdefault(name, {})["dt"] = repr(1.0 / float(rate_hz))
    return {n: p for n, p in out.items() if n in nodes}


REALTIME_CONTROL_CHAIN = ("state_estimator", "wbc_controller")
"""Real time on a machine with two or more CPUs: the loop's chain (sensor → estimate → command).
The controller, its costliest node (~0.8 ms of QP and glue per tick), gets the last CPU to itself;
with three or more CPUs the estimator gets the one before, with two it shares the first with
every other node (the simulator, the behaviour, a bench probe) (:func:`cpu_layout`), as on a
control computer whose real-time loop runs on isolated cores.

Why: on two CPUs the estimator and the controller together load one CPU beyond what it can
carry at 500 Hz, and the controller's tick is preempted mid-tick; with the estimator beside the
simulator and the behaviour, the controller's CPU carries the controller alone. Unpinned, the
processes preempt each other and the controller's tick up to doubles. With SEA drives over the CAN
bus the simulator's CPU is the limit instead. The runs: ``scripts/bench.py loop --modes realtime``
against ``--cpus state_estimator=1`` (the other layout) and ``--no-pin``, in
docs/experiments/realtime.md."""


def parse_cpu_list(text: str) -> frozenset[int]:
    """CPUs written as ``taskset -c`` does: ``"1"``, ``"0,2"``, ``"0-3"``, ``"0,2-3"``.

    Raises:
        RunnerError: not such a list.
    """
    cpus: set[int] = set()
    try:
        for part in text.split(","):
            first, _, last = part.strip().partition("-")
            lo, hi = int(first), int(last or first)
            if lo < 0 or hi < lo:
                raise ValueError
            cpus.update(range(lo, hi + 1))
    except ValueError:
        raise RunnerError(f"CPU list {text!r} is not like '1', '0,2' or '0-3'") from None
    return frozenset(cpus)


def parse_pins(items: list[str]) -> dict[str, frozenset[int]]:
    """``NODE=CPUS`` items (``run_stack.py --cpus``, ``bench.py loop --cpus``) → ``{node: cpus}``."""
    out: dict[str, frozenset[int]] = {}
    for item in items:
        name, sep, cpus = item.partition("=")
        if not sep or not name.strip() or not cpus.strip():
            raise RunnerError(f"--cpus expects NODE=CPUS (e.g. wbc_controller=1), got {item!r}")
        out[name.strip()] = parse_cpu_list(cpus)
    return out


def cpu_layout(nodes: Sequence[str], realtime: bool, pins: dict[str, frozenset[int]] | None = None,
               available: frozenset[int] | None = None) -> dict[str, frozenset[int]]:
    """CPUs of each node's process: the real-time default, then the explicit ``pins``.

    Lockstep: none (results do not depend on scheduling). Real time with two or more
    ``available`` CPUs (default: this process's affinity): the controller alone on the last CPU,
    with three or more the estimator alone on the one before (:data:`REALTIME_CONTROL_CHAIN`;
    without a controller, the estimator on the last), every other node on the remaining ones;
    nothing is pinned in a run without either of them. ``pins`` (``run_stack.py --cpus``) set
    or replace single nodes' CPUs.

    Raises:
        RunnerError: a pin names a node not in ``nodes`` or CPUs this machine does not offer.
    """
    if available is None:   # no affinity API (not Linux): nothing can be pinned
        available = frozenset(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else frozenset()
    cpus = frozenset(available)
    out: dict[str, frozenset[int]] = {}
    if realtime and len(cpus) >= 2 and any(n in nodes for n in REALTIME_CONTROL_CHAIN):
        ordered = sorted(cpus)
        isolated = [n for n in reversed(REALTIME_CONTROL_CHAIN) if n in nodes][: len(cpus) - 1]
        chain = {n: frozenset([ordered[-1 - k]]) for k, n in enumerate(isolated)}
        rest = cpus.difference(*chain.values())
        out = {n: chain.get(n, rest) for n in nodes}
    for name, want in (pins or {}).items():
        if name not in nodes:
            raise RunnerError(f"--cpus names {name!r}, which is not one of the nodes started ({', '.join(nodes)})")
        if not want or not want <= cpus:
            raise RunnerError(f"--cpus {name}: CPUs {sorted(want)} not all available here "
                              f"(this machine offers {sorted(cpus)})")
        out[name] = want
    return out
