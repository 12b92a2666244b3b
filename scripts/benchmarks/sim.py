"""Benchmark ``sim``: real-time factor of the simulator core and of the node in real-time mode.

Real-time factor (RTF) = simulated seconds per wall-clock second. The core is stepped with
a fixed command (the gravity-compensation torques of the standing pose, hanging robot, no
feedback: the limbs slowly drift, which does not matter for throughput) for ``--sim-seconds``; every drive path is measured: ideal torques, SEA drive models fed
directly, and the full path (CAN host → virtual bus → drive endpoint → SEA drives). The
node is then run in ``mode: realtime`` as a separate process and its ``/clock`` is compared
with the wall clock (RTF 1 = keeps up). The core is also reported per CPU second of this
process (``RTF (CPU time)``), which does not depend on what else runs on a shared machine;
the goals are on the wall-clock RTF.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from benchmarks import BenchResult
from thor_wbc.params import REPO_ROOT
from thor_wbc.ros.runner import stop_processes

DESCRIPTION = "real-time factor of the MuJoCo sim core (ideal / SEA / SEA+CAN drives) and of the node"
GOAL_RTF_SEA = 2.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sim-seconds", type=float, default=10.0, help="simulated time per drive path")
    parser.add_argument("--node-seconds", type=float, default=5.0,
                        help="wall time of the real-time node run (0 = skip)")
    parser.add_argument("--domain-id", type=int, default=188, help="ROS_DOMAIN_ID of the node run")


def _core_rtf(drive_mode: str, transport: str, sim_seconds: float) -> tuple[float, float]:
    """(wall-clock RTF, CPU-time RTF) of the core; the second is robust to a shared machine."""
    from sim_bridge.core import SimCore, default_drive_params, default_params
    from thor_wbc.control.gravity_comp import GravityCompensator
    from thor_wbc.params import load_params

    p = default_params()
    p.update(fixed_base=True, drive_mode=drive_mode, sea_transport=transport)
    core = SimCore(p, default_drive_params() if drive_mode == "sea" else None)
    comp = GravityCompensator.from_params(load_params("gravity_comp"))
    s = core.sample
    c = comp.compute(s.q, s.imu_quat)
    cmd = core.decode(0, core.joint_names, c.effort, c.velocity, c.position, c.stiffness, c.damping, s.stamp_ns)
    periods = int(round(sim_seconds / core.period))
    core.step(cmd)
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(periods):
        core.step()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    core.close()
    return periods * core.period / wall, periods * core.period / cpu


def _node_rtf(seconds: float, domain_id: int, drive_mode: str) -> tuple[float, str]:
    """Run sim_bridge in real-time mode; return (sim s / wall s over the window, last diagnostic)."""
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock

    from thor_wbc.ros.qos import qos

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim_bridge.node", "--ros-args", "-r", "__node:=sim_bridge",
         "--params-file", str(REPO_ROOT / "params" / "sim_bridge.yaml"), "-p", "mode:=realtime",
         "-p", "fixed_base:=true", "-p", f"drive_mode:={drive_mode}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, start_new_session=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    node = rclpy.create_node("bench_sim_probe", context=ctx)
    clocks: list[tuple[float, float]] = []
    diag: list[str] = []
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(
        (time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)), qos("stream"))
    node.create_subscription(DiagnosticArray, "/drives/diagnostics", lambda m: diag.append(
        "; ".join(f"{kv.key}={kv.value}" for kv in m.status[0].values if kv.key in ("overruns", "bus_load_max"))),
        qos("status"))
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 60.0
        while not clocks and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        # the real-time clock starts with the first command: send one (safe damping), then none
        from thor_msgs.msg import JointCommand

        from thor_wbc.robot import JOINT_NAMES
        n = len(JOINT_NAMES)
        pub = node.create_publisher(JointCommand, "/joint_command", qos("stream"))
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        pub.publish(JointCommand(mode=JointCommand.MODE_DAMPING, joint_names=list(JOINT_NAMES), effort=[0.0] * n,
                                 velocity=[0.0] * n, position=[0.0] * n, stiffness=[0.0] * n, damping=[0.0] * n))
        while clocks[-1][1] == 0.0 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        start = len(clocks)
        end_at = time.monotonic() + seconds
        while time.monotonic() < end_at:
            ex.spin_once(timeout_sec=0.05)
        if len(clocks) - start < 2:
            return float("nan"), "no /clock received"
        (w0, s0), (w1, s1) = clocks[start], clocks[-1]
        return (s1 - s0) / (w1 - w0), diag[-1] if diag else ""
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        stop_processes([proc])


def run(args: argparse.Namespace) -> BenchResult:
    rows, figures = [], {}
    for drive_mode, transport, label in (("ideal", "can", "ideal"), ("sea", "direct", "sea_direct"),
                                         ("sea", "can", "sea_can")):
        rtf, rtf_cpu = _core_rtf(drive_mode, transport, args.sim_seconds)
        rows.append([f"core, {label}", args.sim_seconds, rtf, rtf_cpu, ""])
        figures[f"core_rtf_{label}"] = rtf
        figures[f"core_rtf_cpu_{label}"] = rtf_cpu
    if args.node_seconds > 0:
        for drive_mode in ("ideal", "sea"):
            rtf, diag = _node_rtf(args.node_seconds, args.domain_id, drive_mode)
            rows.append([f"node realtime, {drive_mode}", args.node_seconds, rtf, "", diag])
            figures[f"node_realtime_rtf_{drive_mode}"] = rtf
    goals = {
        "core RTF with SEA drives + CAN >= 2": (figures["core_rtf_sea_can"] >= GOAL_RTF_SEA,
                                                f"{figures['core_rtf_sea_can']:.2f}"),
        "core RTF with SEA drives (direct) >= 2": (figures["core_rtf_sea_direct"] >= GOAL_RTF_SEA,
                                                   f"{figures['core_rtf_sea_direct']:.2f}"),
    }
    return BenchResult("sim_bridge real-time factor (sim s / wall s)",
                       ["run", "seconds", "RTF", "RTF (CPU time)", "node diagnostics"], rows, figures, goals)
