"""The fault campaign's harness (scripts/bench.py faults): a silent leg drive puts every drive in
safe damping within the stated bound and says why; small CAN loss changes nothing (issue 23)."""
from __future__ import annotations

import argparse
import math

from benchmarks.faults import CASES, SAFE_WITHIN, trial


def _args(**kw) -> argparse.Namespace:
    return argparse.Namespace(**{"settle": 0.5, "fault_time": 0.5, "observe": 0.2, **kw})


def test_a_silent_leg_drive_is_safe_damping_within_the_bound_and_reported():
    case = next(c for c in CASES if c.silent == "leg")
    r = trial(_args(), case, "double")
    assert r["as_expected"] is True, r
    assert r["safe_after"] <= SAFE_WITHIN and "no feedback from" in r["told"], r
    # the --json entry of a case: its expected outcome, the actual one and whether they agree
    assert r["expected"].startswith("safe damping within") and "safe damping after 20 ms" in r["actual"], r


def test_small_can_loss_keeps_the_robot_standing_with_no_safe_mode():
    case = next(c for c in CASES if c.loss_rate == 0.01)
    r = trial(_args(), case, "double")
    assert r["as_expected"] and not r["fell"] and math.isnan(r["safe_after"]), r


def test_a_frozen_imu_is_a_safe_stop_within_its_bound_and_says_why():
    case = next(c for c in CASES if c.sensor == "imu" and c.sensor_fault == "frozen")
    r = trial(_args(), case, "double")
    assert r["as_expected"] and r["safe_after"] <= case.safe_bound, r
    assert "IMU frozen" in r["told"], r


def test_a_frozen_sole_ft_keeps_the_robot_standing():
    case = next(c for c in CASES if c.sensor == "ft_left" and c.sensor_fault == "frozen")
    r = trial(_args(), case, "double")
    assert r["as_expected"] and not r["fell"], r


def test_a_silent_arm_drive_leaves_that_arm_limp_and_the_robot_standing():
    case = next(c for c in CASES if c.silent == "arm")
    r = trial(_args(), case, "single")
    assert r["as_expected"] and not r["fell"], r
    assert r["told"].startswith("degraded: l_upper_arm"), r


def test_can_delay_jitter_keeps_the_robot_standing():
    case = next(c for c in CASES if c.jitter_s > 0)
    r = trial(_args(), case, "double")
    assert r["as_expected"] and r["actual"] == "stood, no safe mode", r
