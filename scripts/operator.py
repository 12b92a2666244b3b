#!/usr/bin/env python3
"""Operator command line for a running stack (``scripts/run.sh`` or ``run_stack.py`` with the
``operator`` node): walk goals as ROS 2 actions with progress lines, behaviour requests, pushes
and terrain in simulation, and the status.

    scripts/operator.py walk-to 1.0 0.0 0            # x [m], y [m], yaw [deg]; Ctrl-C cancels
    scripts/operator.py walk-to 1.0 0.3 45 --step-duration 1.2
    scripts/operator.py waypoints route.yaml          # a list of [x, y, yaw_deg] (or {x:, y:, yaw:})
    scripts/operator.py stand | stand-left | stand-right | stop
    scripts/operator.py push 0 -150 0 --duration 0.1 --body pelvis
    scripts/operator.py terrain block 0.03
    scripts/operator.py hand right 0.45 -0.25 0.1 --frame pelvis   # palm target [m]; --rpy R P Y [deg]
    scripts/operator.py release-hands
    scripts/operator.py status
    scripts/operator.py serve [--port 8765]           # the live operator page: http://127.0.0.1:8765/

Exit codes: 0 done (a walk: the target reached), 1 refused, not reached or no stack, 2 usage error.
Uses the same ROS environment defaults as every entry point (localhost only; ``ROS_DOMAIN_ID``
as exported, else the stack's default).
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import math
import sys
from pathlib import Path

from thor_wbc.ros.env import apply_local_ros_defaults

REQUESTS = {"stand": "stand_double", "stand-left": "stand_left", "stand-right": "stand_right", "stop": "stop",
            "release-hands": "release_hands"}
STATUS_WAIT = 2.0
"""Seconds `status` waits for the behaviour's streamed status before it says no stack runs."""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    w = sub.add_parser("walk-to", help="walk to a stance pose (WalkTo action)")
    w.add_argument("x", type=float)
    w.add_argument("y", type=float)
    w.add_argument("yaw", type=float, help="heading [deg]")
    wp = sub.add_parser("waypoints", help="walk through the poses of a YAML file (FollowWaypoints action)")
    wp.add_argument("file", type=Path)
    for q in (w, wp):
        q.add_argument("--step-duration", type=float, default=0.0, help="[s] per step (0: params/planner.yaml)")
        q.add_argument("--stride", type=float, default=0.0, help="[m] longest step (0: params/planner.yaml)")
        q.add_argument("--timeout", type=float, default=1800.0, help="wall seconds to wait for the result")
    for name, request in REQUESTS.items():
        sub.add_parser(name, help=f"request '{request}' from the behaviour")
    pu = sub.add_parser("push", help="push the simulated robot (sim only)")
    for axis in ("fx", "fy", "fz"):
        pu.add_argument(axis, type=float, help="[N], world frame")
    pu.add_argument("--duration", type=float, default=0.1, help="[s]")
    pu.add_argument("--body", default="pelvis")
    t = sub.add_parser("terrain", help="set the simulated terrain (sim only)")
    t.add_argument("name")
    t.add_argument("parameter", type=float, nargs="?", default=0.0)
    t.add_argument("--friction", type=float, default=0.0, help="μ of every ground geom (0: the model's)")
    t.add_argument("--direction", type=float, default=0.0, help="incline: uphill towards [deg], 0 = +x")
    t.add_argument("--damping-ratio", type=float, default=0.0, help="compliant: the ground's damping ratio (0: params)")
    h = sub.add_parser("hand", help="a palm pose target for one hand (upper-body teleoperation, Sec. 6.4)")
    h.add_argument("side", choices=("left", "right"))
    for axis in ("x", "y", "z"):
        h.add_argument(axis, type=float, help="[m]")
    h.add_argument("--frame", choices=("pelvis", "world"), default="pelvis")
    h.add_argument("--rpy", type=float, nargs=3, default=None, metavar=("R", "P", "Y"),
                   help="palm orientation, roll pitch yaw [deg] in that frame (default: keep the hand's)")
    sub.add_parser("status", help="print the behaviour's and the planner's status")
    sv = sub.add_parser("serve", help="serve the live operator page on localhost")
    sv.add_argument("--port", type=int, default=8765, help="0: any free port (printed)")
    sv.add_argument("--host", default="127.0.0.1")
    sv.add_argument("--rate-hz", type=float, default=20.0, help="snapshots per second to each browser")
    return p


def read_waypoints(path: Path) -> list[tuple[float, float, float]]:
    """``[[x, y, yaw_deg], ...]`` or ``[{x:, y:, yaw:}, ...]`` (yaw in degrees) → poses (yaw in rad)."""
    import yaml

    data = yaml.safe_load(path.read_text())
    if isinstance(data, dict):
        data = data.get("waypoints")
    if not isinstance(data, list) or not data:
        raise ValueError(f"{path}: expected a list of waypoints [x, y, yaw_deg]")
    out = []
    for i, w in enumerate(data):
        if isinstance(w, dict):
            w = [w.get("x", 0.0), w.get("y", 0.0), w.get("yaw", 0.0)]
        if not (isinstance(w, list) and len(w) == 3):
            raise ValueError(f"{path}: waypoint {i + 1} is not [x, y, yaw_deg]: {w!r}")
        x, y, yaw = (float(v) for v in w)
        out.append((x, y, math.radians(yaw)))
    return out


def run(args, client, say) -> int:
    from geometry_msgs.msg import Point, Vector3
    from thor_msgs.msg import BehaviorStatus
    from thor_msgs.srv import Push, SetBehavior, SetTerrain

    if args.command == "walk-to":
        r = client.walk_to(args.x, args.y, math.radians(args.yaw), args.step_duration, args.stride, args.timeout)
        if math.isfinite(r.distance_error):
            say(f"{r.outcome}: {r.steps} steps, {r.distance_error * 100:.1f} cm and "
                f"{math.degrees(r.yaw_error):+.1f} deg from the target" + (f"; {r.reason}" if r.reason else ""))
        else:
            say(f"{r.outcome}: {r.reason}")
        return 0 if r.reached else 1
    if args.command == "waypoints":
        r = client.follow(read_waypoints(args.file), args.step_duration, args.stride, args.timeout)
        for i, (ok, why) in enumerate(zip(r.reached, r.reasons)):
            say(f"waypoint {i + 1}: {'reached' if ok else why}")
        say(r.outcome)
        return 0 if r.outcome == "reached" else 1
    if args.command in REQUESTS:
        res = client.call(SetBehavior, "/behavior/set", SetBehavior.Request(behavior=REQUESTS[args.command]))
        say(("accepted: " if res.accepted else "rejected: ") + res.reason)
        return 0 if res.accepted else 1
    if args.command == "push":
        req = Push.Request(body=args.body, point=Point(), duration=args.duration,
                           force=Vector3(x=args.fx, y=args.fy, z=args.fz))
        res = client.call(Push, "/sim/push", req)
        say(("accepted: " if res.accepted else "rejected: ") + res.reason)
        return 0 if res.accepted else 1
    if args.command == "hand":
        import numpy as np
        import pinocchio as pin
        quat = np.zeros(4) if args.rpy is None else pin.Quaternion(pin.rpy.rpyToMatrix(*np.radians(args.rpy))).coeffs()
        client.hand_target(args.side, args.frame, (args.x, args.y, args.z), quat)
        b = client.latest(BehaviorStatus, "/behavior/status", "stream", timeout=STATUS_WAIT)
        say(f"sent; behaviour: {b.message}")
        return 0
    if args.command == "terrain":
        res = client.call(SetTerrain, "/sim/set_terrain", SetTerrain.Request(
            terrain=args.name, parameter=args.parameter, friction=args.friction, direction=args.direction,
            damping_ratio=args.damping_ratio))
        say(("accepted: " if res.accepted else "rejected: ") + res.reason)
        return 0 if res.accepted else 1
    # a running stack streams its status at the control rate: discovery plus one sample take well under 2 s
    b = client.latest(BehaviorStatus, "/behavior/status", "stream", timeout=STATUS_WAIT)
    say(f"behaviour: {b.behavior}/{b.state} ({'ok' if b.ok else 'FAULT'}, {b.time_in_state:.1f} s): {b.message}")
    if b.step_index:
        say(f"walking: step {b.step_index}/{b.step_count}, {b.distance_left:.2f} m and "
            f"{math.degrees(b.yaw_left):+.1f} deg left (plan {b.plan_id})")
    try:
        pl = client.latest(BehaviorStatus, "/planner/status", "latched", timeout=1.0)
        say(f"planner: {pl.state}: {pl.message}")
    except Exception as exc:            # the planner is optional for status
        say(f"planner: {exc}")
    return 0


def serve_page(node, args, say) -> int:
    """The operator page until Ctrl-C: rclpy spun in a thread, the web server in asyncio."""
    import asyncio
    import threading

    from rclpy.executors import SingleThreadedExecutor

    from thor_wbc.ros.operator_page import PageNode, serve, spin_throttled

    if not (args.rate_hz > 0 and 0 <= args.port < 65536):
        say("--rate-hz must be > 0 and --port in [0, 65535]")
        return 2
    page = PageNode(node)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    threading.Thread(target=spin_throttled, args=(executor,), daemon=True).start()
    try:
        asyncio.run(serve(page, args.host, args.port, args.rate_hz,
                          ready=lambda port: say(f"operator page at http://{args.host}:{port}/ (Ctrl-C stops)")))
    except OSError as exc:
        say(f"cannot serve on {args.host}:{args.port}: {exc}")
        return 1
    finally:
        executor.shutdown(timeout_sec=1.0)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "waypoints":
        try:
            read_waypoints(args.file)
        except (OSError, ValueError) as exc:
            print(f"[operator] {exc}", file=sys.stderr)
            return 2
    apply_local_ros_defaults()
    import rclpy

    from thor_wbc.ros.operator_client import OperatorClient, OperatorError

    def say(line: str) -> None:
        print(f"[operator] {line}", flush=True)

    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)     # Ctrl-C: KeyboardInterrupt, to cancel
    node = rclpy.create_node("operator_cli", start_parameter_services=False)
    try:
        if args.command == "serve":
            return serve_page(node, args, say)
        return run(args, OperatorClient(node, say), say)
    except OperatorError as exc:
        print(f"[operator] {exc}", file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
