"""CompletingTopicWake: a node waits only on the topic that completes its samples, and loses none."""
from __future__ import annotations

from thor_wbc.ros.queues import CompletingTopicWake, is_polled

N_TOPICS = 4


class _Sub:
    """Stands for an rclpy subscription: a queue of stamps (the mark is set as an attribute)."""

    def __init__(self) -> None:
        self.queue: list[int] = []


class _Node:
    """The estimator's filing logic, reduced to stamps: a sample completes once all topics are in."""

    def __init__(self) -> None:
        self.subs = [_Sub() for _ in range(N_TOPICS)]
        self.wake = CompletingTopicWake(self.subs)
        self.pending: dict[int, list] = {}
        self.answered: list[int] = []
        self.wakes = 0

    def deliver(self, slot: int, stamp: int) -> None:
        """A message arrives; the executor calls back only when its subscription is not polled."""
        self.subs[slot].queue.append(stamp)
        if not is_polled(self.subs[slot]):
            self._callback(slot)

    def _callback(self, slot: int) -> None:
        self.wakes += 1
        completed = False
        for other, sub in enumerate(self.subs):   # the callback takes what is queued everywhere
            for stamp in sub.queue:
                entry = self.pending.setdefault(stamp, [None] * N_TOPICS)
                entry[other] = stamp
                if all(m is not None for m in entry):
                    self.answered.append(stamp)
                    del self.pending[stamp]
                    completed = True
            sub.queue.clear()
        self.wake.update(slot if completed else None, self.pending.values())


def _run(orders: list[list[int]]) -> _Node:
    node = _Node()
    for stamp, order in enumerate(orders):
        for slot in order:
            node.deliver(slot, stamp)
    return node


def test_a_fixed_order_wakes_the_node_once_per_sample_after_the_first():
    node = _run([[0, 1, 2, 3]] * 50)
    assert node.answered == list(range(50))
    assert node.wake.trigger == 3
    assert [is_polled(s) for s in node.subs] == [True, True, True, False]
    assert node.wakes == 4 + 49, "the first sample wakes it on every topic, then only the last one"


def test_an_order_that_changes_costs_wakes_but_never_a_sample():
    forward, backward, shuffled = [0, 1, 2, 3], [3, 2, 1, 0], [2, 0, 3, 1]
    orders = [forward, backward, shuffled, forward, forward, backward, backward] * 5
    node = _run(orders)
    assert node.answered == list(range(len(orders))), "every sample answered once, in order"
    assert not node.pending
    assert len(orders) < node.wakes < N_TOPICS * len(orders)


def test_a_sample_missing_its_trigger_message_does_not_stall_the_next_ones():
    """The trigger topic's message of one sample is lost: that sample stays incomplete, the next
    trigger message wakes the node and the samples after it are answered."""
    node = _run([[0, 1, 2, 3]] * 3 + [[0, 1, 2]] + [[0, 1, 2, 3]] * 3)
    assert node.answered == [0, 1, 2, 4, 5, 6]
    assert list(node.pending) == [3]
