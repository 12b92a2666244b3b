#!/usr/bin/env python3
"""Put the simulated robot back on its feet and the running stack back to standing, no restart.

    scripts/reset_robot.py                 # after a fall or a "safe" request, with the stack running

``/sim/reset``, ``/state_estimator/reset``, then ``/behavior/set stand_double`` once the behaviour
has stepped on estimates made after the reset (:func:`thor_wbc.ros.recovery.reset_robot`). Each
answer is printed; exit 0 when the behaviour reports ``double_support`` again, 1 with the reason
when a step is refused or times out, 2 on a usage error. Uses the same ROS environment defaults
as every entry point (localhost only).
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import sys

from thor_wbc.ros.env import apply_local_ros_defaults


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--timeout", type=float, default=20.0, help="wall seconds allowed per step")
    parser.add_argument("--settle-steps", type=int, default=3,
                        help="behaviour steps on estimates made after the reset before stand_double is requested")
    args = parser.parse_args(argv)
    if not (args.timeout > 0.0 and args.settle_steps >= 1):
        parser.error("--timeout must be > 0 and --settle-steps >= 1")
    apply_local_ros_defaults()

    import rclpy

    from thor_wbc.ros.recovery import ResetError, reset_robot

    rclpy.init()
    node = rclpy.create_node("reset_robot")
    try:
        message = reset_robot(node, lambda: rclpy.spin_once(node, timeout_sec=0.05), args.timeout,
                              args.settle_steps, say=lambda line: print(f"[reset_robot] {line}", flush=True))
        print(f"[reset_robot] standing again: {message}", flush=True)
        return 0
    except ResetError as exc:
        print(f"[reset_robot] {exc}", file=sys.stderr, flush=True)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
