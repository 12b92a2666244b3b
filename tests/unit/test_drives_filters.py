"""Eq. (23) notch, the second-order low-pass and the Eq. (24) leaky integrator."""
import numpy as np
import pytest
from scipy import signal

from thor_wbc.drives.filters import FilterInputError, LeakyIntegrator, LowPass2, NotchFilter

DT = 5e-4


def _sine_gain(filt, f_hz, n_periods=60):
    t = np.arange(int(n_periods / f_hz / DT)) * DT
    x = np.sin(2 * np.pi * f_hz * t)
    y = np.array([filt.step(np.array([v]))[0] for v in x])
    half = len(t) // 2
    return np.sqrt(np.mean(y[half:] ** 2) / np.mean(x[half:] ** 2))


def test_notch_attenuates_20hz_by_more_than_20db_and_passes_dc():
    notch = NotchFilter(20.0, 10.0, DT, 1)
    b = [notch.b0[0], notch.b1[0], notch.b2[0]]
    a = [1.0, notch.a1[0], notch.a2[0]]
    _, h = signal.freqz(b, a, worN=[20.0], fs=1 / DT)
    assert 20 * np.log10(abs(h[0])) < -40.0          # exact notch thanks to pre-warping
    assert 20 * np.log10(_sine_gain(NotchFilter(20.0, 10.0, DT, 1), 20.0)) < -20.0
    step = NotchFilter(20.0, 10.0, DT, 3)
    for _ in range(4000):
        y = step.step(np.ones(3))
    np.testing.assert_allclose(y, 1.0, atol=1e-6)
    assert _sine_gain(NotchFilter(20.0, 10.0, DT, 1), 2.0) > 0.99   # far from the notch


def test_notch_rejects_bad_design():
    with pytest.raises(FilterInputError):
        NotchFilter(float("nan"), 10.0, DT, 1)
    with pytest.raises(FilterInputError):
        NotchFilter(1500.0, 10.0, DT, 1)               # above Nyquist


def test_filter_rejects_mis_shaped_sample():
    with pytest.raises(FilterInputError, match=r"expected a \(3,\) sample"):
        NotchFilter(20.0, 10.0, DT, 3).step(np.zeros(2))


def test_lowpass_minus_3db_at_break_frequency():
    g = _sine_gain(LowPass2(30.0, 0.7071, DT, 1), 30.0)
    assert 20 * np.log10(g) == pytest.approx(-3.0, abs=0.2)


def test_leaky_integrator_converges_to_measured_velocity_at_rate_alpha():
    alpha = np.array([75.0, 10.0])
    li = LeakyIntegrator(alpha, DT, 2)
    qd = np.array([1.0, -2.0])
    for k in range(1, 41):
        out = li.step(np.zeros(2), qd)
        np.testing.assert_allclose(qd - out, qd * np.exp(-alpha * k * DT), rtol=1e-9)


def test_leaky_integrator_alpha_zero_integrates_acceleration():
    li = LeakyIntegrator(0.0, DT, 1)
    for _ in range(1000):
        out = li.step(np.array([2.0]), np.array([100.0]))
    assert out[0] == pytest.approx(2.0 * 1000 * DT)


def test_leaky_integrator_tracks_constant_acceleration_with_lag():
    li = LeakyIntegrator(75.0, DT, 1)
    for _ in range(2000):
        out = li.step(np.array([3.0]), np.array([0.0]))
    assert out[0] == pytest.approx(3.0 / 75.0, rel=1e-6)   # steady state qdd / alpha


def test_leaky_integrator_rejects_nan():
    li = LeakyIntegrator(75.0, DT, 2)
    with pytest.raises(FilterInputError):
        li.step(np.array([np.nan, 0.0]), np.zeros(2))
    with pytest.raises(FilterInputError):
        LeakyIntegrator(-1.0, DT, 2)
