"""``/drives/state``: the drives' mode, published (latched) and logged once each time it changes.

The 10 Hz ``/drives/diagnostics`` says a safe stop up to 100 ms late; this says it in the control
period it happens, so an operator, a recorder and the runner see a fall's cause at once.
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

NAME = "sim_bridge/drives"


class DriveStateReporter:
    """Checks ``mode_state()`` (the drive path's (level, message)) once per published sample; on
    change publishes and logs it. A callable, because a reset builds a new drive path."""

    def __init__(self, mode_state, publisher, logger) -> None:
        self.mode_state, self.publisher, self.logger = mode_state, publisher, logger
        self.last: tuple[int, str] | None = None

    def check(self, stamp, sim_time: float) -> None:
        """Publish the mode at sim time ``stamp`` (``builtin_interfaces/Time``) if it changed."""
        state = self.mode_state()
        if state == self.last:
            return
        level, message = state
        before = "start" if self.last is None else self.last[1]
        self.last = state
        status = DiagnosticStatus(level=bytes([level]), name=NAME, message=message,
                                  values=[KeyValue(key="sim_time", value=f"{sim_time:.4f}"),
                                          KeyValue(key="before", value=before)])
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = stamp
        self.publisher.publish(arr)
        text = f"drives at t={sim_time:.4f} s: {message} (was: {before})"
        if level:                       # rclpy: one severity per call site
            self.logger.warning(text)
        else:
            self.logger.info(text)
