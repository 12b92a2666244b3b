"""The in-process closed loop emulating a real-time stack that cannot keep up: the chain answers
only every ``decimation``-th sensor sample, its commands reach the simulator ``latency_periods``
control periods (2 ms each at 500 Hz) late, and the simulator keeps the previous command in between."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim_bridge.closed_loop import ClosedLoop


def test_double_support_stands_when_every_2nd_sample_is_answered_6_ms_late():
    """The ROS stack in real time on a 2-core machine answers about every 2nd sample ~5 ms late."""
    loop = ClosedLoop("ideal", decimation=2, latency_periods=3)
    st = loop.run(4.0)
    assert not st.fell, f"fell at {st.fall_time:.3f} s"
    assert st.ticks == 2000                                    # ground truth evaluated every period
    assert st.com_drift_xy < 0.008, f"CoM drifted {st.com_drift_xy * 1e3:.1f} mm"   # measured 3.8 mm
    assert st.dcm_err_max < 0.01 and st.fallback_ticks == 0   # measured 3.9 mm
    assert loop.behavior.state == "double_support" and loop.behavior.status.ok


def test_no_decimation_and_no_latency_is_the_default_loop_bit_for_bit():
    timing = {"wall_time", "qp_time_median"}
    runs = []
    for loop in (ClosedLoop("ideal"), ClosedLoop("ideal", decimation=1, latency_periods=0)):
        st = loop.run(1.0)
        runs.append(({k: v for k, v in dataclasses.asdict(st).items() if k not in timing},
                     loop.sim.sample.q.copy()))
    (a, qa), (b, qb) = runs
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k
    assert np.array_equal(qa, qb)


@pytest.mark.parametrize("kwargs", [{"decimation": 0}, {"latency_periods": -1}, {"decimation": 2.0}])
def test_bad_decimation_or_latency_is_rejected(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        ClosedLoop("ideal", **kwargs)


def test_answering_every_10th_sample_200_ms_late_makes_the_robot_fall():
    """Negative control: the emulation really degrades control (latency 50 periods still stood in
    6 s, 60 fell at 3.3 s)."""
    st = ClosedLoop("ideal", decimation=10, latency_periods=100).run(6.0)
    assert st.fell and st.fall_time < 6.0                      # measured: fell at 2.924 s
