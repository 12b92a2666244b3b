"""Publishes the contract's latched topics on command, each time as a new participant (issue 23).

Reads lines from stdin:

* ``before K``: a new participant publishes message 1 at once (as a node latches its value when it
  starts), waits until every topic has a subscriber plus 0.2 s, then messages 2..K 50 ms apart;
* ``after K``: a new participant publishes messages 1..K 20 ms apart at once;
* ``drop``: the participant goes away.

Message i carries ``header.stamp.sec = i``; each command is answered with one line on stdout.
"""
from __future__ import annotations

import sys
import time

import rclpy
from rclpy.node import Node

from thor_msgs.msg import BehaviorStatus, ContactState, FootstepPlan
from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.qos import qos

TOPICS = ((itf.CONTACTS, ContactState), (itf.PLANNER_STATUS, BehaviorStatus), (itf.FOOTSTEPS, FootstepPlan))


class Participant:
    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[])
        self.node = Node("latched_publisher", context=self.context, start_parameter_services=False)
        self.pubs = [(self.node.create_publisher(cls, t.name, qos(t.qos)), cls) for t, cls in TOPICS]

    def publish(self, i: int) -> None:
        for pub, cls in self.pubs:
            msg = cls()
            msg.header.stamp.sec = i
            pub.publish(msg)

    def wait_subscribed(self, timeout: float = 30.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(pub.get_subscription_count() > 0 for pub, _ in self.pubs):
                return True
            time.sleep(0.01)
        return False

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def main() -> None:
    current = None
    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        if current is not None and words[0] in ("before", "after", "drop"):
            current.close()
            current = None
        if words[0] == "drop":
            print("dropped", flush=True)
            continue
        k = int(words[1])
        current = Participant()
        if words[0] == "before":
            current.publish(1)
            ok = current.wait_subscribed()
            time.sleep(0.2)
            for i in range(2, k + 1):
                current.publish(i)
                time.sleep(0.05)
            print("published" if ok else "no subscriber", flush=True)
        else:
            for i in range(1, k + 1):
                current.publish(i)
                time.sleep(0.02)
            print("published", flush=True)
    if current is not None:
        current.close()


if __name__ == "__main__":
    main()
