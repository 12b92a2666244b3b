"""Which joints each dual-axis drive serves, and on which CAN bus (``can.drives`` params).

Legs: each parallel pair (hip yaw-roll, ankle pitch-roll) shares one drive, as on THOR
(Sec. 5.1, Fig. 5), and hip pitch + knee pitch share one. The upper body is paired along
each limb; the wrist-pitch drives use one axis only. See ``docs/can_protocol.md``.
"""
from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from thor_wbc.canbus.protocol import MAX_NODE


class LayoutError(ValueError):
    """The drive table does not map every joint exactly once, or reuses a node ID."""


@dataclass(frozen=True)
class DriveInfo:
    """One dual-axis drive: name, CAN node ID, bus index, joint index per used axis, and whether
    its loss may leave just its joints limp (``limp_on_loss``: an arm, the neck)."""

    name: str
    node: int
    bus: int
    joints: tuple[int, ...]
    limp_on_loss: bool = False

    @property
    def n_axes(self) -> int:
        return len(self.joints)


def drive_table(drives: Sequence[dict[str, Any]] | Mapping[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """The drive table as a list of ``{name, node, bus, axes}``, ordered by node id.

    The params file holds it as a mapping ``name: {node, bus, axes}`` (rcl parameters
    cannot be lists of dicts); a list in that shape is accepted as well.
    """
    if isinstance(drives, Mapping):
        rows = [dict(spec, name=name) for name, spec in drives.items()]
    else:
        rows = [dict(d) for d in drives]
    return sorted(rows, key=lambda d: int(d["node"]))


class DriveLayout:
    """The drive table, validated against the stack's joint order.

    Args:
        drives: ``{name: {node, bus, axes: [joint name or ""]}}`` or a list of
            ``{name, node, bus, axes}`` (see :func:`drive_table`).
        joint_names: the joint order of every joint vector (contract: 30 names).
    """

    def __init__(self, drives: Sequence[dict[str, Any]] | Mapping[str, dict[str, Any]],
                 joint_names: Sequence[str]) -> None:
        drives = drive_table(drives)
        self.joint_names = tuple(joint_names)
        index = {n: k for k, n in enumerate(self.joint_names)}
        seen: dict[int, str] = {}
        infos = []
        for d in drives:
            axes = [a for a in d["axes"] if a]
            if not 1 <= len(axes) <= 2:
                raise LayoutError(f"drive {d['name']}: needs 1 or 2 axes, got {d['axes']}")
            if d["axes"][0] == "":
                raise LayoutError(f"drive {d['name']}: the unused axis must be the second")
            for a in axes:
                if a not in index:
                    raise LayoutError(f"drive {d['name']}: unknown joint '{a}'")
                if index[a] in seen:
                    raise LayoutError(f"joint '{a}' on drives {seen[index[a]]} and {d['name']}")
                seen[index[a]] = d["name"]
            node = int(d["node"])
            if not 1 <= node <= MAX_NODE:
                raise LayoutError(f"drive {d['name']}: node {node} outside 1..{MAX_NODE}")
            infos.append(DriveInfo(str(d["name"]), node, int(d["bus"]), tuple(index[a] for a in axes),
                                   bool(d.get("limp_on_loss", False))))
        missing = [n for k, n in enumerate(self.joint_names) if k not in seen]
        if missing:
            raise LayoutError(f"joints without a drive: {missing}")
        nodes = [i.node for i in infos]
        if len(set(nodes)) != len(nodes):
            raise LayoutError(f"duplicate node ids in {nodes}")
        self.drives: tuple[DriveInfo, ...] = tuple(infos)
        self.by_node = {i.node: i for i in infos}
        self.by_name = {i.name: i for i in infos}
        self.n_buses = max(i.bus for i in infos) + 1
        self.joint_bus = np.empty(len(self.joint_names), dtype=int)
        for i in infos:
            self.joint_bus[list(i.joints)] = i.bus

    def on_bus(self, bus: int) -> tuple[DriveInfo, ...]:
        """The drives on one bus."""
        return tuple(i for i in self.drives if i.bus == bus)

    def table(self) -> list[tuple[str, int, int, str]]:
        """(drive, node, bus, joints) rows for documentation and benchmarks."""
        return [(i.name, i.node, i.bus, ", ".join(self.joint_names[j] for j in i.joints)) for i in self.drives]
