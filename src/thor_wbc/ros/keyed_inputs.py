"""Inputs keyed by the sample they were produced for: the lockstep rule that makes a node's
answer to sample k independent of when its inputs happened to arrive.

A node that answers sensor sample k with side inputs from other nodes (the estimator: the
controller's q̈ and the behaviour's contact set) takes the ones those nodes produced for the
sample it answered before, k−1, and waits for them if they are not in yet. Waiting is bounded
by a wall-clock timeout per input: an input that does not come (a swapped node that does not
publish it) is reported once and from then on taken as it arrives, so the loop never stalls on
it, at the price of reproducibility, which the report says. ROS-free; the estimator node uses it.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


class KeyedInputs:
    """Messages of named inputs filed under the sample stamp they answer.

    Args:
        names: the inputs (e.g. topic names).
        timeout: wall seconds to wait for one before giving up on it (reported through ``report``).
        report: called once per input given up, with a sentence saying what happened.
        clock: the wall clock (tests pass their own).
    """

    def __init__(self, names: tuple[str, ...], timeout: float, report: Callable[[str], None],
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._by_stamp: dict[str, dict[int, Any]] = {n: {} for n in names}
        self._newest: dict[str, Any] = {}
        self.timeout = float(timeout)
        self._report = report
        self._clock = clock
        self.given_up: set[str] = set()
        self._waiting_since: dict[str, float] = {}
        self.waits = 0                  # answers that had to wait for an input

    def put(self, name: str, stamp_ns: int, value: Any) -> None:
        """File ``value`` of input ``name`` produced for the sample ``stamp_ns`` (a later one for the same
        stamp replaces it)."""
        self._by_stamp[name][stamp_ns] = value
        self._newest[name] = value

    def newest(self, name: str) -> Any:
        """The last value of ``name`` that arrived, whatever its stamp (None: none yet)."""
        return self._newest.get(name)

    def get(self, name: str, stamp_ns: int, published: Callable[[], bool] = lambda: True) -> tuple[bool, Any]:
        """``(ready, value)`` of ``name`` for the sample ``stamp_ns``.

        Ready with the keyed value when it is in; ready with the newest one when the input was given
        up or, while it is missing, ``published()`` says nobody publishes it; otherwise not ready, and
        after ``timeout`` of waiting the input is given up (reported) and the newest value returned."""
        if name in self.given_up:
            return True, self._newest.get(name)
        if stamp_ns in self._by_stamp[name]:
            self._waiting_since.pop(name, None)
            return True, self._by_stamp[name][stamp_ns]
        if not published():
            return True, self._newest.get(name)
        now = self._clock()
        since = self._waiting_since.setdefault(name, now)
        if since == now:
            self.waits += 1
        if now - since < self.timeout:
            return False, None
        self.given_up.add(name)
        self._waiting_since.pop(name, None)
        self._report(f"{name} for the sample t={stamp_ns * 1e-9:.4f} s did not come within {self.timeout:g} s: "
                     f"{name} is taken as it arrives from now on, so this run is not reproducible")
        return True, self._newest.get(name)

    def forget_before(self, stamp_ns: int, names: tuple[str, ...] | None = None) -> None:
        """Drop values of ``names`` (default: all) filed under stamps older than ``stamp_ns``."""
        for name in names or tuple(self._by_stamp):
            by = self._by_stamp[name]
            for old in [s for s in by if s < stamp_ns]:
                del by[old]
