"""Capture steps in the in-process closed loop: a sideways push on one foot that only a step survives."""
from __future__ import annotations

import copy

import numpy as np

from sim_bridge.closed_loop import ClosedLoop
from thor_wbc.params import load_params


def _push_on_one_foot(capture: bool) -> tuple[ClosedLoop, object]:
    params = copy.deepcopy(load_params("behavior"))
    params["capture"]["in_single_support"] = capture
    loop = ClosedLoop("ideal", behavior_params=params)
    assert loop.reach_single_support("left", settle=0.5)
    loop.run(0.3)
    loop.push(np.array([0.0, -300.0, 0.0]), 0.1, point=np.array([0.0, 0.1, 0.0]))     # 30 N s to the right
    return loop, loop.run(2.5)


def test_a_sideways_push_on_one_foot_is_caught_by_a_step_and_falls_without_one():
    loop, st = _push_on_one_foot(capture=True)
    try:
        assert not st.fell and loop.behavior.status.ok, loop.behavior.status
        assert loop.behavior.capture_steps >= 1
        assert loop.behavior.state in ("shifting_to_center", "double_support")
        assert loop.behavior.dcm_error() < 0.05 and st.pelvis_tilt < 0.35
    finally:
        loop.close()
    loop, st = _push_on_one_foot(capture=False)
    try:
        assert st.fell and loop.behavior.capture_steps == 0
    finally:
        loop.close()
