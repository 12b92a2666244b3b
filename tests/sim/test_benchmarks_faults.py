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
    assert r["as_expected"], r
    assert r["safe_after"] <= SAFE_WITHIN and "no feedback from" in r["told"], r


def test_small_can_loss_keeps_the_robot_standing_with_no_safe_mode():
    case = next(c for c in CASES if c.loss_rate == 0.01)
    r = trial(_args(), case, "double")
    assert r["as_expected"] and not r["fell"] and math.isnan(r["safe_after"]), r
