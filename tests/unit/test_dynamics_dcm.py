"""Time-varying DCM relations, Eqs. (4)-(9), and the DCM tracking law, Eqs. (19)-(20)."""
import numpy as np
import pytest
from scipy.linalg import expm

from thor_wbc.dynamics import dcm
from thor_wbc.dynamics.dcm import DCMFrequencyError, DCMInputError, DCMTracker, DCMTrackerGains

G = 9.81
M = 60.0
PAPER_GAINS = {"k_xi": [2.5, 2.5, 7.5], "k_Xi": 0.75, "integral_limit": 0.05, "dt": 0.001}


def test_eq4_eq5_roundtrip():
    x, xd, w = np.array([0.1, -0.2, 0.9]), np.array([0.3, 0.1, -0.05]), 3.2
    xi = dcm.dcm_from_com(x, xd, w)
    np.testing.assert_allclose(xi, x + xd / w)
    np.testing.assert_allclose(dcm.com_velocity(xi, x, w), xd, atol=1e-15)


def test_eq6_to_eq9_consistent():
    rng = np.random.default_rng(1)
    x, f = rng.normal(size=3), np.array([5.0, -3.0, 620.0])
    w, wd = 3.4, 1.7
    l_dot = f - M * G * np.array([0, 0, 1.0])          # l̇ = Σf_c − m g, from Eq. (2)
    vrp7 = dcm.vrp_from_momentum_rate(x, l_dot, M, w, wd)
    ecmp = dcm.ecmp_from_contact_force(x, f, M, w, wd)
    vrp8 = dcm.vrp_from_ecmp(ecmp, w, wd, G)
    np.testing.assert_allclose(vrp7, vrp8, atol=1e-12)
    np.testing.assert_allclose(vrp7[:2], ecmp[:2])     # horizontal VRP = eCMP (Fig. 1)
    xi = rng.normal(size=3)
    np.testing.assert_allclose(dcm.dcm_velocity(xi, vrp7, w, wd), (w - wd / w) * (xi - vrp7))


def test_eq6_is_the_derivative_of_eq4():
    """ξ = x + ẋ/ω with ẍ = (ω² − ω̇)(x − r_vrp) (Eq. 7) gives ξ̇ of Eq. (6)."""
    x, xd, r = np.array([0.1, 0.0, 0.9]), np.array([0.2, -0.1, 0.05]), np.array([0.0, 0.05, 0.2])
    w, wd = 3.0, -0.8
    xdd = (w * w - wd) * (x - r)
    xi_dot = xd + xdd / w - xd * wd / w ** 2
    np.testing.assert_allclose(dcm.dcm_velocity(dcm.dcm_from_com(x, xd, w), r, w, wd), xi_dot,
                               atol=1e-12)


def test_height_relation_matches_vertical_vrp():
    z, zdd, ze = 0.95, 1.3, 0.1
    beta = dcm.frequency_rate_from_height(z, zdd, ze, G)
    assert beta == pytest.approx((zdd + G) / (z - ze))
    z_vrp = ze + G / beta                                     # Eq. (8)
    assert zdd == pytest.approx(beta * (z - z_vrp))           # vertical row of Eq. (7)


@pytest.mark.parametrize("w, wd", [(0.0, 0.0), (-1.0, 0.0), (2.0, 4.0), (2.0, 5.0), (np.nan, 0.0),
                                   (3.0, np.inf)])
def test_frequency_conditions_raise(w, wd):
    with pytest.raises(DCMFrequencyError):
        dcm.dcm_velocity(np.zeros(3), np.ones(3), w, wd)


def test_height_relation_rejects_flight_and_low_com():
    with pytest.raises(DCMFrequencyError, match="z_ddot"):
        dcm.frequency_rate_from_height([0.9, 0.9], [0.0, -G - 0.1], 0.0, G)
    with pytest.raises(DCMFrequencyError):
        dcm.frequency_rate_from_height(0.0, 0.0, 0.05, G)


def test_bad_vectors_and_gains_raise():
    with pytest.raises(DCMInputError):
        dcm.dcm_from_com([0, 0, np.nan], np.zeros(3), 3.0)
    with pytest.raises(DCMInputError):
        dcm.dcm_from_com(np.zeros(2), np.zeros(3), 3.0)
    with pytest.raises(DCMInputError):
        DCMTrackerGains.from_params({**PAPER_GAINS, "k_xi": -1.0})
    with pytest.raises(DCMInputError):
        DCMTracker(DCMTrackerGains.from_params(PAPER_GAINS), mass=0.0)


def _tracker() -> DCMTracker:
    return DCMTracker(DCMTrackerGains.from_params({**PAPER_GAINS, "integral_limit": 10.0}), M)


def test_commanded_vrp_produces_desired_dcm_velocity_with_varying_omega():
    """Eq. (19) in the form consistent with Eq. (6): ξ̇(r_vrp) = ξ̇_r + k_ξ e + k_Ξ ∫e."""
    trk = _tracker()
    xi, x = np.array([0.02, -0.01, 0.93]), np.array([0.0, 0.0, 0.9])
    xi_r, xi_r_dot = np.array([0.0, 0.0, 0.9]), np.array([0.1, 0.0, 0.02])
    w, wd = 3.3, 2.0                                     # ω̇ ≠ 0: the two forms differ
    cmd = trk.update(xi, x, xi_r, xi_r_dot, w, wd)
    np.testing.assert_allclose(dcm.dcm_velocity(xi, cmd.r_vrp, w, wd), cmd.xi_dot_d, atol=1e-12)
    printed = xi - cmd.xi_dot_d / (w - wd)               # eq (19) as printed: inconsistent
    assert np.linalg.norm(dcm.dcm_velocity(xi, printed, w, wd) - cmd.xi_dot_d) > 1e-3
    # Eq. (20) and its inverse Eq. (7)
    np.testing.assert_allclose(cmd.h_dot[:3], M * (w * w - wd) * (x - cmd.r_vrp))
    np.testing.assert_array_equal(cmd.h_dot[3:], 0.0)
    np.testing.assert_allclose(dcm.vrp_from_momentum_rate(x, cmd.h_dot[:3], M, w, wd), cmd.r_vrp,
                               atol=1e-12)


def test_closed_loop_error_dynamics():
    """Ideal VRP tracking ⇒ ë + k_ξ ė + k_Ξ e = 0 for e = ξ_r − ξ, whatever ω(t)."""
    trk = _tracker()
    dt = trk.gains.dt
    t_end = 4.0
    omega = lambda t: 3.3 + 0.4 * np.sin(2.0 * t)       # noqa: E731
    omega_dot = lambda t: 0.8 * np.cos(2.0 * t)         # noqa: E731
    xi_r = lambda t: np.array([0.1 * t, 0.05 * np.sin(t), 0.9])                  # noqa: E731
    xi_r_dot = lambda t: np.array([0.1, 0.05 * np.cos(t), 0.0])                  # noqa: E731
    xi = xi_r(0.0) + np.array([0.03, -0.02, 0.01])
    e0 = xi_r(0.0) - xi
    for k in range(int(round(t_end / dt))):
        t = k * dt
        cmd = trk.update(xi, np.zeros(3), xi_r(t), xi_r_dot(t), omega(t), omega_dot(t))
        f = lambda s, y: dcm.dcm_velocity(y, cmd.r_vrp, omega(s), omega_dot(s))  # noqa: E731
        k1 = f(t, xi)                                    # RK4, VRP held over the period
        k2 = f(t + dt / 2, xi + dt / 2 * k1)
        k3 = f(t + dt / 2, xi + dt / 2 * k2)
        k4 = f(t + dt, xi + dt * k3)
        xi = xi + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    e_sim = xi_r(t_end) - xi
    kp, ki = trk.gains.k_xi, trk.gains.k_Xi
    for ax in range(3):                                  # analytic ë + kp ė + ki e = 0, ė(0) = −kp e0
        a = np.array([[0.0, 1.0], [-ki[ax], -kp[ax]]])
        e_ref = (expm(a * t_end) @ np.array([e0[ax], -kp[ax] * e0[ax]]))[0]
        assert abs(e_sim[ax] - e_ref) < 2e-3 * abs(e0[ax]) + 1e-6
    assert np.all(np.abs(e_sim) < np.abs(e0))


def test_integral_anti_windup():
    trk = DCMTracker(DCMTrackerGains.from_params({**PAPER_GAINS, "integral_limit": [0.01, 0.02, 0.03]}), M)
    for _ in range(1000):
        trk.update(np.zeros(3), np.zeros(3), np.array([1.0, -1.0, 1.0]), np.zeros(3), 3.0, 0.0)
    np.testing.assert_allclose(trk.integral, [0.01, -0.02, 0.03])
    trk.reset()
    np.testing.assert_array_equal(trk.integral, 0.0)
    with pytest.raises(DCMFrequencyError):
        trk.update(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), 1.0, 2.0)
