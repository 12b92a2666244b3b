#!/usr/bin/env python3
"""Put the simulated robot back on its feet and the running stack back to standing, no restart.

    scripts/reset_robot.py                 # after a fall or a "safe" request, with the stack running

In order: ``/sim/reset`` (the standing keyframe), ``/state_estimator/reset`` (forget the contacts
latched before; the estimate starts again at the next sample), then, once the behaviour has
stepped on ``--settle-steps`` estimates made after that, ``/behavior/set stand_double``: the
behaviour leaves ``safe`` when the robot stands (both soles loaded, upright, DCM inside the
support) and the controller starts afresh. Each answer is printed; exit 0 when the behaviour
reports ``double_support`` again, 1 with the reason when a step is refused or times out, 2 on a
usage error. Uses the same ROS environment defaults as every entry point (localhost only).
"""
from __future__ import annotations

import argparse
import sys
import time

from thor_wbc.ros.env import apply_local_ros_defaults


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--timeout", type=float, default=20.0, help="wall seconds allowed per step")
    parser.add_argument("--settle-steps", type=int, default=3,
                        help="behaviour steps on the new estimate before stand_double is requested")
    args = parser.parse_args(argv)
    if not (args.timeout > 0.0 and args.settle_steps >= 1):
        parser.error("--timeout must be > 0 and --settle-steps >= 1")
    apply_local_ros_defaults()

    import rclpy
    from std_srvs.srv import Trigger
    from thor_msgs.msg import BehaviorStatus, RobotState
    from thor_msgs.srv import SetBehavior

    from thor_wbc.ros import interfaces as itf
    from thor_wbc.ros.convert import cdr_stamp_ns
    from thor_wbc.ros.qos import qos

    def stamp_ns(stamp) -> int:
        return stamp.sec * 1_000_000_000 + stamp.nanosec

    rclpy.init()
    node = rclpy.create_node("reset_robot")
    statuses: list[BehaviorStatus] = []
    node.create_subscription(BehaviorStatus, itf.BEHAVIOR_STATUS.name, statuses.append,
                             qos(itf.BEHAVIOR_STATUS.qos))
    # Which estimates are made after the estimator's reset: those it published (DDS source time,
    # one wall clock on this host) after its answer arrived here; it serves the service between
    # samples, in one thread. Estimates of samples in flight before (the keyframe sample among
    # them) still use the contacts latched before, and the behaviour must not stand up on those.
    reset_wall_ns: list[int] = []
    after_reset: list[int] = []                   # their sensor stamps [ns]

    def on_state(data: bytes, info) -> None:
        if reset_wall_ns and info["source_timestamp"] > reset_wall_ns[0]:
            after_reset.append(cdr_stamp_ns(data, "sensor_stamp"))

    node.create_subscription(RobotState, itf.ROBOT_STATE.name, on_state, qos(itf.ROBOT_STATE.qos), raw=True)

    def spin_until(done, what: str) -> None:
        deadline = time.monotonic() + args.timeout
        while not done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"no {what} within {args.timeout:g} s (is the stack running?)")
            rclpy.spin_once(node, timeout_sec=0.05)

    # every service found before the first call: in lockstep the loop runs on while the robot,
    # put back by /sim/reset, sags in safe damping until stand_double; no discovery in between
    clients = {name: node.create_client(srv_type, name) for name, srv_type in
               (("/sim/reset", Trigger), ("/state_estimator/reset", Trigger), ("/behavior/set", SetBehavior))}

    def call(srv_type, name: str, request) -> tuple[bool, str]:
        future = clients[name].call_async(request)
        spin_until(future.done, f"answer from {name}")
        res = future.result()
        ok, text = (res.success, res.message) if srv_type is Trigger else (res.accepted, res.reason)
        print(f"[reset_robot] {name}: {'ok' if ok else 'refused'}: {text}", flush=True)
        return ok, text

    try:
        for name, client in clients.items():
            spin_until(client.service_is_ready, f"service {name}")
        for name in ("/sim/reset", "/state_estimator/reset"):
            if not call(Trigger, name, Trigger.Request())[0]:
                return 1
        reset_wall_ns.append(time.time_ns())
        spin_until(lambda: after_reset, "state estimate made after the estimator's reset")
        first = after_reset[0]
        spin_until(lambda: sum(stamp_ns(m.sensor_stamp) >= first for m in statuses) >= args.settle_steps,
                   f"{args.settle_steps} behaviour steps on estimates made after the reset")
        ok, _ = call(SetBehavior, "/behavior/set", SetBehavior.Request(behavior="stand_double"))
        if not ok:
            return 1
        spin_until(lambda: statuses and statuses[-1].state == "double_support" and statuses[-1].ok,
                   "behaviour status double_support")
        print(f"[reset_robot] standing again: {statuses[-1].message}", flush=True)
        return 0
    except TimeoutError as exc:
        print(f"[reset_robot] {exc}", file=sys.stderr, flush=True)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
