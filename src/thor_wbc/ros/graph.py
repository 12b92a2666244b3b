"""Graph introspection used by the runner and the tests: readiness and contract checks."""
from __future__ import annotations

import importlib
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from thor_wbc.ros.interfaces import NodeInterface
from thor_wbc.ros.qos import qos

if TYPE_CHECKING:
    import rclpy.node


def message_class(type_name: str) -> type:
    """Import a ROS interface class from its name, e.g. ``"sensor_msgs/msg/Imu"``."""
    try:
        package, kind, name = type_name.split("/")
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ValueError, ImportError, AttributeError) as exc:
        raise ValueError(f"cannot import ROS type '{type_name}': {exc}") from exc


@dataclass
class ContractViolation:
    node: str
    problem: str

    def __str__(self) -> str:
        return f"{self.node}: {self.problem}"


def check_contract(probe: "rclpy.node.Node", iface: NodeInterface) -> list[ContractViolation]:
    """Compare what node ``iface.name`` advertises on the graph with its row of the contract.

    Every topic it must publish has to be published by it with the contract's type, every
    topic it must subscribe to has to be subscribed by it with that type, and every service
    and action server of its row has to be offered by it with that type.
    """
    found = dict((n, ns) for n, ns in probe.get_node_names_and_namespaces())
    if iface.name not in found:
        return [ContractViolation(iface.name, "node not on the ROS graph")]
    ns = found[iface.name]
    from rclpy.action import get_action_server_names_and_types_by_node

    n = iface.name
    tables = (("publish", "publishes", probe.get_publisher_names_and_types_by_node(n, ns), iface.publishes),
              ("subscribe to", "subscribes to", probe.get_subscriber_names_and_types_by_node(n, ns), iface.subscribes),
              ("offer the service", "offers the service", probe.get_service_names_and_types_by_node(n, ns),
               iface.services),
              ("offer the action", "offers the action", get_action_server_names_and_types_by_node(probe, n, ns),
               iface.actions))
    problems: list[ContractViolation] = _qos_problems(probe, iface)
    for verb, verbs, found_types, entries in tables:
        table = dict(found_types)
        for entry in entries:
            types = table.get(entry.name)
            if types is None:
                problems.append(ContractViolation(n, f"does not {verb} {entry.name} ({entry.type})"))
            elif entry.type not in types:
                problems.append(ContractViolation(n, f"{verbs} {entry.name} as {types}, contract says {entry.type}"))
    return problems


def _qos_problems(probe, iface: NodeInterface) -> list[ContractViolation]:
    """The node's endpoints whose reliability or durability differ from the contract's profile
    (a best-effort stream can lose samples; a volatile reader of a latched topic misses its value)."""
    from thor_wbc.ros.qos import qos

    problems = []
    for kind, entries, infos in (("publishes", iface.publishes, probe.get_publishers_info_by_topic),
                                 ("subscribes to", iface.subscribes, probe.get_subscriptions_info_by_topic)):
        for entry in entries:
            want = qos(entry.qos)
            for info in infos(entry.name):
                got = info.qos_profile
                if info.node_name != iface.name or (got.reliability, got.durability) == (want.reliability,
                                                                                      want.durability):
                    continue
                problems.append(ContractViolation(iface.name, (
                    f"{kind} {entry.name} {got.reliability.name.lower()} and {got.durability.name.lower()}; the "
                    f"contract's '{entry.qos}' QoS is {want.reliability.name.lower()} and "
                    f"{want.durability.name.lower()}")))
    return problems


class TopicWatch:
    """Counts messages on a set of topics (raw, no deserialisation)."""

    def __init__(self, probe: "rclpy.node.Node", topics: dict[str, tuple[str, str]]) -> None:
        """``topics`` maps name → (type name, QoS profile name)."""
        self.counts = {name: 0 for name in topics}
        self._subs = [
            probe.create_subscription(message_class(t), name, self._counter(name), qos(q), raw=True)
            for name, (t, q) in topics.items()
        ]

    def _counter(self, name: str):
        def cb(_msg: bytes) -> None:
            self.counts[name] += 1
        return cb


def spin_until(executor, predicate, timeout: float, step: float = 0.05) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout`` seconds of wall time pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step)
    return predicate()
