#!/usr/bin/env python3
"""Replay a rosbag2 bag onto the ROS graph with its original timing.

    scripts/replay_bag.py out/bags/run1                     # all topics, real time
    scripts/replay_bag.py out/bags/run1 --rate 0.5 --topics /joint_states /imu /clock

Recorded /clock is replayed like any topic, so nodes on sim time follow the bag's time.
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import sys
from pathlib import Path

from thor_wbc.ros.env import apply_local_ros_defaults


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("--rate", type=float, default=1.0, help="time scale (2 = twice as fast)")
    parser.add_argument("--topics", nargs="+", default=None, help="only these topics")
    parser.add_argument("--wait-subscribers", type=float, default=0.0, metavar="SECONDS",
                        help="before playing, wait up to this long for a subscriber on every topic")
    args = parser.parse_args(argv)
    if not args.bag.exists():
        print(f"[replay] error: no bag at {args.bag}", file=sys.stderr)
        return 2
    if not args.rate > 0:
        print(f"[replay] error: --rate must be > 0 (got {args.rate})", file=sys.stderr)
        return 2
    apply_local_ros_defaults()
    import rclpy

    from thor_wbc.ros.bag import BagReplayer, read_bag

    contents = read_bag(args.bag, args.topics)
    missing = sorted(set(args.topics or ()) - set(contents.types))
    if missing:
        print(f"[replay] error: topics not in the bag: {missing}; it has {sorted(contents.types)}", file=sys.stderr)
        return 2
    rclpy.init(args=[])
    node = rclpy.create_node("bag_replayer")
    replayer = BagReplayer(node, contents, rate=args.rate)
    if args.wait_subscribers > 0:
        left = replayer.wait_for_subscribers(args.wait_subscribers)
        if left:
            print(f"[replay] warning: no subscriber on {left}", flush=True)
    print(f"[replay] {len(contents.messages)} messages on {len(contents.types)} topics at rate {args.rate}",
          flush=True)
    published = replayer.play(progress=lambda i, n: print(f"[replay] {i}/{n}", flush=True))
    print("[replay] done: " + ", ".join(f"{t} {n}" for t, n in sorted(published.items())), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
