"""Judging real-time runs of ``bench.py loop``: did one keep up, why not, which of repeated runs counts.

A run is one :func:`benchmarks.loop.stack.measure` result (its figures dict) with the bench's
``control_rate_hz`` and ``time_scale`` filled in.
"""
from __future__ import annotations

from collections.abc import Sequence

KEEP_UP_RATE = 0.98
"""A real-time run keeps up: commands per wall second at least this fraction of the (scaled) rate ..."""
KEEP_UP_ANSWERED = 0.95
"""... and more than this fraction of the sensor samples answered, the robot still standing."""


def median_run(runs: Sequence[dict]) -> dict:
    """Of real-time runs, the median by fraction answered (of an even number, the better of the
    middle two), with every run's fraction as ``answered_runs``."""
    ordered = sorted(runs, key=lambda r: r["answered_fraction"])
    chosen = dict(ordered[len(ordered) // 2])
    chosen["answered_runs"] = [r["answered_fraction"] for r in runs]
    return chosen


def keeps_up(run: dict) -> bool:
    """Did the real-time ``run`` keep up, standing?

    At least :data:`KEEP_UP_RATE` of its control rate (times the time scale) in commands per wall
    second, more than :data:`KEEP_UP_ANSWERED` of the sensor samples answered, and the robot
    still standing at the end.
    """
    return (run["rate_hz"] >= KEEP_UP_RATE * run["control_rate_hz"] * run["time_scale"]
            and run["answered_fraction"] > KEEP_UP_ANSWERED and run["standing"])


def _where(node: str, cpus: dict[str, tuple[int, ...]]) -> str:
    """Where ``node`` ran: unpinned, or its CPUs and the nodes that shared them."""
    if node not in cpus:
        return "unpinned"
    others = sorted(n for n, c in cpus.items() if n != node and c == cpus[node])
    return f"on CPU {','.join(map(str, cpus[node]))}" + (f", shared with {', '.join(others)}" if others else "")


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
    if run["samples_per_s"] < KEEP_UP_RATE * rate:
        return (f"the simulator fell behind the wall clock ({run['samples_per_s']:.0f} of {rate:g} sensor "
                f"samples/s): its CPU is saturated ({_where('sim_bridge', cpus)}); try a lower --rates, "
                "--cpus NODE=CPUS to move a node off it, or --time-scale")
    core = run["core_ms"].get("wbc_controller")
    load = f", its core {core:.2f} ms per tick of a {1e3 / rate:.2f} ms period" if core else ""
    return (f"the chain answered {run['answered_fraction']:.0%} of the samples (the controller "
            f"{_where('wbc_controller', cpus)}{load}); try a lower --rates or --cpus NODE=CPUS")
