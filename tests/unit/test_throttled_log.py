"""ThrottledLog: suppressed messages never reach the rclpy logger (whose own throttle filter
inspects the caller's source on every call, ~2 ms, even for messages it then suppresses)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from thor_wbc.ros.throttled_log import ThrottledLog

REPO = Path(__file__).resolve().parents[2]


class FakeLogger:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, message: str) -> None:
        self.lines.append(("info", message))

    def warning(self, message: str) -> None:
        self.lines.append(("warning", message))

    def error(self, message: str) -> None:
        self.lines.append(("error", message))


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_one_message_per_key_and_period_with_the_suppressed_count():
    logger, clock = FakeLogger(), FakeClock()
    log = ThrottledLog(logger, period=2.0, clock=clock)
    assert log.error("bad", "first")
    for k in range(5):
        clock.t += 0.3
        assert not log.error("bad", f"repeat {k}")
    assert logger.lines == [("error", "first")]
    assert log.suppressed("bad") == 5
    clock.t += 0.6  # 2.1 s after the first
    assert log.error("bad", "again")
    assert logger.lines[-1] == ("error", "again [5 more like this suppressed]")
    assert log.suppressed("bad") == 0


def test_keys_are_independent_and_period_can_be_overridden():
    logger, clock = FakeLogger(), FakeClock()
    log = ThrottledLog(logger, period=1.0, clock=clock)
    assert log.warning("a", "a1")
    assert log.info("b", "b1")
    assert log.warning("slow", "s1", period=5.0)
    clock.t += 1.5
    assert log.warning("a", "a2")
    assert not log.warning("slow", "s2", period=5.0)
    assert [m for _, m in logger.lines] == ["a1", "b1", "s1", "a2"]
    assert [s for s, _ in logger.lines] == ["warning", "info", "warning", "warning"]


@pytest.mark.parametrize("period", [0.0, -1.0, float("nan")])
def test_a_period_that_is_not_positive_is_refused(period):
    with pytest.raises(ValueError, match="period"):
        ThrottledLog(FakeLogger(), period=period)


def test_no_node_uses_rclpy_throttle_filters():
    """The nodes' per-sample error paths go through ThrottledLog, not rclpy's filters."""
    pattern = re.compile(r"throttle_duration_sec|skip_first\s*=|once\s*=\s*True")
    offenders = [f"{p.relative_to(REPO)}:{i}" for root in ("src", "sim_bridge", "scripts")
                 for p in (REPO / root).rglob("*.py") if p.name != "throttled_log.py"
                 for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert offenders == []


def test_severities_mix_on_a_real_rclpy_logger():
    """rclpy refuses a severity change at one call site: each severity must log from its own line."""
    import rclpy.logging

    log = ThrottledLog(rclpy.logging.get_logger("throttled_log_test"), period=1e-9)
    for _ in range(2):
        assert log.info("a", "info")
        assert log.warning("b", "warning")
        assert log.error("c", "error")
