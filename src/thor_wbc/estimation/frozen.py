"""A sensor stream that repeats itself bit for bit: frozen (a stuck driver, a dead bus).

A live IMU's rates carry noise, and of 30 encoders on series-elastic joints some always move by
an LSB, so consecutive samples never repeat exactly (measured: docs/experiments/faults.md). A stream whose values have not changed for ``limit`` samples is taken as
frozen, and the estimate built on it as invalid: the supervisor then stops the robot safely
instead of balancing on a stale orientation or stale joint angles. The sole F/T is not checked
this way (a foot in the air can read a constant zero).
"""
from __future__ import annotations

import numpy as np


class FrozenStream:
    """Counts how many consecutive samples repeated the previous one exactly."""

    def __init__(self, size: int, limit: int) -> None:
        self.limit = int(limit)            # 0: never frozen
        self._last = np.full(size, np.nan)
        self.repeats = 0

    def update(self, *parts: np.ndarray) -> bool:
        """Take one sample (the concatenation of ``parts``); True while the stream is frozen."""
        values = np.concatenate(parts)
        if np.array_equal(values, self._last):
            self.repeats += 1
        else:
            self.repeats = 0
            np.copyto(self._last, values)
        return 0 < self.limit <= self.repeats

    def reset(self) -> None:
        self._last[:] = np.nan
        self.repeats = 0
