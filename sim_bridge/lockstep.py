"""Timing protocols between the simulator and the controller (ROS-free).

Lockstep: the simulator publishes the sample of stamp ``t_k`` and waits for the command
whose ``sensor_stamp == t_k``; only that command advances the simulation by one control
period (then ``t_{k+1}`` is published). Older or unexpected stamps are counted and ignored,
so the sequence of states depends only on the commands, never on the machine load.

Real time: the simulator runs on the wall clock and uses the newest command; a command
whose sensor stamp is older than ``command_timeout`` (sim time) puts the drives into safe
damping.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Verdict(Enum):
    """What the lockstep gate does with an offered command."""

    ACCEPT = "accept"      # answers the awaited sample: step
    STALE = "stale"        # answers an older sample (duplicate, late)
    FUTURE = "future"      # stamp of a sample not published yet: a bug upstream


@dataclass
class LockstepGate:
    """The awaited sensor stamp and counters of ignored commands."""

    awaited_ns: int = 0
    stale: int = 0
    future: int = 0

    def expect(self, stamp_ns: int) -> None:
        """A sample with ``stamp_ns`` was published: wait for its command."""
        self.awaited_ns = stamp_ns

    def offer(self, sensor_stamp_ns: int) -> Verdict:
        if sensor_stamp_ns == self.awaited_ns:
            return Verdict.ACCEPT
        if sensor_stamp_ns < self.awaited_ns:
            self.stale += 1
            return Verdict.STALE
        self.future += 1
        return Verdict.FUTURE


@dataclass
class CommandWatchdog:
    """Real-time mode: is the newest command recent enough?

    Attributes:
        timeout_ns: largest accepted ``t_now - sensor_stamp`` [ns].
        last_stamp_ns: sensor stamp of the newest command, ``None`` before the first.
        timeouts: times the watchdog tripped (transitions into safe damping).
    """

    timeout_ns: int
    last_stamp_ns: int | None = None
    tripped: bool = True
    timeouts: int = 0

    def command_received(self, sensor_stamp_ns: int) -> None:
        if self.last_stamp_ns is None or sensor_stamp_ns > self.last_stamp_ns:
            self.last_stamp_ns = sensor_stamp_ns

    def age_ns(self, now_ns: int) -> int | None:
        return None if self.last_stamp_ns is None else now_ns - self.last_stamp_ns

    def check(self, now_ns: int) -> bool:
        """True while the newest command is fresh; counts each fresh → stale transition."""
        age = self.age_ns(now_ns)
        fresh = age is not None and age <= self.timeout_ns
        if not fresh and not self.tripped and self.last_stamp_ns is not None:
            self.timeouts += 1
        self.tripped = not fresh
        return fresh
