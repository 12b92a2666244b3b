"""thor_wbc.evaluation: the one definition of a fall, a recovered push, drift and RMS error."""
from __future__ import annotations

import math

from thor_wbc.evaluation import (FALL_PELVIS_HEIGHT, FALL_TILT, drift_xy, has_fallen, is_recovered, pelvis_tilt,
                                 rms_from_squares)


def test_tilt_of_a_quaternion_is_its_angle_from_upright_whatever_the_yaw():
    assert pelvis_tilt((1.0, 0.0, 0.0, 0.0)) == 0.0
    assert math.isclose(pelvis_tilt((math.cos(0.5), 0.0, 0.0, math.sin(0.5))), 0.0, abs_tol=1e-12)   # yaw only
    a = 0.6
    assert math.isclose(pelvis_tilt((math.cos(a / 2), math.sin(a / 2), 0.0, 0.0)), a)
    assert math.isclose(pelvis_tilt((math.cos(a / 2), 0.0, math.sin(a / 2), 0.0)), a)


def test_a_fall_is_a_low_pelvis_or_a_trunk_near_horizontal():
    assert not has_fallen(1.0, 1.1)                    # a deep hip-strategy bow is not a fall
    assert has_fallen(FALL_PELVIS_HEIGHT - 1e-6)
    assert has_fallen(1.0, FALL_TILT + 1e-6)
    assert not has_fallen(FALL_PELVIS_HEIGHT, FALL_TILT)


def test_recovered_needs_both_the_dcm_back_and_the_trunk_upright():
    assert is_recovered(0.05, 0.35)
    assert not is_recovered(0.051, 0.1)
    assert not is_recovered(0.01, 0.36)


def test_drift_is_horizontal_and_rms_is_over_the_squared_norms():
    assert drift_xy((3.0, 4.0, 9.0), (0.0, 0.0, 0.0)) == 5.0
    assert rms_from_squares([1.0, 9.0]) == math.sqrt(5.0)
    assert math.isnan(rms_from_squares([]))
