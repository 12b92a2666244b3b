"""Queue policy and glue accounting shared by the stack's nodes (issue 6: a 500 Hz loop).

* :func:`take_queued`: inside a subscription callback, take every further message already
  queued on that subscription (or another one of the node), saving one executor round trip
  per message.
* :func:`declare_skip_stale`: the node parameter ``skip_stale``. True (real time): answer only
  the newest complete sample and skip the older queued ones, so a node slower than the sensor
  rate does not work through a stale backlog and its latency stays bounded. False (default,
  lockstep): answer every sample exactly once, in stamp order.
* :class:`LoopStats`: samples answered and skipped, and wall time spent per callback section
  (``time.perf_counter_ns``), logged once when the node shuts down.
"""
from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.subscription import Subscription

SKIP_STALE = "skip_stale"


def declare_skip_stale(node: Node) -> bool:
    """Declare and return the node's ``skip_stale`` parameter (default False: answer every sample)."""
    return bool(node.declare_parameter(SKIP_STALE, False, ParameterDescriptor(
        description="real time: answer only the newest complete sample, skip (and count) older queued ones; "
                    "false: answer every sample once, in stamp order (lockstep)")).value)


def take_queued(subscription: Subscription) -> list:
    """Every message still queued on ``subscription``, oldest first; never waits.

    Uses the same take as rclpy's executor (``take_message`` on the subscription handle),
    so a message taken here is not delivered to the callback again.
    """
    taken = []
    handle = subscription.handle
    with handle:
        while (got := handle.take_message(subscription.msg_type, subscription.raw)) is not None:
            taken.append(got[0])
    return taken


class LoopStats:
    """Counters and per-section wall times of one node's hot path, for the shutdown log.

    Attributes:
        answered: samples answered (an output published for them).
        skipped: samples not answered because a newer one was already queued (real time).
    """

    def __init__(self) -> None:
        self.answered = 0
        self.skipped = 0
        self._ns: dict[str, int] = {}
        self._calls: dict[str, int] = {}

    @contextmanager
    def timed(self, section: str) -> Iterator[None]:
        """Add the wall time of the ``with`` body to ``section``."""
        t0 = time.perf_counter_ns()
        try:
            yield
        finally:
            self._ns[section] = self._ns.get(section, 0) + time.perf_counter_ns() - t0
            self._calls[section] = self._calls.get(section, 0) + 1

    def summary(self) -> str:
        """One line: counts, then mean wall time per call of every section [us]."""
        sections = ", ".join(f"{name} {self._ns[name] / self._calls[name] / 1e3:.0f} us x{self._calls[name]}"
                             for name in self._ns)
        return f"answered {self.answered} samples, skipped {self.skipped} stale; mean wall time: {sections or '-'}"
