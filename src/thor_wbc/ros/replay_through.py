"""Replay a bag through one node in lockstep and record what it answers (``scripts/replay_bag.py --through``).

The node runs alone. For each recorded sample k, in stamp order, the replayer publishes the node's
side inputs that were produced before k (key stamp < k; ≤ k for the controller's first sample: its
first tick uses the behaviour's answer to it), then ``/clock`` = k and the sample's own messages,
and waits until the node has answered k before it goes on. So the node sees the inputs of the
recorded run in the order its lockstep rule takes them, whatever the machine load, and its
outputs can be compared with the recorded ones (:mod:`thor_wbc.ros.bag_compare`).
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.bag import BagContents
from thor_wbc.ros.convert import cdr_stamp_ns
from thor_wbc.ros.qos import qos


class ReplayError(RuntimeError):
    """The bag lacks what the node needs, or the node did not answer."""


@dataclass(frozen=True)
class Through:
    """How one node is fed: a sample's topics, the side inputs, the topic that answers a sample."""

    node: str
    sample: tuple[str, ...]
    side: tuple[str, ...]
    answer: str
    answer_field: str          # "header" or "sensor_stamp": where the answer carries the sample's stamp
    outputs: tuple[str, ...]
    first_takes_own: bool = False   # the first sample takes the side inputs produced for it (the controller)


THROUGH = {
    "state_estimator": Through("state_estimator", ("/joint_states", "/imu", "/ft/left", "/ft/right"),
                               ("/wbc/diagnostics", "/behavior/status", "/behavior/contacts"),
                               "/state/robot", "header", ("/state/robot", "/state/odom")),
    "wbc_controller": Through("wbc_controller", ("/state/robot",),
                              ("/planner/dcm_trajectory", "/behavior/references", "/behavior/status"),
                              "/joint_command", "sensor_stamp", ("/joint_command", "/wbc/diagnostics"), True),
}
"""The nodes a bag can be replayed through (the behaviour also takes operator service calls,
which a bag does not hold)."""

KEY_FIELD = {"thor_msgs/msg/ControllerDiagnostics": "sensor_stamp", "thor_msgs/msg/BehaviorStatus": "sensor_stamp",
             "thor_msgs/msg/JointCommand": "sensor_stamp"}
"""Side inputs keyed by the sample they answer rather than their header stamp."""


def _contract(topic: str) -> itf.Topic:
    row = itf.topic(topic)
    if row is None:
        raise ReplayError(f"{topic} is not a topic of docs/interfaces.md")
    return row


def plan_feed(contents: BagContents, through: Through) -> tuple[list[int], dict[int, list], list[tuple[int, object]]]:
    """The samples (stamps, in order), each sample's messages (first of each topic per stamp), and the
    side messages with their key stamps, in key order (recorded order within a key)."""
    missing = [t for t in (*through.sample, *through.side) if t not in contents.types]
    if missing:
        raise ReplayError(f"the bag has no {missing}: record the whole stack (scripts/record_bag.py)")
    per_stamp: dict[int, dict[str, object]] = {}
    side: list[tuple[int, object]] = []
    for m in contents.messages:
        if m.topic in through.sample:
            per_stamp.setdefault(cdr_stamp_ns(m.data), {}).setdefault(m.topic, m)
        elif m.topic in through.side:
            side.append((cdr_stamp_ns(m.data, KEY_FIELD.get(m.type, "header")), m))
    complete = sorted(s for s, got in per_stamp.items() if len(got) == len(through.sample))
    if not complete:
        raise ReplayError(f"no complete sample of {list(through.sample)} in the bag")
    samples = {s: [per_stamp[s][t] for t in through.sample] for s in complete}
    side.sort(key=lambda item: item[0])             # stable: recorded order within a key
    return complete, samples, side


class ThroughReplayer:
    """Feeds a running node (see the module docstring) from ``node``, an rclpy node of the caller's,
    and writes the node's outputs with ``write(topic, type, stamp_ns, data)``."""

    def __init__(self, node, spin: Callable[[], None], contents: BagContents, through: Through,
                 write: Callable[[str, str, int, bytes], None], answer_timeout: float = 15.0) -> None:
        from rosgraph_msgs.msg import Clock

        from thor_wbc.ros.graph import message_class

        self.through, self._spin, self.timeout = through, spin, answer_timeout
        self.stamps, self.samples, self.side = plan_feed(contents, through)
        self.types = contents.types
        self._pubs = {t: node.create_publisher(message_class(contents.types[t]), t, qos(_contract(t).qos))
                      for t in (*through.sample, *through.side)}
        self._clock_pub = node.create_publisher(Clock, "/clock", qos("stream"))
        self._clock = Clock()
        self.answered: set[int] = set()
        self.out_counts = {t: 0 for t in through.outputs}
        for t in through.outputs:
            typ = _contract(t).type
            node.create_subscription(message_class(typ), t, self._on_output(t, typ, write), qos(_contract(t).qos),
                                     raw=True)
        self._subs_ready = lambda: all(p.get_subscription_count() > 0 for p in self._pubs.values())

    def _on_output(self, topic: str, typ: str, write):
        def take(data: bytes) -> None:
            stamp = cdr_stamp_ns(data, self.through.answer_field if topic == self.through.answer else "header")
            write(topic, typ, stamp, data)
            self.out_counts[topic] += 1
            if topic == self.through.answer:
                self.answered.add(stamp)
        return take

    def wait_connected(self, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while not self._subs_ready():
            self._spin()
            if time.monotonic() > deadline:
                left = [t for t, p in self._pubs.items() if p.get_subscription_count() == 0]
                raise ReplayError(f"{self.through.node} did not subscribe to {left} within {timeout:g} s")
        end = time.monotonic() + 0.5                 # the other end of each connection too
        while time.monotonic() < end:
            self._spin()

    def play(self, progress: Callable[[int, int], None] | None = None) -> int:
        """Feed every sample; return how many were answered."""
        side, i = self.side, 0
        for n, k in enumerate(self.stamps):
            limit = k if n == 0 and self.through.first_takes_own else k - 1
            while i < len(side) and side[i][0] <= limit:
                m = side[i][1]
                self._pubs[m.topic].publish(m.data)
                i += 1
            self._clock.clock.sec, self._clock.clock.nanosec = divmod(k, 1_000_000_000)
            self._clock_pub.publish(self._clock)
            for m in self.samples[k]:
                self._pubs[m.topic].publish(m.data)
            deadline = time.monotonic() + self.timeout
            while k not in self.answered:
                self._spin()
                if time.monotonic() > deadline:
                    raise ReplayError(f"{self.through.node} did not answer the sample t={k * 1e-9:.4f} s within "
                                      f"{self.timeout:g} s ({n} of {len(self.stamps)} answered)")
            if progress is not None and n % 1000 == 0:
                progress(n, len(self.stamps))
        end = time.monotonic() + 0.5                 # outputs after the answer (diagnostics, odometry)
        while time.monotonic() < end:
            self._spin()
        return len(self.answered)


def check_overrides(node_name: str, overrides: dict[str, str]) -> None:
    """A parameter the node does not have would be ignored silently by rclpy: refuse it instead."""
    import importlib

    params = importlib.import_module(itf.NODES[node_name].module).PARAMS
    known = set(params.defaults()) | set(params.options)
    unknown = sorted(set(overrides) - known)
    if unknown:
        near = sorted(k for k in known if any(k.split(".")[0] == u.split(".")[0] for u in unknown)) or sorted(known)
        raise ReplayError(f"{node_name} has no parameter {unknown}; it has e.g. {near[:8]} (docs/parameters.md)")


def write_bag(path: Path):
    """A rosbag2 MCAP writer and a ``write(topic, type, stamp, data)`` for :class:`ThroughReplayer`."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from thor_wbc.ros.typestore import stack_typestore

    store = stack_typestore()
    writer = Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns: dict[str, object] = {}

    def write(topic: str, typ: str, stamp: int, data: bytes) -> None:
        if topic not in conns:
            conns[topic] = writer.add_connection(topic, typ, typestore=store)
        writer.write(conns[topic], stamp, data)
    return writer, write

