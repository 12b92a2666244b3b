#!/usr/bin/env python3
"""The main job: run the stack in simulation, record a bag, report what happened.

    scripts/demo.py                     # default scenario, 10 s of sim time
    scripts/demo.py --sim-seconds 30 --out out/demo

Scenario ``hang`` (until the balance controller lands): the robot hangs from a fixed
base; sim_bridge (MuJoCo + drives), the state estimator, the planner and the
gravity-compensation controller run as separate processes in lockstep on sim time; every
topic is recorded into an MCAP bag; progress is printed while it runs.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from thor_wbc.params import PARAMS_DIR, REPO_ROOT
from thor_wbc.ros.env import apply_local_ros_defaults

SCENARIOS = {
    "hang": {"nodes": ("sim_bridge", "state_estimator", "planner", "gravity_comp"),
             "overrides": {"sim_bridge": {"fixed_base": "true"}}},
}


def render(out: Path) -> None:
    from thor_wbc.viz.video import VideoError, render_video

    print("[demo] rendering the video off-screen ...", flush=True)
    try:
        path = render_video(out / "bag", out / "run.mp4",
                            progress=lambda k, n: print(f"[demo]   frame {k}/{n}", flush=True) if k % 150 == 0 else None)
    except VideoError as exc:
        print(f"[demo] no video: {exc}", flush=True)
        return
    print(f"[demo] video: {path}", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", choices=sorted(SCENARIOS), default="hang")
    parser.add_argument("--sim-seconds", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=None, help="output folder (default out/demo-<time>)")
    parser.add_argument("--domain-id", type=int, default=None)
    parser.add_argument("--no-video", action="store_true", help="skip the off-screen MP4")
    args = parser.parse_args(argv)
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    env = apply_local_ros_defaults()
    domain = int(env["ROS_DOMAIN_ID"])
    out = args.out or REPO_ROOT / "out" / f"demo-{time.strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from thor_wbc.ros.bag import BagRecorder, loss_report
    from thor_wbc.ros.runner import ProcessSpec, RunnerError, StackRunner, default_command

    scenario = SCENARIOS[args.scenario]
    specs = [ProcessSpec(n, default_command(n), overrides=scenario["overrides"].get(n, {}))
             for n in scenario["nodes"]]
    runner = StackRunner(specs, sorted(PARAMS_DIR.glob("*.yaml")), out / "logs", domain)
    print(f"[demo] scenario '{args.scenario}': {', '.join(scenario['nodes'])} on ROS_DOMAIN_ID={domain}", flush=True)
    code = 0
    try:
        runner.start()
        runner.wait_ready()
        rclpy.init(args=[])
        node = rclpy.create_node("demo_recorder")
        node.set_parameters([Parameter("use_sim_time", value=True)])
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        sim_time = [0.0]
        node.create_subscription(Clock, "/clock", lambda m: sim_time.__setitem__(0, m.clock.sec + m.clock.nanosec * 1e-9), 10)
        recorder = BagRecorder(node, out / "bag")
        t_wall0, t_sim0, next_report, next_discover = time.monotonic(), None, 0.0, 0.0
        while True:
            now = time.monotonic()
            if now >= next_discover:
                recorder.discover()
                next_discover = now + 1.0
            executor.spin_once(timeout_sec=0.05)
            runner._raise_if_dead()
            if t_sim0 is None and sim_time[0] > 0:
                t_sim0 = sim_time[0]
            elapsed_sim = sim_time[0] - (t_sim0 or sim_time[0])
            if now >= next_report:
                rtf = elapsed_sim / max(1e-9, now - t_wall0)
                print(f"[demo] sim t = {elapsed_sim:6.2f} / {args.sim_seconds:.0f} s   real-time factor {rtf:4.2f}   "
                      f"{sum(c.received for c in recorder.counts.values())} messages recorded", flush=True)
                next_report = now + 2.0
            if elapsed_sim >= args.sim_seconds:
                break
        counts = recorder.close()
        table, lost = loss_report(counts)
        print(table)
        print(f"[demo] bag: {out / 'bag'} ({'no loss' if lost == 0 else f'{lost} messages LOST'})")
        print(f"[demo] node logs: {out / 'logs'}")
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        runner.stop()
        if not args.no_video:
            render(out)
    except RunnerError as exc:
        print(f"[demo] error: {exc}", file=sys.stderr)
        code = 1
    except KeyboardInterrupt:
        print("[demo] interrupted", file=sys.stderr)
        code = 130
    finally:
        runner.stop()
    print(f"[demo] {'done' if code == 0 else 'FAILED'}: stack stopped", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
