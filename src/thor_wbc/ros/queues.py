"""Queue policy and glue accounting shared by the stack's nodes (a 500 Hz loop on 2 cores).

* :func:`take_queued`: inside a subscription callback, take every further message already
  queued on that subscription (or another one of the node), saving one executor round trip
  per message.
* :func:`declare_skip_stale`: the node parameter ``skip_stale``. True (real time): answer only
  the newest complete sample and skip the older queued ones, so a node slower than the sensor
  rate does not work through a stale backlog and its latency stays bounded. False (default,
  lockstep): answer every sample exactly once, in stamp order.
* :func:`declare_period` / :func:`period_gate` / :class:`PeriodGate`: a node parameter ``<name>`` [s] of sim time
  that decimates an output or a step (real time: a supervisory step or a diagnostics topic
  need not run at the control rate). 0 (default, lockstep): every sample.
* :func:`set_polled` / :class:`CompletingTopicWake`: of the topics that make up one sample
  (the estimator's four sensor topics), wake the node only for the one whose message completes
  a sample; the others are polled (taken with :func:`take_queued` in that callback). Each wake
  costs the node's thread a wait-set build, a wait and context switches; up to three per
  sample are saved (fewer in real time, where a busy node finds several queued already).
* :class:`LoopStats`: samples answered, skipped and decimated, and wall time spent per callback
  section (``time.perf_counter_ns``), logged once when the node shuts down and written as a
  structured record (:mod:`thor_wbc.ros.node_stats`) for tools to read.
"""
from __future__ import annotations

import math
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.subscription import Subscription

from thor_wbc.params import NodeParams, ParamDoc
from thor_wbc.ros.node_stats import stats_dir_from_env, write_stats_record
from thor_wbc.ros.params import declare_option

SKIP_STALE = "skip_stale"
SKIP_STALE_OPTION = (False, ParamDoc("real time: answer only the newest complete sample, skip (and count) older "
                                     "queued ones; false: answer every sample once, in stamp order (lockstep)",
                                     "bool"))
"""Default and doc of the ``skip_stale`` option (a node lists it in its ``PARAMS.options``)."""


def period_option(text: str) -> tuple[float, ParamDoc]:
    """Default (0: every sample) and doc of a decimation-period option ``text`` [s of sim time]."""
    return 0.0, ParamDoc(f"{text}; 0: every sample", "s of sim time", ge=0.0)


def declare_skip_stale(node: Node, params: NodeParams) -> bool:
    """Declare and return the node's ``skip_stale`` option (default False: answer every sample)."""
    return bool(declare_option(node, params, SKIP_STALE))


class PeriodGate:
    """Lets a sample through when its stamp is at least ``period`` [s] after the last one let through.

    ``period`` 0 lets every sample through. The first sample always passes, and so does one
    older than the last (time went back: a restarted simulator). ``last_ns`` is the stamp of
    the last sample let through (None before the first).
    """

    def __init__(self, period: float) -> None:
        self.period_ns = round(period * 1e9)
        self.last_ns: int | None = None

    def due(self, stamp_ns: int) -> bool:
        """True, and ``stamp_ns`` remembered, when the sample of ``stamp_ns`` is let through."""
        if self.period_ns and self.last_ns is not None and 0 <= stamp_ns - self.last_ns < self.period_ns:
            return False
        self.last_ns = stamp_ns
        return True


def declare_period(node: Node, params: NodeParams, name: str) -> PeriodGate:
    """Declare the period option ``name`` [s of sim time] of ``params.options`` (:func:`period_option`); its gate.

    Raises:
        ValueError: the period is negative or not finite.
    """
    return period_gate(name, declare_option(node, params, name))


def period_gate(name: str, period: float) -> PeriodGate:
    """The gate of the period parameter ``name`` [s] (0: every sample).

    Raises:
        ValueError: the period is negative or not finite.
    """
    period = float(period)
    if not (math.isfinite(period) and period >= 0.0):
        raise ValueError(f"parameter {name} must be a finite period >= 0 s, got {period}")
    return PeriodGate(period)


def take_queued(subscription: Subscription, with_info: bool = False) -> list:
    """Every message still queued on ``subscription``, oldest first; never waits.

    Uses the same take as rclpy's executor (``take_message`` on the subscription handle),
    so a message taken here is not delivered to the callback again. ``with_info``: pairs
    (message, message info), the info a dict with the DDS ``source_timestamp`` [ns] etc.
    """
    taken = []
    handle = subscription.handle
    with handle:
        while (got := handle.take_message(subscription.msg_type, subscription.raw)) is not None:
            taken.append(got if with_info else got[0])
    return taken


POLLED = "thor_polled"
"""Attribute of a subscription that :class:`thor_wbc.ros.executor.LeanExecutor` leaves out of its wait set."""


def set_polled(subscription: Subscription, polled: bool) -> None:
    """Mark ``subscription`` as polled: the node takes its messages itself (:func:`take_queued`
    from another callback), so :class:`~thor_wbc.ros.executor.LeanExecutor` does not wake for
    them. rclpy's own executors ignore the mark and call the callback for every message as usual."""
    setattr(subscription, POLLED, polled)


def is_polled(subscription: Subscription) -> bool:
    return bool(getattr(subscription, POLLED, False))


class CompletingTopicWake:
    """Wake a node only for the topic whose message completes its samples; poll the others.

    A sample is one message on each of ``subscriptions`` with the same stamp (slot i: the i-th
    subscription). The *trigger* is the slot whose message woke the node when a sample completed
    (a publisher that sends its topics in a fixed order: its last one). While the trigger is
    known and no incomplete sample already holds a trigger message, only the trigger
    subscription wakes the node; its callback takes what is queued on the others. Otherwise (at
    start, or when a message came after its sample's trigger message: another order) every
    subscription wakes it, until a sample completes again. So an order that changes costs
    wake-ups, never a sample.
    """

    def __init__(self, subscriptions: Sequence[Subscription]) -> None:
        self._subs = tuple(subscriptions)
        self.trigger: int | None = None
        self._waking: int | None = None      # the one slot that wakes the node (None: all)

    def update(self, completed_by: int | None, pending: Iterable[Sequence]) -> None:
        """After a callback filed what it took: ``completed_by``, the slot whose message woke it if
        a sample completed (None: none did); ``pending``, the incomplete samples left (one entry
        per slot, None where the message is still missing)."""
        if completed_by is not None:
            self.trigger = completed_by
        t = self.trigger
        if t is not None and any(entry[t] is not None for entry in pending):
            t = None                          # a sample waits for messages sent after its trigger's
        if t != self._waking:
            for slot, sub in enumerate(self._subs):
                set_polled(sub, t is not None and slot != t)
            self._waking = t


class LoopStats:
    """Counters and per-section wall times of one node's hot path, for the shutdown log and record.

    Attributes:
        answered: samples answered (an output published for them).
        skipped: samples not answered because a newer one was already queued (real time).
        decimated: samples not answered because they came less than the node's step period
            (a :class:`PeriodGate`) after the last answered one.
    """

    def __init__(self) -> None:
        self.answered = 0
        self.skipped = 0
        self.decimated = 0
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
        return (f"answered {self.answered} samples, skipped {self.skipped} stale, {self.decimated} decimated; "
                f"mean wall time: {sections or '-'}")

    def record(self, node: str, **counts: int) -> dict[str, Any]:
        """The figures of :meth:`summary` as one JSON-ready dict (the node's stats record)::

            {"node": ..., "answered": n, "skipped": n, "decimated": n,
             "sections": {name: {"calls": n, "total_ns": ns, "mean_us": us}}, **counts}

        ``counts``: the node's own further counters (e.g. the estimator's dropped samples).

        Raises:
            ValueError: a name in ``counts`` is one of the record's own keys.
        """
        out: dict[str, Any] = {
            "node": node, "answered": self.answered, "skipped": self.skipped, "decimated": self.decimated,
            "sections": {name: {"calls": self._calls[name], "total_ns": ns, "mean_us": ns / self._calls[name] / 1e3}
                         for name, ns in self._ns.items()}}
        clash = sorted(set(counts) & set(out))
        if clash:
            raise ValueError(f"counts {clash} would replace the record's own keys")
        return {**out, **counts}

    def write_record(self, node: str, **counts: int) -> Path | None:
        """Write :meth:`record` where :data:`~thor_wbc.ros.node_stats.STATS_DIR_ENV` says (call it once,
        at shutdown); returns the file, or None when that variable is unset (no record asked for)."""
        directory = stats_dir_from_env()
        return None if directory is None else write_stats_record(directory, self.record(node, **counts))
