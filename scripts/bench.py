#!/usr/bin/env python3
"""Single entry point for the stack's benchmarks: ``scripts/bench.py NAME [--json]``.

Prints a readable table; with ``--json`` the last stdout line is one JSON object of the
figures. ``--list`` shows the available benchmarks.
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import importlib
import sys

from benchmarks import BENCHMARKS
from thor_wbc.ros.env import apply_local_ros_defaults


def main(argv: list[str] | None = None) -> int:
    # -h is handled here, not by argparse: with a benchmark named it shows that benchmark's options
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], add_help=False)
    parser.add_argument("-h", "--help", action="store_true", help="show this help (with NAME: the benchmark's)")
    parser.add_argument("name", nargs="?", choices=BENCHMARKS, help="benchmark to run")
    parser.add_argument("--json", action="store_true", help="end with one JSON line")
    parser.add_argument("--list", action="store_true", help="list benchmarks and exit")
    known, rest = parser.parse_known_args(argv)
    if known.help and known.name is None:
        parser.print_help()
        return 0
    if known.list or known.name is None:
        for name in BENCHMARKS:
            try:
                mod = importlib.import_module(f"benchmarks.{name}")
                print(f"{name:8s} {mod.DESCRIPTION}")
            except ModuleNotFoundError:
                print(f"{name:8s} (not built yet)")
        return 0 if known.list else 2
    apply_local_ros_defaults()
    try:
        module = importlib.import_module(f"benchmarks.{known.name}")
    except ModuleNotFoundError as exc:
        if exc.name == f"benchmarks.{known.name}":
            print(f"benchmark '{known.name}' is not built yet", file=sys.stderr)
            return 2
        raise
    sub = argparse.ArgumentParser(prog=f"bench.py {known.name}", description=module.DESCRIPTION)
    if hasattr(module, "add_arguments"):
        module.add_arguments(sub)
    args = sub.parse_args(rest + (["--help"] if known.help else []))
    result = module.run(args)
    print(result.table())
    if known.json:
        print(result.json_line())
    return 0


if __name__ == "__main__":
    sys.exit(main())
