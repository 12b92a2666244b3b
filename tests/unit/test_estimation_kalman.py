"""Steady-state kinematic Kalman filters, Eqs. (29)-(30)."""
from __future__ import annotations

import numpy as np
import pytest

from thor_wbc.estimation import EstimatorConfigError, KinematicKalmanBank, steady_state_gain, steady_state_prior_covariance

DT = 0.002


@pytest.mark.parametrize("q, r", [(1e-4, 4e-4), (1e-6, 1e-2), (1.0, 1e-3)])
def test_gain_is_the_steady_state_riccati_solution(q: float, r: float) -> None:
    p = steady_state_prior_covariance(q, r)
    # scalar DARE with A = C = 1: P = P - P^2/(P + R) + Q  <=>  P^2 = Q (P + R)
    assert p == pytest.approx((q + np.sqrt(q * q + 4.0 * q * r)) / 2.0, rel=1e-9)
    assert p * p == pytest.approx(q * (p + r), rel=1e-9)
    assert steady_state_gain(q, r) == pytest.approx(p / (p + r), rel=1e-12)   # Eq. (30)


def test_prior_error_variance_matches_p() -> None:
    """A random walk with process noise Q seen through noise R: the a priori error variance is P."""
    q, r, n, steps = 1e-4, 4e-4, 400, 3000
    rng = np.random.default_rng(1)
    bank = KinematicKalmanBank(DT, np.full(n, q), np.full(n, r))
    u = np.zeros(n)
    truth = np.zeros(n)
    bank.reset(truth)
    prior_err = []
    for k in range(steps):
        truth += rng.normal(0.0, np.sqrt(q), n)
        prior = bank.state.copy()                  # v_k^- = v_{k-1}^+ with u = 0
        if k > 200:
            prior_err.append(prior - truth)
        bank.step(u, truth + rng.normal(0.0, np.sqrt(r), n))
    assert np.var(prior_err) == pytest.approx(bank.P[0], rel=0.05)


def test_exact_acceleration_input_tracks_a_ramp_without_lag() -> None:
    a = np.array([3.0, -1.5])                       # constant accelerations [unit/s^2]
    bank = KinematicKalmanBank(DT, [1e-4, 1e-4], [4e-4, 4e-4])
    bank.reset(np.zeros(2), a)
    lag_free = KinematicKalmanBank(DT, [1e-4, 1e-4], [4e-4, 4e-4])
    lag_free.reset(np.zeros(2))
    zero = np.zeros(2)
    for k in range(1, 500):
        y = a * k * DT
        out = bank.step(a, y)
        np.testing.assert_allclose(out, y, atol=1e-12)
        plain = lag_free.step(zero, y)
    # without the input the steady-state ramp error is -(1 - K) a dT / K
    K = lag_free.K
    np.testing.assert_allclose(plain - a * 499 * DT, -(1 - K) * a * DT / K, rtol=1e-6)


def test_zero_input_reduces_white_noise_by_the_predicted_factor() -> None:
    q, r, n, steps = 1e-5, 1e-2, 500, 4000
    bank = KinematicKalmanBank(DT, np.full(n, q), np.full(n, r))
    rng = np.random.default_rng(2)
    bank.reset(np.zeros(n))
    u = np.zeros(n)
    outs = np.empty((steps, n))
    for k in range(steps):
        outs[k] = bank.step(u, rng.normal(0.0, np.sqrt(r), n))
    K = bank.K[0]
    # first-order filter v+ = (1 - K) v+ + K y: output variance K / (2 - K) times R
    assert np.var(outs[500:]) / r == pytest.approx(K / (2.0 - K), rel=0.05)
    assert K / (2.0 - K) < 0.1


def test_prediction_only_integrates_the_input() -> None:
    bank = KinematicKalmanBank(DT, [1e-4], [1e-4])
    bank.reset(np.array([1.0]))
    for _ in range(10):
        bank.step(np.array([2.0]), None)
    assert bank.state[0] == pytest.approx(1.0 + 10 * DT * 2.0)


@pytest.mark.parametrize("q, r", [(0.0, 1e-3), (1e-3, -1.0), (np.nan, 1e-3)])
def test_bad_noise_is_rejected(q: float, r: float) -> None:
    with pytest.raises(EstimatorConfigError, match="noise"):
        KinematicKalmanBank(DT, [q], [r])
