"""One run of the full stack as processes for ``bench.py loop``, and its figures.

The four nodes run through :class:`thor_wbc.ros.runner.StackRunner` (lockstep, or real time
with ``runner.timing_overrides``) while a :class:`~benchmarks.loop.probe.LoopProbe` takes the
send times of each hop. Each node's latency is

    t_send(output for stamp k) − t_send(input for stamp k)

per :data:`NODE_HOPS`, and the whole loop sensor → command. Each node's count of skipped stale
samples and the mean wall time of its ROS-free core are read from the stats record it writes at
shutdown (:mod:`thor_wbc.ros.node_stats`; the runner has it written next to the node's log).
"""
from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from benchmarks.loop.probe import COMMAND, SENSOR, WARMUP_COMMANDS, LoopProbe, Window
from thor_wbc.params import PARAMS_DIR, REPO_ROOT
from thor_wbc.ros.node_stats import read_stats_record, section_mean_us

NODES = ("sim_bridge", "state_estimator", "behavior", "wbc_controller")


NODE_HOPS: tuple[tuple[str, str, str], ...] = (
    ("state_estimator", "/joint_states", "/state/robot"),
    ("behavior", "/state/robot", "/behavior/status"),
    ("wbc_controller", "/state/robot", "/joint_command"),
)
"""(node, input topic, output topic) of each node's latency, keyed by the sensor stamp. The
behaviour and the controller both take the estimate: in lockstep the controller ticks a sample
with the behaviour's answer to the previous one (``thor_wbc.controller.schedule``), in real time
with the newest references."""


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


def stack_specs(mode: str, rate_hz: float | None = None, time_scale: float = 1.0, pin: bool = True,
                pins: dict[str, frozenset[int]] | None = None, drive_mode: str | None = None):
    """The runner's process specs of the loop's nodes for ``mode``, and their CPUs.

    Real time: ``runner.timing_overrides`` at ``rate_hz`` (None: the params' rate) and
    ``time_scale``, the default CPU layout unless ``pin`` is false, ``pins`` replacing parts of
    it. ``drive_mode`` (None: the params') overrides sim_bridge's.

    Returns:
        ``(specs, cpus)``: a list of :class:`~thor_wbc.ros.runner.ProcessSpec`, ``{node: CPUs}``.
    """
    from thor_wbc.ros.runner import ProcessSpec, cpu_layout, default_command, timing_overrides

    realtime = mode == "realtime"
    overrides = timing_overrides(NODES, realtime=realtime, rate_hz=rate_hz,
                                 time_scale=time_scale if realtime else None)
    if drive_mode is not None:
        overrides.setdefault("sim_bridge", {})["drive_mode"] = drive_mode
    cpus = cpu_layout(NODES, realtime and pin, pins if realtime else None)
    specs = [ProcessSpec(n, default_command(n), overrides=overrides.get(n, {}), cpus=cpus.get(n)) for n in NODES]
    return specs, cpus


def node_figures(log_dir: Path, names: Iterable[str]) -> tuple[dict[str, int | None], dict[str, float | None]]:
    """Each node's skipped stale samples and mean core wall time [ms] per answered sample, from the
    stats record it wrote into ``log_dir`` at shutdown (None where it wrote none, or has no core)."""
    skipped, core_ms = {}, {}
    for name in names:
        record = read_stats_record(log_dir, name)
        core = section_mean_us(record, "core")
        skipped[name] = None if record is None else int(record["skipped"])
        core_ms[name] = None if core is None else core * 1e-3
    return skipped, core_ms


def run_stack(specs: list, seconds: float, domain: int, log_dir: Path) -> tuple[LoopProbe, Window]:
    """Start the nodes of ``specs``, probe them for ``seconds`` of wall time, stop them (their logs and
    stats records in ``log_dir``); the probe (closed, its figures kept) and the measured window."""
    from thor_wbc.ros.runner import StackRunner

    runner = StackRunner(specs, sorted(PARAMS_DIR.glob("*.yaml")), log_dir, domain, say=lambda *_: None)
    probe = None
    try:
        runner.start()
        runner.wait_ready()
        probe = LoopProbe(domain)
        window = probe.watch(seconds, runner.check)
    finally:
        if probe is not None:
            probe.close()
        runner.stop()
    return probe, window


def window_figures(probe: LoopProbe, window: Window) -> dict:
    """Command rate, samples answered, span and true CoM height of one run."""
    sensor, command = probe.sent[SENSOR], probe.sent[COMMAND]
    stamps = sorted(set(sensor) & set(command))[WARMUP_COMMANDS:]
    n_samples, n_answered = (window_counts(sensor, command, *window.sensor_ns)
                             if len(window.sensor_ns) == 2 else (0, 0))
    wall = window.wall
    z = np.array(probe.com_z or [np.nan])
    return {"commands": window.commands, "rate_hz": window.commands / wall if wall > 0 else 0.0,
            "com_z_start": float(z[0]), "com_z_min": float(np.min(z)), "com_z_end": float(z[-1]),
            "sim_seconds": (stamps[-1] - stamps[0]) * 1e-9 if len(stamps) > 1 else 0.0,
            "answered_fraction": n_answered / max(1, n_samples),
            "samples_per_s": n_samples / wall if wall > 0 else 0.0}


def latency_figures(sent: dict[str, dict[int, int]]) -> dict[str, dict[str, float]]:
    """Median and p99 latency [ms] of each node's hop (:data:`NODE_HOPS`) and of the whole loop."""
    stamps = sorted(set(sent[SENSOR]) & set(sent[COMMAND]))[WARMUP_COMMANDS:]
    out = {}
    for name, a, b in (*NODE_HOPS, ("loop", SENSOR, COMMAND)):
        v = np.array([sent[b][s] - sent[a][s] for s in stamps if s in sent[a] and s in sent[b]]) * 1e-6
        out[name] = {"median_ms": float(np.median(v)) if len(v) else math.nan,
                     "p99_ms": float(np.percentile(v, 99)) if len(v) else math.nan}
    return out


def keep_logs(log_dir: Path, mode: str) -> Path:
    """Copy the node logs (and records) of a run into ``out/``, where they outlive the run."""
    kept = REPO_ROOT / "out" / f"bench-loop-{mode}-{time.strftime('%Y%m%d-%H%M%S')}"
    shutil.copytree(log_dir, kept)
    print(f"[bench loop] the robot fell; node logs kept in {kept}", flush=True)
    return kept


def measure(mode: str, seconds: float, domain: int, rate_hz: float | None = None, time_scale: float = 1.0,
            pin: bool = True, pins: dict[str, frozenset[int]] | None = None, drive_mode: str | None = None) -> dict:
    """One run of ``seconds`` in ``mode`` ("lockstep" or "realtime"; the rest as :func:`stack_specs`)
    on ROS domain ``domain``: its figures (the bench's JSON of one run)."""
    specs, cpus = stack_specs(mode, rate_hz, time_scale, pin, pins, drive_mode)
    own_cpus = os.sched_getaffinity(0)
    if "sim_bridge" in cpus:   # the probe is one more busy process: keep it off the controller's CPU too
        os.sched_setaffinity(0, cpus["sim_bridge"])
    try:
        with tempfile.TemporaryDirectory(prefix="bench_loop_") as tmp:
            probe, window = run_stack(specs, seconds, domain, Path(tmp))
            skipped, core_ms = node_figures(Path(tmp), NODES)
            if not probe.standing:   # keep the node logs of a run that fell: they say why
                keep_logs(Path(tmp), mode)
    finally:
        os.sched_setaffinity(0, own_cpus)
    return {"mode": mode, "control_rate_hz": rate_hz, **window_figures(probe, window), "standing": probe.standing,
            "skipped": skipped, "core_ms": core_ms, "cpus": {n: sorted(c) for n, c in cpus.items()},
            **latency_figures(probe.sent)}
