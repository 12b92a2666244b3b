"""Throttled node logging that costs next to nothing while it suppresses.

rclpy's own filter (``logger.error(msg, throttle_duration_sec=2.0)``) decides to suppress a
message only after it has identified the call site with ``inspect.getframeinfo``, which looks
the caller's module up and reads its source: about 2 ms per call here with the stack's ~1200
modules loaded, suppressed or not. A node that reports a fault once per 500 Hz sample (the
estimator after a fall, a stream of malformed commands) then spends a whole core on logging,
exactly when it should be answering quickly. :class:`ThrottledLog` keeps one timer per message
key and calls the rclpy logger only for a message that will be printed; that message says how
many of its kind were suppressed since the previous one.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol


class _Logger(Protocol):
    def info(self, message: str) -> object: ...
    def warning(self, message: str) -> object: ...
    def error(self, message: str) -> object: ...


class ThrottledLog:
    """At most one message per key every ``period`` seconds of the monotonic clock.

    Args:
        logger: a node's ``get_logger()`` (anything with ``info``/``warning``/``error``).
        period: default throttle interval [s] (> 0).
        clock: monotonic time source [s] (tests pass a fake one).

    Typical use, in a callback that may fail at the sample rate::

        self._log = ThrottledLog(self.get_logger(), period=2.0)
        ...
        self._log.error("bad sample", f"sample t={t:.4f} s not answered: {exc}")
    """

    def __init__(self, logger: _Logger, period: float = 2.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not period > 0.0:
            raise ValueError(f"throttle period must be > 0 s, got {period}")
        self._logger = logger
        self._period = float(period)
        self._clock = clock
        self._next: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    # rclpy keys its per-call-site logging state on the caller's line and refuses a change of
    # severity there: each severity is written from its own line.
    def info(self, key: str, message: str, period: float | None = None) -> bool:
        """Log ``message`` at INFO unless ``key`` was logged less than ``period`` ago; True if logged."""
        text = self._admit(key, message, period)
        if text is not None:
            self._logger.info(text)
        return text is not None

    def warning(self, key: str, message: str, period: float | None = None) -> bool:
        """As :meth:`info`, at WARN."""
        text = self._admit(key, message, period)
        if text is not None:
            self._logger.warning(text)
        return text is not None

    def error(self, key: str, message: str, period: float | None = None) -> bool:
        """As :meth:`info`, at ERROR."""
        text = self._admit(key, message, period)
        if text is not None:
            self._logger.error(text)
        return text is not None

    def suppressed(self, key: str) -> int:
        """Messages of ``key`` suppressed since the last one logged."""
        return self._suppressed.get(key, 0)

    def _admit(self, key: str, message: str, period: float | None) -> str | None:
        """The text to log now (with the suppressed count), or None while ``key`` is throttled."""
        now = self._clock()
        if now < self._next.get(key, -float("inf")):
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return None
        self._next[key] = now + (self._period if period is None else float(period))
        skipped = self._suppressed.pop(key, 0)
        return f"{message} [{skipped} more like this suppressed]" if skipped else message
