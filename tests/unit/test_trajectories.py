"""Piecewise minimum-jerk trajectories (Sec. 4.1): boundary conditions, derivatives, slerp, bad input."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from thor_wbc.trajectories import (MinJerkOrientation, MinJerkTrajectory, TrajectoryError, matrix_to_quat,
                                   min_jerk_scaling, yaw_rotation)


def test_scaling_is_rest_to_rest_quintic():
    assert min_jerk_scaling(0.0) == (0.0, 0.0, 0.0)
    assert min_jerk_scaling(1.0) == pytest.approx((1.0, 0.0, 0.0))
    s, ds, dds = min_jerk_scaling(0.5)
    assert s == pytest.approx(0.5) and ds == pytest.approx(1.875) and dds == pytest.approx(0.0, abs=1e-12)
    assert min_jerk_scaling(-1.0) == (0.0, 0.0, 0.0) and min_jerk_scaling(2.0)[0] == pytest.approx(1.0)


def test_piecewise_vector_matches_its_numerical_derivatives_and_holds_outside():
    traj = MinJerkTrajectory(np.array([1.0, 2.0, 3.5]), np.array([[0.0, 0.0, 1.0], [0.1, -0.2, 1.0], [0.1, 0.0, 0.9]]))
    h = 1e-5
    for t in np.linspace(1.01, 3.49, 37):
        p, v, a = traj.sample(t)
        p1, v1, _ = traj.sample(t + h)
        p0, v0, _ = traj.sample(t - h)
        np.testing.assert_allclose(v, (p1 - p0) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(a, (v1 - v0) / (2 * h), atol=1e-4)
    for t, k in ((0.0, 0), (2.0, 1), (9.0, 2)):
        p, v, a = traj.sample(t)
        np.testing.assert_allclose(p, traj.points[k], atol=1e-12)
        assert not v.any() and not a.any()
    # peak velocity of a min-jerk move is 1.875 * distance / duration
    _, v, _ = traj.sample(1.5)
    assert np.linalg.norm(v) == pytest.approx(1.875 * np.linalg.norm([0.1, -0.2]), rel=1e-9)


def test_move_and_hold_constructors():
    m = MinJerkTrajectory.move([0.0], [2.0], t0=5.0, duration=2.0)
    assert m.sample(6.0)[0][0] == pytest.approx(1.0) and m.end_time == 7.0 and m.dim == 1
    h = MinJerkTrajectory.hold(np.arange(18.0), t0=1.0)
    assert h.dim == 18 and np.array_equal(h.sample(100.0)[0], np.arange(18.0))


@pytest.mark.parametrize("times, points", [
    ([0.0, 0.0], [[0.0], [1.0]]),               # not increasing
    ([0.0, 1.0], [[0.0], [np.nan]]),            # not finite
    ([0.0, 1.0, 2.0], [[0.0], [1.0]]),          # size mismatch
    ([], []),
])
def test_bad_waypoints_are_rejected(times, points):
    with pytest.raises(TrajectoryError):
        MinJerkTrajectory(np.array(times), np.array(points))
    with pytest.raises(TrajectoryError):
        MinJerkTrajectory.move([0.0], [1.0], 0.0, 0.0)


def test_orientation_slerp_with_min_jerk_timing():
    q0 = matrix_to_quat(yaw_rotation(0.0))
    R1 = pin.rpy.rpyToMatrix(0.2, -0.1, 0.5)
    traj = MinJerkOrientation.move(q0, matrix_to_quat(R1), t0=0.0, duration=1.0)
    R, w, dw = traj.sample(0.5)
    phi = pin.log3(R1)
    np.testing.assert_allclose(pin.log3(R), 0.5 * phi, atol=1e-9)          # half-way on the geodesic
    np.testing.assert_allclose(w, 1.875 * phi, atol=1e-9)
    h = 1e-5
    for t in (0.2, 0.7):
        Rp, wp, _ = traj.sample(t + h)
        Rm, wm, _ = traj.sample(t - h)
        Rt, wt, dwt = traj.sample(t)
        np.testing.assert_allclose(pin.log3(Rp @ Rm.T) / (2 * h), wt, atol=1e-5)   # world angular velocity
        np.testing.assert_allclose((wp - wm) / (2 * h), dwt, atol=1e-4)
    R_end, w_end, _ = traj.sample(3.0)
    np.testing.assert_allclose(R_end, R1, atol=1e-12)
    assert not w_end.any()
    with pytest.raises(TrajectoryError):
        MinJerkOrientation.hold([0.0, 0.0, 0.0, 2.0])


def test_waypoint_velocities_split_a_min_jerk_move_exactly_and_are_honoured():
    """A move split at its mid-point with the mid-point's velocity is the same quintic; every
    waypoint is passed at its velocity with zero acceleration (Hermite pieces)."""
    whole = MinJerkTrajectory.move([0.0, 0.0, 0.0], [0.3, -0.1, 0.02], t0=1.0, duration=2.0)
    mid_p, mid_v, _ = whole.sample(2.0)
    split = MinJerkTrajectory(np.array([1.0, 2.0, 3.0]), np.stack([whole.points[0], mid_p, whole.points[1]]),
                              velocities=np.stack([np.zeros(3), mid_v, np.zeros(3)]))
    for t in np.linspace(0.9, 3.1, 45):
        for a, b in zip(split.sample(t), whole.sample(t)):
            np.testing.assert_allclose(a, b, atol=1e-12)
    swing = MinJerkTrajectory(np.array([0.0, 0.5, 1.0]), np.array([[0.0, 0.0], [0.1, 0.09], [0.2, 0.0]]),
                              velocities=np.array([[0.0, 0.0], [0.375, 0.0], [0.0, 0.0]]))
    p, v, a = swing.sample(0.5)
    np.testing.assert_allclose(p, [0.1, 0.09]) and np.testing.assert_allclose(v, [0.375, 0.0], atol=1e-12)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)
    h = 1e-5
    for t in np.linspace(0.01, 0.99, 29):
        p1, v1, _ = swing.sample(t + h)
        p0, v0, _ = swing.sample(t - h)
        np.testing.assert_allclose(swing.sample(t)[1], (p1 - p0) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(swing.sample(t)[2], (v1 - v0) / (2 * h), atol=1e-3)
    with pytest.raises(TrajectoryError, match="first and last"):
        MinJerkTrajectory(np.array([0.0, 1.0]), np.zeros((2, 2)), velocities=np.array([[0.0, 0.0], [1.0, 0.0]]))
    with pytest.raises(TrajectoryError, match="finite"):
        MinJerkTrajectory(np.array([0.0, 1.0, 2.0]), np.zeros((3, 1)), velocities=np.array([0.0, np.nan, 0.0]))
