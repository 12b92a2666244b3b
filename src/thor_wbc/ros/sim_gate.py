"""A scripted operator's hold on a gated lockstep simulation (``sim_bridge`` ``lockstep.gated``).

The simulator steps only up to the sim time last sent on ``/sim/run_until``. The operator moves
it forward, waits until the behaviour has answered the last sample the simulator may publish
(``/behavior/status``), and acts on a held robot: a request it sends then takes effect at the
next sample in every run, whatever the machine load. That is what makes two runs of the same
scenario identical (scripts/demo.py; docs/interfaces.md, "Reproducible runs").
"""
from __future__ import annotations

import time
from collections.abc import Callable

from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.convert import ns_to_stamp, stamp_to_ns
from thor_wbc.ros.qos import qos


class SimGateError(RuntimeError):
    """The stack did not answer the held samples in time (a node stalled or died)."""


class SimGate:
    """Hold and advance a gated simulation; ``t_ns`` is the sim time it is held at.

    Args:
        node: an rclpy node of the operator's (publishes ``/sim/run_until``, reads ``/behavior/status``).
        spin: spins that node's executor once (a short timeout).
        period_ns: the simulator's control period.
        check: called while waiting (e.g. the runner's dead-node check; raises to abort).
        timeout: wall seconds a single advance may take before :class:`SimGateError`.
        on_status: called with every ``/behavior/status`` before it counts as answered (so what
            the caller knows of the behaviour is that of the held sample once an advance returns).
    """

    def __init__(self, node, spin: Callable[[], None], period_ns: int, check: Callable[[], None] = lambda: None,
                 timeout: float = 120.0, on_status: Callable[[object], None] = lambda msg: None) -> None:
        from rosgraph_msgs.msg import Clock
        from thor_msgs.msg import BehaviorStatus

        self._spin, self._check, self.timeout, self._on_status_cb = spin, check, timeout, on_status
        self.period_ns = int(period_ns)
        self.answered_ns = -1                 # the newest sample the behaviour answered
        self.t_ns = 0                         # the sim time the simulator is held at
        self._msg = Clock()
        self._pub = node.create_publisher(Clock, itf.RUN_UNTIL.name, qos(itf.RUN_UNTIL.qos))
        self._sub = node.create_subscription(BehaviorStatus, itf.BEHAVIOR_STATUS.name, self._on_status,
                                             qos(itf.BEHAVIOR_STATUS.qos))

    def _on_status(self, msg) -> None:
        self._on_status_cb(msg)
        self.answered_ns = max(self.answered_ns, stamp_to_ns(msg.sensor_stamp))

    def wait_first(self) -> int:
        """Connect, let the simulator take its first step and wait until the behaviour has answered
        it (the first sample's answers went out before this operator listened); the held time [ns]."""
        self._wait(lambda: self._sub.get_publisher_count() > 0 and self._pub.get_subscription_count() > 0,
                   "a connection to the behaviour and the simulator")
        end = time.monotonic() + 0.5                     # both ends of each connection matched
        while time.monotonic() < end:
            self._spin()
        self.t_ns = max(0, self.answered_ns)
        return self.advance(self.t_ns + self.period_ns)

    def advance(self, to_ns: int) -> int:
        """Let the simulator run to ``to_ns`` (rounded down to whole periods) and wait until that
        sample is answered; return the new held time [ns]."""
        target = max(self.t_ns, self.t_ns + (to_ns - self.t_ns) // self.period_ns * self.period_ns)
        if target > self.t_ns:
            self._msg.clock = ns_to_stamp(target)
            self._pub.publish(self._msg)
            self._wait(lambda: self.answered_ns >= target, f"the sample t={target * 1e-9:.3f} s")
            self.t_ns = target
        return self.t_ns

    def release(self) -> None:
        """Let the simulator run free (as far as a 64-bit stamp goes)."""
        self._msg.clock = ns_to_stamp((2**31 - 1) * 1_000_000_000)
        self._pub.publish(self._msg)

    def _wait(self, done: Callable[[], bool], what: str) -> None:
        deadline = time.monotonic() + self.timeout
        while not done():
            self._spin()
            self._check()
            if time.monotonic() > deadline:
                raise SimGateError(f"the behaviour did not answer {what} within {self.timeout:g} s "
                                   f"(newest answered: t={self.answered_ns * 1e-9:.3f} s): a node stalled")
