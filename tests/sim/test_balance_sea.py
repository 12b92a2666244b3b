"""Closed-loop balance with the SEA drives over the emulated CAN bus (``drive_mode: sea``):
SimCore (SEA force loops at 2 kHz, Eq. 27 damping in the drives) → StateEstimator →
StandBehavior → WholeBodyController (notch Eq. 23, leaky integrator Eq. 24) → CAN → drives."""
from __future__ import annotations

import pytest

from sim_bridge.core import default_params
from sim_bridge.closed_loop import PELVIS_BACK, ClosedLoop

pytestmark = pytest.mark.skipif(default_params()["sea_transport"] != "can",
                                reason="these tests exercise the CAN transport of the SEA drive path")


def test_sea_single_support_survives_a_25_Ns_push():
    loop = ClosedLoop("sea")
    try:
        assert loop.reach_single_support("left", settle=0.3), loop.behavior.status
        loop.run(0.3)
        loop.push((250.0, 0.0, 0.0), 0.1, point=PELVIS_BACK)      # 25 N s at the back, paper Sec. 6.1
        st = loop.run(2.5)
        assert not st.fell, f"fell at {st.fall_time:.2f} s"
        assert loop.behavior.state == "single_support_left" and loop.behavior.status.ok
        assert st.dcm_err_max > 0.05, "the push did not disturb the DCM: the check is vacuous"
        assert loop.behavior.dcm_error() < 0.04
        assert st.est_com_err_max < 0.02
        assert loop.sim.status()["level"] == 0, loop.sim.status()["message"]   # drives enabled, no faults
    finally:
        loop.close()


@pytest.mark.slow
def test_sea_double_support_30_s():
    loop = ClosedLoop("sea")
    try:
        st = loop.run(30.0)
        assert not st.fell and st.com_drift_xy < 0.01 and st.est_com_err_max < 0.01
    finally:
        loop.close()


@pytest.mark.slow
def test_sea_single_support_30_s():
    """One-leg stance loads the stance hip roll with ~66 Nm: with the 0.070 m roll arm (docs/drives.md)
    that is ~540 N per SEA, below the 640 N continuous rating, so the I2t derating (60 s) never cuts in.
    (With the first 0.0405 m arm it needed ~880 N and the robot fell at ~30 s.)"""
    loop = ClosedLoop("sea")
    try:
        assert loop.reach_single_support("left"), loop.behavior.status
        st = loop.run(30.0)
        assert not st.fell and loop.behavior.state == "single_support_left"
        assert loop.behavior.dcm_error() < 0.02
        assert loop.sim.status()["level"] == 0, loop.sim.status()["message"]   # drives enabled, no faults
    finally:
        loop.close()
