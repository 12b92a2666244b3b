#!/usr/bin/env python3
"""Write docs/interfaces.md from the topic contract in thor_wbc/ros/interfaces.py.

    scripts/gen_interface_doc.py           # rewrite the file
    scripts/gen_interface_doc.py --check   # exit 1 if the file is out of date (used by the tests)
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import sys

from generated_doc import write_or_check
from thor_wbc.params import REPO_ROOT
from thor_wbc.ros.interfaces import NODES
from thor_wbc.ros.qos import STREAM_DEPTH

DOC = REPO_ROOT / "docs" / "interfaces.md"
QOS_TEXT = {
    "stream": f"reliable, keep-last {STREAM_DEPTH} ({STREAM_DEPTH / 500:.1f} s at 500 Hz), volatile",
    "latched": "reliable, keep-last 1, transient-local",
    "status": "reliable, keep-last 10, volatile",
}


def render() -> str:
    out = ["# Topic contract", "",
           "Generated from `src/thor_wbc/ros/interfaces.py` by `scripts/gen_interface_doc.py`; "
           "a test fails when this file and the code differ, and the runner checks every running node "
           "against its rows. A node replaced with `run_stack.py --swap NAME=COMMAND` must honour the same rows. "
           "All stamps are sim time. Every message field's frame, units and order: [messages.md](messages.md); "
           "which sample a node answers, and with which inputs: [lockstep.md](lockstep.md).", "",
           "QoS profiles: " + "; ".join(f"`{k}` = {v}" for k, v in QOS_TEXT.items()) + ".", ""]
    for iface in NODES.values():
        out += [f"## `{iface.name}`", "", f"{iface.summary}. Started as `python -m {iface.module}`"
                + (f"; ready when it publishes `{iface.ready_topic}`." if iface.ready_topic else "."), "",
                "| direction | topic | type | rate | QoS | content |", "|---|---|---|---|---|---|"]
        for kind, topics in (("pub", iface.publishes), ("sub", iface.subscribes)):
            for t in topics:
                out.append(f"| {kind} | `{t.name}` | `{t.type}` | {t.rate} | {t.qos} | {t.description} |")
        for s in iface.services:
            out.append(f"| service | `{s.name}` | `{s.type}` | on request | — | {s.description} |")
        for a in iface.actions:
            out.append(f"| action | `{a.name}` | `{a.type}` | on request | — | {a.description} |")
        out.append("")
    return "\n".join(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args()
    text = render()
    return write_or_check(DOC, text, args.check, "gen_interface_doc.py")


if __name__ == "__main__":
    sys.exit(main())
