"""Bench ``can``: bus load and worst-case frame latency of the drive protocol.

For the whole robot (30 joints on the dual-axis drives of ``params/drives.yaml``, each on
its configured 1 Mbit/s classic CAN bus) and host control rates of 500 Hz and 1 kHz, every
bus carries per period one SETPOINT per drive (released together at the period start),
the drives' FEEDBACK_STATE (and every ``torque_feedback_divider``-th period the
FEEDBACK_TORQUE) released ``drive_response_delay_s`` after their setpoint arrived, plus
host and drive heartbeats. The frames of one heartbeat period are replayed through the
CAN arbitration model (:func:`thor_wbc.canbus.timing.arbitrate`, worst-case stuffing) and
the load is computed from the frame lengths (worst case and exact for real payloads).
"""
from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np

from benchmarks import BenchResult
from thor_wbc.canbus import protocol as p
from thor_wbc.canbus.layout import DriveLayout, drive_table
from thor_wbc.canbus.timing import arbitrate, frame_bits
from thor_wbc.params import PARAMS_DIR, load_params

DESCRIPTION = "CAN bus load and worst-case latency of the drive protocol at 500 Hz and 1 kHz"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--rates", type=float, nargs="+", default=[500.0, 1000.0], help="control rates (Hz)")
    parser.add_argument("--positions", action="store_true", help="also send SETPOINT_POSITION frames")
    parser.add_argument("--drives-per-bus", type=int, default=0,
                        help="re-pack the drive table (in order) onto buses of this many drives")


def _bus_frames(drives, rate, period_count, can_p, scaling, positions, rng):
    """Frames (release, msg, label, deadline) of one bus over ``period_count`` periods."""
    T = 1.0 / rate
    delay = float(can_p["drive_response_delay_s"])
    div = int(can_p["torque_feedback_divider"])
    hb_every = max(int(round(rate / float(can_p["heartbeat_hz"]))), 1)
    host, reply = [], []
    for k in range(period_count):
        t0 = k * T
        if k % hb_every == 0:
            host.append((t0, p.encode_host_heartbeat(k & 0xFF), "heartbeat", t0 + T))
        for d in drives:
            n = d.n_axes
            host.append((t0, p.encode_setpoint(d.node, rng.uniform(-100, 100, n), rng.uniform(-5, 5, n), scaling),
                         f"setpoint:{d.node}:{k}", t0 + T))
            if positions:
                host.append((t0, p.encode_position_setpoint(d.node, rng.uniform(-1, 1, n), scaling),
                             "position", t0 + T))
            msgs = [p.encode_feedback_state(d.node, rng.uniform(-1, 1, n), rng.uniform(-5, 5, n), scaling)]
            if (k + d.node) % div == 0:                  # staggered as in DriveEndpoint
                msgs.append(p.encode_feedback_torque(d.node, rng.uniform(-100, 100, n), [1] * n, scaling))
            if k == (d.node * hb_every) // (p.MAX_NODE + 1):
                msgs.append(p.encode_drive_heartbeat(d.node, [1] * n, 0, k))
            reply.append((f"setpoint:{d.node}:{k}", msgs, t0 + T))
    return host, reply, delay


def _simulate(host, reply, delay, bitrate):
    """Arbitrate host frames and the replies they trigger (fixed point on release times)."""
    finish = {label: release for release, _, label, _ in host}
    for _ in range(6):
        frames = list(host)
        for trigger, msgs, deadline in reply:
            for m in msgs:
                frames.append((finish[trigger] + delay, m, f"reply:{trigger}", deadline))
        timing = arbitrate(frames, bitrate)
        new = {f.label: f.finish for f in timing if f.label.startswith("setpoint")}
        if all(abs(new[k] - finish[k]) < 1e-12 for k in new):
            break
        finish.update(new)
    return timing


def run(args: argparse.Namespace) -> BenchResult:
    par = load_params("sim_bridge", PARAMS_DIR / "drives.yaml")
    can_p = par["can"]
    from thor_wbc.robot import JOINT_NAMES
    table = drive_table(can_p["drives"])
    if args.drives_per_bus > 0:
        table = [dict(d, bus=k // args.drives_per_bus) for k, d in enumerate(table)]
    layout = DriveLayout(table, JOINT_NAMES)
    scaling = p.Scaling.from_params(can_p["scaling"])
    bitrate = float(can_p["bitrate_bps"])
    rng = np.random.default_rng(0)
    rows, figures, worst_cycle = [], defaultdict(dict), {}
    for rate in args.rates:
        T = 1.0 / rate
        periods = int(round(rate / float(can_p["heartbeat_hz"])))   # one heartbeat period
        worst_cycle[rate] = 0.0
        for bus in range(layout.n_buses):
            drives = layout.on_bus(bus)
            host, reply, delay = _bus_frames(drives, rate, periods, can_p, scaling, args.positions, rng)
            timing = _simulate(host, reply, delay, bitrate)
            span = periods * T
            msgs = timing
            worst_bits = sum(frame_bits(m, True) for _, m, _, _ in host) + \
                sum(frame_bits(m, True) for _, ms, _ in reply for m in ms)
            exact_bits = sum(frame_bits(m) for _, m, _, _ in host) + \
                sum(frame_bits(m) for _, ms, _ in reply for m in ms)
            load_w, load_x = worst_bits / (bitrate * span), exact_bits / (bitrate * span)
            sp = [f for f in msgs if f.label.startswith("setpoint")]
            fb = [f for f in msgs if f.label.startswith("reply")]
            # cycle time: period start -> last reply of that period on the bus
            cyc = max(f.finish - (int(f.deadline / T + 1e-9) - 1) * T for f in fb) if fb else 0.0
            late = sum(f.late for f in msgs)
            worst_cycle[rate] = max(worst_cycle[rate], cyc)
            names = ",".join(d.name for d in drives)
            rows.append([f"{rate:g}", bus, names, 100 * load_w, 100 * load_x,
                         1e6 * max(f.latency for f in sp), 1e6 * cyc, late, len(msgs)])
            figures[f"{rate:g}"][f"bus{bus}"] = {"load_worst": load_w, "load_exact": load_x,
                                                 "setpoint_latency_us": 1e6 * max(f.latency for f in sp),
                                                 "cycle_us": 1e6 * cyc, "late_frames": late}
    goals = {}
    for rate in args.rates:
        loads = [figures[f"{rate:g}"][k]["load_worst"] for k in figures[f"{rate:g}"]]
        lates = sum(figures[f"{rate:g}"][k]["late_frames"] for k in figures[f"{rate:g}"])
        goals[f"{rate:g}Hz_fits"] = (max(loads) < 0.8 and lates == 0,
                                     f"max worst-case load {100 * max(loads):.1f} % (< 80 %), "
                                     f"{lates} late frames, worst cycle {1e6 * worst_cycle[rate]:.0f} µs "
                                     f"of {1e6 / rate:.0f} µs")
    return BenchResult(
        title=f"CAN protocol load, {layout.n_buses} buses x {bitrate / 1e6:g} Mbit/s classic CAN, "
              f"{len(layout.drives)} drives, 30 joints",
        columns=["rate Hz", "bus", "drives", "load worst %", "load exact %", "setpoint lat µs",
                 "cycle µs", "late", "frames"],
        rows=rows, figures=dict(figures), goals=goals)
