"""The recorder gets every latched message whether it starts before or after the latched
publishers, 20 times each beside a CPU hog, records their QoS, and a replay re-latches them (issue 23)."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from thor_wbc.ros.bag import loss_summary

pytestmark = [pytest.mark.ros, pytest.mark.alone]   # its CPU hogs would slow the other worker's tests
PUBLISHER = Path(__file__).resolve().parents[1] / "nodes" / "latched_publisher.py"
TOPICS = ("/behavior/contacts", "/planner/status", "/planner/footsteps")
K = 4                 # messages per topic and repetition
PLANS_KEPT = 4        # qos.PLANS_DEPTH: a late joiner of /planner/footsteps gets the last four
REPETITIONS = 20


class Recorder:
    """A BagRecorder on its own participant, spun from the test."""

    def __init__(self, path: Path) -> None:
        import rclpy

        from thor_wbc.ros.bag import BagRecorder
        from thor_wbc.ros.executor import LeanExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[])
        self.node = rclpy.create_node("bag_recorder", context=self.context, start_parameter_services=False)
        self.path = path
        self.bag = BagRecorder(self.node, path, topics=list(TOPICS))
        self.executor = LeanExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.bag.discover()

    def spin_until(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        next_discover = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() >= next_discover:
                self.bag.discover()
                next_discover = time.monotonic() + 1.0
            self.executor.spin_once(timeout_sec=0.02)
            if predicate():
                return True
        return False

    def received(self, want: dict[str, list[int]]) -> bool:
        return all(t in self.bag.counts and self.bag.counts[t].received >= len(w) for t, w in want.items())

    def close(self):
        """Finish the bag; (its accounting, the header.stamp.sec of each message in it per topic)."""
        from rclpy.serialization import deserialize_message

        from thor_wbc.ros.bag import read_bag
        from thor_wbc.ros.graph import message_class

        counts = self.bag.close()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
        contents = read_bag(self.path)
        stamps: dict[str, list[int]] = {t: [] for t in TOPICS}
        for m in contents.messages:
            stamps[m.topic].append(deserialize_message(m.data, message_class(m.type)).header.stamp.sec)
        return counts, stamps


def _expected(mode: str, topic: str) -> list[int]:
    if mode == "before":
        return list(range(1, K + 1))
    # a late joiner gets the publisher's history: the latched last value, the plans' last four
    return list(range(max(1, K - PLANS_KEPT + 1), K + 1)) if topic == "/planner/footsteps" else [K]


def _answer(proc, timeout: float = 60.0) -> str:
    import select
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    assert ready, "the latched publisher did not answer"
    return proc.stdout.readline().strip()


@pytest.mark.slow(minutes=2)
def test_every_latched_message_is_recorded_before_and_after_its_publisher_starts_and_replays_latched(
        domain_id, tmp_path):
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 2)]
    pub = subprocess.Popen([sys.executable, str(PUBLISHER)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                           text=True, env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)))
    failures = []
    try:
        for rep in range(REPETITIONS):
            for mode in ("before", "after"):
                bag = tmp_path / f"{mode}{rep}"
                if mode == "before":
                    rec = Recorder(bag)
                    pub.stdin.write(f"before {K}\n")
                    pub.stdin.flush()
                    answer = _answer(pub)
                else:
                    pub.stdin.write(f"after {K}\n")
                    pub.stdin.flush()
                    answer = _answer(pub)
                    rec = Recorder(bag)
                want = {t: _expected(mode, t) for t in TOPICS}
                rec.spin_until(lambda: rec.received(want), 20)
                rec.spin_until(lambda: False, 0.1)      # anything more that would come
                counts, stamps = rec.close()
                if answer != "published" or stamps != want:
                    failures.append(f"{mode} #{rep}: {answer}; got {stamps}, want {want}")
                assert "LOST" not in loss_summary(counts), (mode, rep, loss_summary(counts))
                pub.stdin.write("drop\n")
                pub.stdin.flush()
                assert _answer(pub) == "dropped"
    finally:
        for p in (pub, *hogs):
            p.kill()
            p.wait()
    assert not failures, f"{len(failures)} of {2 * REPETITIONS} recordings missed latched messages:\n" + \
        "\n".join(failures)
    _replay_relatches(tmp_path / "before0", domain_id)


def _replay_relatches(bag: Path, domain_id: int) -> None:
    """The bag's QoS says latched; replayed, a subscriber that joins after the replay still gets the
    last message of each topic (the plans: the last four)."""
    import rclpy
    import yaml
    from rclpy.executors import SingleThreadedExecutor

    from thor_msgs.msg import BehaviorStatus, ContactState, FootstepPlan
    from thor_wbc.ros.bag import BagReplayer, read_bag
    from thor_wbc.ros.qos import qos

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    durability = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
                  for t in meta["topics_with_message_count"]}
    for name in TOPICS:
        assert "durability: 1" in str(durability[name]) or "transient_local" in str(durability[name]).lower(), \
            f"{name}: metadata.yaml does not say latched: {durability[name]!r}"

    contents = read_bag(bag)
    assert contents.latched == set(TOPICS), contents.latched
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    try:
        node = rclpy.create_node("bag_replayer", context=ctx, start_parameter_services=False)
        BagReplayer(node, contents, rate=50.0).play()
        late = rclpy.create_node("late_subscriber", context=ctx, start_parameter_services=False)
        got: dict[str, list[int]] = {t: [] for t in TOPICS}
        for name, cls, q in (("/behavior/contacts", ContactState, "latched"),
                             ("/planner/status", BehaviorStatus, "latched"), ("/planner/footsteps", FootstepPlan, "plans")):
            late.create_subscription(cls, name, lambda m, name=name: got[name].append(m.header.stamp.sec), qos(q))
        want = {t: _expected("after", t) for t in TOPICS}
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(late)
        deadline = time.monotonic() + 20
        while got != want and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert got == want, f"the replayed bag did not re-latch: got {got}, want {want}"
    finally:
        rclpy.try_shutdown(context=ctx)
