#!/usr/bin/env python3
"""Record topics into a rosbag2 MCAP bag; report per-topic loss at the end.

    scripts/record_bag.py -o out/bags/run1                 # every topic, until Ctrl-C
    scripts/record_bag.py -o out/bags/run1 /joint_states /imu --duration 10

Uses sim time stamps when the graph publishes /clock. Exit code 4 when a loss was proven.
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import signal
import sys
import time
from pathlib import Path

from thor_wbc.ros.env import apply_local_ros_defaults


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("topics", nargs="*", help="topics to record (default: all)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="bag directory to create")
    parser.add_argument("--duration", type=float, default=None, help="wall seconds to record")
    parser.add_argument("--sim-time", choices=("auto", "on", "off"), default="auto",
                        help="stamp with /clock time (auto: when /clock is on the graph)")
    args = parser.parse_args(argv)
    if args.output.exists():
        print(f"[record] error: {args.output} exists; choose a new bag directory", file=sys.stderr)
        return 2
    apply_local_ros_defaults()
    import rclpy
    from rclpy.parameter import Parameter

    from thor_wbc.ros.executor import LeanExecutor
    from thor_wbc.ros.bag import BagRecorder, loss_report, loss_summary

    rclpy.init(args=[])
    node = rclpy.create_node("bag_recorder")
    time.sleep(0.5)  # let discovery fill the graph before deciding on sim time
    names = [n for n, _ in node.get_topic_names_and_types()]
    sim = args.sim_time == "on" or (args.sim_time == "auto" and "/clock" in names)
    node.set_parameters([Parameter("use_sim_time", value=sim)])
    args.output.parent.mkdir(parents=True, exist_ok=True)
    recorder = BagRecorder(node, args.output, topics=args.topics or None)
    stop = False

    def on_signal(*_: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    executor = LeanExecutor()  # every ready message per wait: rclpy's executor costs ~0.2 ms each
    executor.add_node(node)
    print(f"[record] recording into {args.output} ({'sim' if sim else 'wall'} time stamps); Ctrl-C to stop",
          flush=True)
    end = None if args.duration is None else time.monotonic() + args.duration
    next_discover = 0.0
    while not stop and (end is None or time.monotonic() < end):
        if time.monotonic() >= next_discover:
            recorder.discover()
            next_discover = time.monotonic() + 1.0
        for topic in recorder.matched():       # "+": subscribed and matched with a publisher
            print(f"[record] + {topic}", flush=True)
        executor.spin_once(timeout_sec=0.1)
    counts = recorder.close()
    table, lost = loss_report(counts)
    print(table)
    print(f"[record] bag {args.output}: {sum(c.received for c in counts.values())} messages, "
          f"{loss_summary(counts)}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 4 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
