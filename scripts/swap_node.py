#!/usr/bin/env python3
"""Swap one node of a running stack (``scripts/run_stack.py``) for another process, or restart it.

    scripts/swap_node.py state_estimator                                  # a fresh copy of the same node
    scripts/swap_node.py --run out/runs/20261225-061500 wbc_controller="python3 my_controller.py"

The runner stops the old process, starts the new one with the same ROS arguments (node name,
params files, sim time, overrides) and checks it against the node's contract before it answers.
In lockstep the simulator waits meanwhile, so nothing moves; in real time, swapping the
controller puts the drives into safe damping until commands come again, unless ``--warm``
keeps the old process running until the new one's first message. Exit codes: 0 swapped,
1 the runner refused or the new node failed its contract check, 2 bad arguments or no runner.
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import shlex
import sys
from pathlib import Path

from thor_wbc.params import REPO_ROOT


def newest_run() -> Path | None:
    """The newest ``out/runs/*`` whose runner listens (default ``--run``)."""
    from thor_wbc.ros.swap_channel import SOCKET_NAME
    runs = sorted((REPO_ROOT / "out" / "runs").glob(f"*/{SOCKET_NAME}"), key=lambda p: p.stat().st_mtime)
    return runs[-1].parent if runs else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("swap", metavar="NAME[=COMMAND]", help="the node, and the command to run in its place")
    parser.add_argument("--run", type=Path, default=None, help="the run's --log-dir (default: the newest running)")
    how = parser.add_mutually_exclusive_group()
    how.add_argument("--warm", dest="mode", action="store_const", const="warm", default="gap",
                     help="run the new process beside the old one until its first message, then stop the old one "
                          "(the controller in real time, without a gap)")
    how.add_argument("--overlap", dest="mode", action="store_const", const="overlap",
                     help="make before break: both run until the new process is checked (no gap; needs a CPU "
                          "free for the second process)")
    parser.add_argument("--timeout", type=float, default=180.0, help="wall seconds to wait for the runner's answer")
    args = parser.parse_args(argv)
    from thor_wbc.ros.interfaces import NODES
    from thor_wbc.ros.swap_channel import SwapChannelError, request_swap

    name, _, command = args.swap.partition("=")
    if name not in NODES:
        print(f"[swap] error: unknown node '{name}'; known: {sorted(NODES)}", file=sys.stderr)
        return 2
    run = args.run or newest_run()
    if run is None:
        print("[swap] error: no running stack found under out/runs; give --run LOG_DIR", file=sys.stderr)
        return 2
    try:
        answer = request_swap(run, name, shlex.split(command) if command else None, args.timeout, args.mode)
    except SwapChannelError as exc:
        print(f"[swap] error: {exc}", file=sys.stderr)
        return 2
    print(f"[swap] {'done' if answer['ok'] else 'refused'}: {answer['message']}", flush=True)
    return 0 if answer["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
