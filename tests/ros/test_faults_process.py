"""The fault campaign's process cases (scripts/bench.py faults, benchmarks.faults_process): the
simulator stalled for a second in lockstep leaves the robot standing and the case says so."""
from __future__ import annotations

import pytest

from benchmarks.faults_process import PROCESS_CASES, trial

pytestmark = pytest.mark.ros


@pytest.mark.slow(minutes=2)
def test_a_stalled_simulator_in_lockstep_is_waited_for_and_the_robot_stands(domain_id):
    index, case = next((i, c) for i, c in enumerate(PROCESS_CASES) if c.stall)
    r = trial(case, index, domain_id)
    assert r["as_expected"] and not r["fell"] and r["min_com_height"] > 0.85, r
