"""Closed-loop balance with ideal torque drives: SimCore → StateEstimator → StandBehavior →
WholeBodyController → SimCore at 500 Hz (ground truth only for evaluation)."""
from __future__ import annotations

import pytest

from sim_bridge.closed_loop import PELVIS_BACK, ClosedLoop


def test_double_support_stands_still_and_the_estimate_tracks_the_truth():
    loop = ClosedLoop("ideal")
    st = loop.run(5.0)
    assert not st.fell, f"fell at {st.fall_time:.2f} s"
    assert st.com_drift_xy < 0.01, f"CoM drifted {st.com_drift_xy * 1e3:.1f} mm"
    assert st.est_pelvis_err_max < 0.01 and st.est_com_err_max < 0.01
    assert st.dcm_err_max < 0.01 and st.fallback_ticks == 0
    assert loop.behavior.state == "double_support" and loop.behavior.status.ok


def test_single_support_survives_a_25_Ns_push_at_the_back_of_the_pelvis():
    loop = ClosedLoop("ideal")
    assert loop.reach_single_support("left"), loop.behavior.status
    loop.run(0.5)
    loop.push((250.0, 0.0, 0.0), 0.1, point=PELVIS_BACK)      # 25 N s, +x, paper Sec. 6.1
    st = loop.run(3.0)
    assert not st.fell, f"fell at {st.fall_time:.2f} s"
    assert loop.behavior.state == "single_support_left"
    assert st.dcm_err_max > 0.05, "the push did not disturb the DCM: the check is vacuous"
    assert loop.behavior.dcm_error() < 0.03                     # recovered
    assert loop.controller.diagnostics.qp_ok


def test_single_support_recovers_from_27_5_Ns_with_the_hip_strategy():
    """27.5 N s at the back on one foot is beyond what CoP shifting alone catches (~25 N s: DCM offset up
    to the toe, m ω d): the robot must pitch its trunk (angular momentum, Sec. 6.1) and come back upright,
    without a step. (30 N s it also survives, since the lifted foot's hover weights with a step:
    docs/experiments/controller.md, "The free leg as a reaction mass".)"""
    loop = ClosedLoop("ideal")
    assert loop.reach_single_support("left"), loop.behavior.status
    loop.run(0.3)
    loop.push((275.0, 0.0, 0.0), 0.1, point=PELVIS_BACK)
    st = loop.run(3.1)
    assert not st.fell, f"fell at {st.fall_time:.2f} s"
    assert st.max_pelvis_tilt > 0.3, "no trunk pitch: the angular-momentum strategy was not used"
    assert st.pelvis_tilt < 0.2 and loop.behavior.dcm_error() < 0.03     # upright again, DCM recovered
    assert loop.behavior.state == "single_support_left" and loop.behavior.status.ok


def test_a_large_push_is_detected_as_a_fall():
    loop = ClosedLoop("ideal")
    loop.run(0.2)
    loop.push((1500.0, 0.0, 0.0), 0.2, point=PELVIS_BACK)     # 300 N s
    st = loop.run(3.0)
    assert st.fell and st.fall_time < 3.0


@pytest.mark.slow
def test_double_support_30_s():
    st = ClosedLoop("ideal").run(30.0)
    assert not st.fell and st.com_drift_xy < 0.01 and st.est_com_err_max < 0.01


@pytest.mark.slow
def test_single_support_30_s():
    loop = ClosedLoop("ideal")
    assert loop.reach_single_support("right"), loop.behavior.status
    st = loop.run(30.0)
    assert not st.fell and loop.behavior.state == "single_support_right"
    assert loop.behavior.dcm_error() < 0.02
