"""Record topics into a rosbag2 MCAP bag and replay bags, with loss accounting.

* :class:`BagRecorder` subscribes (raw, no deserialisation) to the chosen topics — all by
  default, including ones that appear later — and writes each message with its receive
  time (sim time when the graph has ``/clock``) through ``rosbags`` into a rosbag2-format
  MCAP bag with every schema embedded. It counts, per topic, what it received against the
  publishers' own sequence numbers, so loss is reported, never silent.
  Each topic's offered QoS (reliability, durability: its publishers', or the contract's when
  none is discovered yet) goes into ``metadata.yaml``.
* :class:`BagReplayer` publishes a bag's raw messages back with their original relative
  timing, scaled by a rate factor, optionally only some topics; a topic recorded as latched
  (transient-local) is replayed latched, so a node that subscribes late still gets it.
"""
from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from thor_wbc.ros.graph import message_class
from thor_wbc.ros.typestore import stack_typestore

EXCLUDED_BY_DEFAULT = ("/parameter_events", "/rosout")
RECORD_DEPTH = 400  # reader history; Fast DDS caps samples per instance at 400 by default
ACK_TIMEOUT = 2.0   # [s] longest a replay waits for its reliable readers to acknowledge (BagReplayer)


LATCHED_QOS = ("latched", "plans")   # the contract's transient-local profiles


def _contract_qos(name: str) -> str | None:
    """The QoS name docs/interfaces.md gives topic ``name`` (None: not a topic of the stack)."""
    from thor_wbc.ros.interfaces import topic
    row = topic(name)
    return None if row is None else row.qos


def contract_latched_topics() -> dict[str, str]:
    """``{name: type}`` of every transient-local topic of the contract."""
    from thor_wbc.ros.interfaces import NODES
    return {t.name: t.type for node in NODES.values() for t in (*node.publishes, *node.subscribes)
            if t.qos in LATCHED_QOS}


def _qos(transient_local: bool, depth: int = RECORD_DEPTH) -> QoSProfile:
    """Reliable keep-last ``depth``; transient-local (a latched topic) or volatile."""
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE)


_NEVER = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)      # rosbag2's "infinite" duration


def offered_qos(reliable: bool, latched: bool) -> Qos:
    """The rosbags form of an offered QoS, as ``metadata.yaml`` stores it."""
    return Qos(history=QosHistory.UNKNOWN, depth=0,
               reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               deadline=_NEVER, lifespan=_NEVER, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=_NEVER, avoid_ros_namespace_conventions=False)


def recorded_latched(connection) -> bool:
    """Did the bag record this connection's publisher as transient-local (latched)?"""
    profiles = getattr(getattr(connection, "ext", None), "offered_qos_profiles", ()) or ()
    return any(q.durability == QosDurability.TRANSIENT_LOCAL for q in profiles)


@dataclass
class TopicCount:
    """Receive accounting of one topic.

    ``expected`` is derived from the publishers' sequence numbers (first seen .. last
    seen); with more than one publisher the numbers interleave and loss cannot be proven
    from them, which is reported as ``verifiable = False``.
    """

    type: str
    received: int = 0
    first_seq: int | None = None
    last_seq: int | None = None
    publishers: int = 1
    latched: bool = False
    matched: bool = False        # a publisher was matched at some point (else nothing could be lost)

    @property
    def verifiable(self) -> bool:
        return self.publishers == 1 and self.first_seq is not None

    @property
    def expected(self) -> int | None:
        if not self.verifiable:
            return None
        return self.last_seq - self.first_seq + 1

    @property
    def lost(self) -> int | None:
        return None if self.expected is None else self.expected - self.received


class BagRecorder:
    """Records topics of the ROS graph seen by ``node`` into ``path`` (a new bag directory).

    Args:
        node: the node whose subscriptions record; spin it (or its executor) yourself.
        path: bag directory to create (must not exist).
        topics: topic names to record; None records every topic (rechecked by :meth:`discover`).
        exclude: names never recorded when ``topics`` is None.
    """

    def __init__(self, node: Node, path: Path, topics: Sequence[str] | None = None,
                 exclude: Iterable[str] = EXCLUDED_BY_DEFAULT) -> None:
        self.node = node
        self.path = Path(path)
        self.topics = None if topics is None else list(topics)
        self.exclude = set(exclude)
        self.typestore = stack_typestore()
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.counts: dict[str, TopicCount] = {}
        self._connections = {}
        self._subscriptions = []
        self._unmatched = {}
        self.use_sim_time = node.get_parameter("use_sim_time").value if node.has_parameter("use_sim_time") else False
        self._clock = node.get_clock()
        self._closed = False

    def discover(self) -> list[str]:
        """Subscribe to wanted topics that have appeared since the last call; return the new ones.

        The contract's latched topics are subscribed at the first call even before any publisher
        of theirs appears, so the value a publisher latches as it starts is never missed."""
        new = []
        on_graph = [(name, types[0]) for name, types in self.node.get_topic_names_and_types()]
        for name, type_name in [*on_graph, *contract_latched_topics().items()]:
            if name in self.counts or (self.topics is None and name in self.exclude):
                continue
            if self.topics is not None and name not in self.topics:
                continue
            if type_name not in self.typestore.fielddefs:
                self.node.get_logger().warning(f"not recording {name}: type {type_name} unknown to the typestore")
                self.exclude.add(name)
                continue
            infos = self.node.get_publishers_info_by_topic(name)
            # a latched topic of the contract is latched whether or not its publisher is discovered yet
            latched = _contract_qos(name) in LATCHED_QOS or any(
                i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            offered = [offered_qos(i.qos_profile.reliability != ReliabilityPolicy.BEST_EFFORT,
                                   i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL) for i in infos]
            if not offered and _contract_qos(name) is not None:
                offered = [offered_qos(True, latched)]   # the contract's, until its publisher is discovered
            self._connections[name] = self.writer.add_connection(name, type_name, typestore=self.typestore,
                                                                 offered_qos_profiles=offered)
            self.counts[name] = TopicCount(type=type_name, publishers=max(1, len(infos)), latched=latched)
            # a latched topic's reader keeps a deep history too: two quick changes must not overwrite one another
            sub = self.node.create_subscription(message_class(type_name), name, self._callback(name), _qos(latched),
                                                raw=True)
            self._subscriptions.append(sub)
            self._unmatched[name] = sub
            new.append(name)
        return new

    def matched(self) -> list[str]:
        """Topics whose subscription has found a publisher since the last call (recording for real)."""
        out = [name for name, sub in self._unmatched.items() if sub.get_publisher_count() > 0]
        for name in out:
            del self._unmatched[name]
            self.counts[name].matched = True
        return out

    def _callback(self, name: str):
        connection = self._connections[name]
        count = self.counts[name]
        write = self.writer.write
        now = self._clock.now

        def record(data: bytes, info: dict) -> None:
            if self._closed:
                return
            write(connection, now().nanoseconds, data)
            count.received += 1
            seq = info.get("publication_sequence_number")
            if seq:
                if count.first_seq is None:
                    count.first_seq = seq
                count.last_seq = seq if count.last_seq is None else max(count.last_seq, seq)
        return record

    def refresh_publisher_counts(self) -> None:
        for name, count in self.counts.items():
            count.publishers = max(count.publishers, len(self.node.get_publishers_info_by_topic(name)))

    def close(self) -> dict[str, TopicCount]:
        """Stop recording, finish the bag and return the per-topic accounting."""
        if not self._closed:
            self.matched()
            self.refresh_publisher_counts()
            for sub in self._subscriptions:
                self.node.destroy_subscription(sub)
            self._closed = True
            self.writer.close()
        return self.counts


def unprovable(c: TopicCount) -> str | None:
    """Why loss on this topic cannot be proven from sequence numbers (None: it can)."""
    if c.publishers > 1:
        return f"{c.publishers} publishers"
    if c.first_seq is None:
        if c.received == 0 and not c.matched:
            return None                              # no publisher ever: nothing to lose
        return "no message" if c.received == 0 else "no sequence numbers"
    return None


def loss_report(counts: dict[str, TopicCount]) -> tuple[str, int]:
    """A readable table of received/expected/lost per topic, and the total proven loss."""
    lines = [f"{'topic':<32} {'type':<40} {'received':>9} {'expected':>9} {'lost':>6}"]
    total = 0
    for name, c in sorted(counts.items()):
        exp = "?" if c.expected is None else str(c.expected)
        lost = "?" if c.lost is None else str(c.lost)
        total += c.lost or 0
        why = unprovable(c) or ("no publisher" if not c.matched and not c.received else None)
        lines.append(f"{name:<32} {c.type:<40} {c.received:>9} {exp:>9} {lost:>6}" + (f"  ({why})" if why else ""))
    return "\n".join(lines), total


def loss_summary(counts: dict[str, TopicCount]) -> str:
    """One line: the proven loss, and the topics whose loss cannot be proven either way."""
    _, lost = loss_report(counts)
    unproven = {n: why for n, c in sorted(counts.items()) if (why := unprovable(c))}
    provable = len(counts) - len(unproven)
    text = f"{lost} LOST" if lost else ("no loss" if not unproven else f"no loss on the {provable} topics that show it")
    if unproven:
        text += f"; loss not provable on {len(unproven)}: " + ", ".join(f"{n} ({w})" for n, w in unproven.items())
    return text


@dataclass
class BagMessage:
    topic: str
    type: str
    timestamp: int
    data: bytes


@dataclass
class BagContents:
    """A bag read fully into memory, ordered by timestamp (replay and tests)."""

    messages: list[BagMessage] = field(default_factory=list)
    types: dict[str, str] = field(default_factory=dict)
    latched: set[str] = field(default_factory=set)      # topics recorded as transient-local

    def counts(self) -> dict[str, int]:
        out = {t: 0 for t in self.types}
        for m in self.messages:
            out[m.topic] += 1
        return out


def read_bag(path: Path, topics: Sequence[str] | None = None) -> BagContents:
    """Read a rosbag2 bag (raw CDR bytes) with the rosbags reader."""
    contents = BagContents()
    with Reader(Path(path)) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for c in conns:
            contents.types[c.topic] = c.msgtype
            if recorded_latched(c):
                contents.latched.add(c.topic)
        for conn, stamp, data in reader.messages(connections=conns):
            contents.messages.append(BagMessage(conn.topic, conn.msgtype, stamp, bytes(data)))
    contents.messages.sort(key=lambda m: m.timestamp)
    return contents


class BagReplayer:
    """Publishes a bag's messages with their original relative timing.

    A topic recorded as latched is published transient-local, keep-last 1, as the contract's
    latched topics are. Reliable subscribers get every message: after each half history (``RECORD_DEPTH / 2``
    messages) of a topic the replayer waits until they acknowledged it (at most
    ``ack_timeout``), so a reader slower than the replay delays it instead of losing the
    samples its writer's KEEP_LAST history would overwrite.

    Args:
        node: publishing node (spin it from the caller, or not at all: publishing needs no spin).
        contents: what :func:`read_bag` returned.
        rate: time scale: 2.0 plays twice as fast.
    """

    def __init__(self, node: Node, contents: BagContents, rate: float = 1.0) -> None:
        if not rate > 0:
            raise ValueError(f"rate must be > 0, got {rate}")
        self.node = node
        self.contents = contents
        self.rate = rate
        self.publishers = {topic: node.create_publisher(message_class(t), topic, self._replay_qos(topic, contents))
                           for topic, t in contents.types.items()}
        self.published = {topic: 0 for topic in contents.types}

    @staticmethod
    def _replay_qos(topic: str, contents: BagContents) -> QoSProfile:
        """A recorded latched topic as the contract latches it (the plans keep a few), else depth 1."""
        if topic not in contents.latched:
            return _qos(False)
        from thor_wbc.ros.qos import qos
        name = _contract_qos(topic)
        return qos(name) if name in LATCHED_QOS else _qos(True, depth=1)

    def wait_for_subscribers(self, timeout: float) -> list[str]:
        """Wait until every topic has a subscriber; return the topics still without one."""
        deadline = time.monotonic() + timeout
        missing = list(self.publishers)
        while time.monotonic() < deadline:
            missing = [t for t, p in self.publishers.items() if p.get_subscription_count() == 0]
            if not missing:
                break
            time.sleep(0.05)
        return missing

    def play(self, progress=None) -> dict[str, int]:
        """Publish everything, paced by wall time; return the count published per topic."""
        msgs = self.contents.messages
        if not msgs:
            return self.published
        t0_bag = msgs[0].timestamp
        t0_wall = time.monotonic()
        for i, m in enumerate(msgs):
            due = t0_wall + (m.timestamp - t0_bag) * 1e-9 / self.rate
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            pub = self.publishers[m.topic]
            pub.publish(m.data)
            self.published[m.topic] += 1
            if self.published[m.topic] % (RECORD_DEPTH // 2) == 0:
                pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
            if progress is not None and i % 1000 == 0:
                progress(i, len(msgs))
        for pub in self.publishers.values():
            pub.wait_for_all_acked(Duration(seconds=5.0))
        return self.published
