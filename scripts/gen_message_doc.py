#!/usr/bin/env python3
"""Write docs/messages.md, the per-field contract, from the comments of the msgs/ message files.

    scripts/gen_message_doc.py           # rewrite the file
    scripts/gen_message_doc.py --check   # exit 1 if the file is out of date (used by the tests)

Each field's comment is its contract (frame, units in [brackets], order, when it may be empty);
the topics that carry a message and the nodes on either side come from thor_wbc/ros/interfaces.py.
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import re
import sys
from pathlib import Path

from generated_doc import write_or_check
from thor_wbc.params import REPO_ROOT
from thor_wbc.robot import CONTACT_NAMES, JOINT_NAMES
from thor_wbc.ros.interfaces import NODES

DOC = REPO_ROOT / "docs" / "messages.md"
MSGS = REPO_ROOT / "msgs"
UNITS = re.compile(r"\s*\[([^\[\]]*)\]\s*$")         # "... [m]"
LEADING_UNITS = re.compile(r"^\[([^\[\]]*)\]\s*")      # "[s] since ..."


def parse(path: Path) -> tuple[list[str], list[list[tuple[str, str, str, str]]]]:
    """(intro comment lines, sections of (type, name, units, comment)): a .srv has two sections
    (request, response), an .action three (goal, result, feedback)."""
    intro: list[str] = []
    sections: list[list[tuple[str, str, str, str]]] = [[]]
    for line in path.read_text().splitlines():
        code, _, comment = line.partition("#")
        code, comment = code.strip(), comment.strip()
        if code == "---":
            sections.append([])
            continue
        if not code:
            if comment and not any(sections):
                intro.append(comment)
            elif comment and line.startswith(" ") and sections[-1]:   # an indented continuation
                kind, name, units, text = sections[-1][-1]
                sections[-1][-1] = (kind, name, units, f"{text} {comment}")
            continue
        kind, name = code.split(None, 1)
        units = ""
        m = UNITS.search(comment)
        if m:
            units, comment = m.group(1), comment[:m.start()].rstrip(" ;,")
        elif (m := LEADING_UNITS.match(comment)) is not None:
            units, comment = m.group(1), comment[m.end():]
        sections[-1].append((kind, name, units, comment))
    return intro, sections


def carried_by(type_name: str) -> list[str]:
    """Lines naming the topics and services of this type, with their publishers and subscribers."""
    pubs: dict[str, list[str]] = {}
    subs: dict[str, list[str]] = {}
    servers: dict[str, list[str]] = {}
    for node in NODES.values():
        for t in node.publishes:
            if t.type == type_name:
                pubs.setdefault(t.name, []).append(node.name)
        for t in node.subscribes:
            if t.type == type_name:
                subs.setdefault(t.name, []).append(node.name)
        for s in (*node.services, *node.actions):
            if s.type == type_name:
                servers.setdefault(s.name, []).append(node.name)
    out = [f"`{name}`: published by {', '.join(pubs.get(name, [])) or '—'}, read by {', '.join(subs.get(name, [])) or '—'}"
           for name in sorted(set(pubs) | set(subs))]
    out += [f"`{name}`: served by {', '.join(nodes)}" for name, nodes in sorted(servers.items())]
    return out


def _table(rows: list[tuple[str, str, str, str]]) -> list[str]:
    out = ["| field | type | units | contract |", "|---|---|---|---|"]
    for kind, name, units, comment in rows:
        if "=" in name:                       # a constant
            const, value = (x.strip() for x in name.split("=", 1))
            out.append(f"| `{const}` = {value} | `{kind}` constant | | {comment} |")
        else:
            out.append(f"| `{name}` | `{kind}` | {units} | {comment} |")
    return out


def render() -> str:
    out = ["# Message contract", "",
           "Generated from the comments of `msgs/msg/*.msg` and `msgs/srv/*.srv` by `scripts/gen_message_doc.py`; "
           "a test fails when this file and the message files differ. Each field says its frame, units, order and "
           "when it may be empty; a field of ours that another node refuses is logged by that node as "
           "`input rejected: TOPIC: why`, and the runner names the publisher. Topics, rates and QoS: "
           "[interfaces.md](interfaces.md); which sample to answer, and when: [lockstep.md](lockstep.md). "
           "All stamps are sim time; `world` is the simulator's fixed frame, z up.", "",
           "## Orders", "",
           f"**Joints** (\"stack order\", `thor_wbc.robot.JOINT_NAMES`, {len(JOINT_NAMES)}): "
           + ", ".join(f"{i} `{n}`" for i, n in enumerate(JOINT_NAMES)) + ".", "",
           f"**Contact points** (`thor_wbc.robot.CONTACT_NAMES`, {len(CONTACT_NAMES)} sole corners): "
           + ", ".join(f"{i} `{n}`" for i, n in enumerate(CONTACT_NAMES)) + ".", ""]
    for folder, kind in (("msg", "msg"), ("srv", "srv"), ("action", "action")):
        for path in sorted((MSGS / folder).glob(f"*.{kind}")):
            type_name = f"thor_msgs/{kind}/{path.stem}"
            intro, sections = parse(path)
            out += [f"## `{type_name}`", ""]
            if intro:
                out += [" ".join(intro), ""]
            carriers = carried_by(type_name)
            if carriers:
                out += ["On " + "; ".join(carriers) + ".", ""]
            if kind != "msg":
                titles = ("Request", "Response") if kind == "srv" else ("Goal", "Result", "Feedback")
                for title, rows in zip(titles, sections):
                    out += [f"{title}:", "", *_table(rows), ""]
            else:
                out += [*_table(sections[0]), ""]
    return "\n".join(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args()
    text = render()
    return write_or_check(DOC, text, args.check, "gen_message_doc.py")


if __name__ == "__main__":
    sys.exit(main())
