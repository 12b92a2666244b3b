#!/usr/bin/env python3
"""Start the stack's nodes as separate processes (the stack's ``ros2 launch``).

Examples:
    scripts/run_stack.py                                   # the default node set, until Ctrl-C
    scripts/run_stack.py --nodes sim_bridge,gravity_comp --duration 10
    scripts/run_stack.py --swap gravity_comp="python3 my_controller.py"
    scripts/run_stack.py --nodes sim_bridge,state_estimator,behavior,wbc_controller --realtime --rate-hz 250
    scripts/swap_node.py --run out/runs/<time> state_estimator="python3 my_estimator.py"   # while it runs

Every node gets ``--ros-args -r __node:=NAME --params-file ... -p use_sim_time:=true``
(sim_bridge, the clock source, gets ``use_sim_time:=false``), runs on this run's
ROS_DOMAIN_ID with localhost-only discovery, and logs to ``<log-dir>/NAME.log``. A swapped
command receives the same arguments and must honour the node's row of the topic contract
(docs/interfaces.md); the runner checks it on the graph. In real time each node's process is
pinned to CPUs (``--cpus``, ``--no-pin``; ``runner.cpu_layout``). Exit codes: 0 clean stop,
1 startup failed, 3 a node died (named, with the tail of its log).
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import os
import random
import shlex
import signal
import sys
import time
from pathlib import Path

from sim_bridge.terrain import parse_terrain_spec
from thor_wbc.params import PARAMS_DIR, REPO_ROOT
from thor_wbc.ros.env import apply_local_ros_defaults
from thor_wbc.ros.interfaces import NODES
from thor_wbc.ros.swap_channel import SwapChannel
from thor_wbc.ros.runner import (CONTROL_NODES, EXIT_NODE_DIED, EXIT_OK, EXIT_STARTUP_FAILED, NodeDied, ProcessSpec,
                                 RunnerError, StackRunner, cpu_layout, default_command, parse_pins,
                                 timing_overrides)

DEFAULT_NODES = ("sim_bridge", "gravity_comp")


def parse_swaps(items: list[str]) -> dict[str, list[str]]:
    swaps = {}
    for item in items:
        name, sep, command = item.partition("=")
        if not sep or not command.strip():
            raise RunnerError(f"--swap expects NAME=COMMAND, got '{item}'")
        if name not in NODES:
            raise RunnerError(f"--swap {name}: unknown node; known: {sorted(NODES)}")
        swaps[name] = shlex.split(command)
    return swaps


def parse_overrides(items: list[str]) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    for item in items:
        node, sep, assignment = item.partition(":")
        key, eq, value = assignment.partition("=")
        if not sep or not eq or not key:
            raise RunnerError(f"--set expects NODE:PARAM=VALUE, got '{item}'")
        out.setdefault(node, {})[key] = value
    return out


def _positive(value: str | None) -> bool:
    try:
        return value is not None and float(value) > 0
    except ValueError:
        return False               # the node refuses it with the reason


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--nodes", default=",".join(DEFAULT_NODES),
                        help=f"comma-separated node names (known: {', '.join(NODES)})")
    parser.add_argument("--params", action="append", type=Path,
                        help="params file (repeatable); default: every params/*.yaml")
    parser.add_argument("--swap", action="append", default=[], metavar="NAME=COMMAND",
                        help="replace node NAME by COMMAND (same ROS args appended)")
    parser.add_argument("--set", action="append", default=[], metavar="NODE:PARAM=VALUE",
                        help="override one parameter of one node, e.g. sim_bridge:fixed_base=true")
    parser.add_argument("--terrain", default=None, metavar="NAME[=PARAM][,friction=MU][,direction=DEG][,seed=N][,damping=ZETA]",
                        help="the simulated terrain, e.g. compliant=5e4, incline=5,direction=90,friction=0.4 "
                             "(docs/sim_bridge.md, Terrains)")
    parser.add_argument("--realtime", action="store_true",
                        help="sim on the wall clock, nodes answer only the newest sample (runner.REALTIME_OVERRIDES)")
    parser.add_argument("--rate-hz", type=float, default=None,
                        help="control rate for sim_bridge, its CAN host, estimator and controller (default: params)")
    parser.add_argument("--time-scale", type=float, default=None,
                        help="with --realtime: sim seconds per wall second, (0, 1], for a machine too slow "
                             "for real time (default: params, 1)")
    parser.add_argument("--cpus", action="append", default=[], metavar="NODE=CPUS",
                        help="run NODE's process on these CPUs (taskset syntax: 1, 0,2, 0-3); with "
                             "--realtime the default puts the controller alone on the last CPU and the "
                             "other nodes on the rest (runner.cpu_layout)")
    parser.add_argument("--no-pin", action="store_true",
                        help="with --realtime: no default CPU layout (the OS schedules every node anywhere)")
    parser.add_argument("--domain-id", type=int, default=None,
                        help="ROS_DOMAIN_ID of this run (default: $ROS_DOMAIN_ID, else a random one in 1..100)")
    parser.add_argument("--log-dir", type=Path, default=None, help="default: out/runs/<time>")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")
    parser.add_argument("--ready-timeout", type=float, default=60.0)
    parser.add_argument("--keep-going", action="store_true",
                        help="when a node dies, report it and keep the others running (exit 3 at the end)")
    parser.add_argument("--restart", action="append", default=[], metavar="NODE",
                        help="start NODE again when it dies (repeatable, or comma-separated); in lockstep the "
                             "simulator waits meanwhile. Not the controller in real time: its death leaves the "
                             "drives in safe damping and the robot down in about 0.4 s, and a controller "
                             "restarted on its own would command a fallen robot")
    args = parser.parse_args(argv)
    restart = [n for item in args.restart for n in item.split(",") if n]

    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get("ROS_DOMAIN_ID") or random.randint(1, 100))
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    apply_local_ros_defaults()
    log_dir = args.log_dir or REPO_ROOT / "out" / "runs" / time.strftime("%Y%m%d-%H%M%S")
    try:
        swaps = parse_swaps(args.swap)
        names = [n.strip() for n in args.nodes.split(",") if n.strip()]
        missing = [n for n in swaps if n not in names]
        if missing:
            raise RunnerError(f"--swap names nodes not in --nodes: {missing}")
        overrides = timing_overrides(names, args.realtime, args.rate_hz, args.time_scale)
        if args.terrain is not None:
            try:
                overrides.setdefault("sim_bridge", {}).update(parse_terrain_spec(args.terrain))
            except ValueError as exc:
                raise RunnerError(str(exc)) from None
        for node, params in parse_overrides(args.set).items():   # explicit --set wins
            overrides.setdefault(node, {}).update(params)
        decimated = [f"{n}:{k}" for n, k in (("wbc_controller", "diagnostics_period"), ("behavior", "step_period"))
                     if _positive(overrides.get(n, {}).get(k))]
        if decimated and not args.realtime and "state_estimator" in names \
                and "lockstep_inputs" not in overrides.get("state_estimator", {}):
            # the estimator would wait for side inputs that are sent only every few samples
            overrides.setdefault("state_estimator", {})["lockstep_inputs"] = "false"
            print(f"[runner] {', '.join(decimated)} decimated in lockstep: the estimator takes its side inputs as "
                  "they arrive (state_estimator:lockstep_inputs=false); runs are not bit-reproducible", flush=True)
        unknown = [n for n in restart if n not in names]
        if unknown:
            raise RunnerError(f"--restart names nodes not in --nodes: {unknown}")
        if args.realtime and any(n in CONTROL_NODES for n in restart):
            raise RunnerError("--restart of the controller in real time is refused: the drives are in safe damping "
                              "from its death on; after /sim/reset (scripts/reset_robot.py) bring it back with "
                              "scripts/swap_node.py NAME")
        stray = [n for n in overrides if n not in names]
        if stray:
            raise RunnerError(f"--set names nodes not in --nodes: {stray}")
        cpus = cpu_layout(names, args.realtime and not args.no_pin, parse_pins(args.cpus))
        if args.realtime and not args.no_pin and not cpus and len(os.sched_getaffinity(0)) < 2:
            print(f"[runner] warning: real time on {len(os.sched_getaffinity(0))} CPU (this process's affinity): "
                  "no CPU of its own for the controller, every node shares it; expect answered samples "
                  "well below 100 % (scripts/bench.py loop --modes realtime measures it)", flush=True)
        specs = [ProcessSpec(n, swaps.get(n, default_command(n)), swapped=n in swaps, overrides=overrides.get(n, {}),
                             cpus=cpus.get(n)) for n in names]
        params = args.params or sorted(PARAMS_DIR.glob("*.yaml"))
        runner = StackRunner(specs, params, log_dir, domain, ready_timeout=args.ready_timeout)
    except RunnerError as exc:
        print(f"[runner] error: {exc}", file=sys.stderr)
        return EXIT_STARTUP_FAILED

    signal.signal(signal.SIGINT, runner.request_stop)
    signal.signal(signal.SIGTERM, runner.request_stop)
    code = EXIT_OK
    channel = None
    try:
        runner.start()
        runner.wait_ready()
        channel = SwapChannel(log_dir)
        print("[runner] running" + (f" for {args.duration:.0f} s" if args.duration else "; Ctrl-C to stop")
              + f"; swap a node while it runs: scripts/swap_node.py --run {log_dir} NAME[=COMMAND]", flush=True)
        runner.supervise(args.duration, keep_going=args.keep_going, channel=channel, restart=restart)
    except RunnerError as exc:
        print(f"[runner] error: {exc}", file=sys.stderr, flush=True)
        code = EXIT_NODE_DIED if isinstance(exc, NodeDied) else EXIT_STARTUP_FAILED
    finally:
        try:
            if channel is not None:
                channel.close()
        finally:
            unclean = runner.stop()
        print(f"[runner] stopped all nodes (exit {code})" + (f"; not cleanly: {', '.join(unclean)}" if unclean else ""),
              flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
