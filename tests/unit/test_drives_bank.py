"""Leg mechanisms (ℓ(q), J_ℓ, inverse statics) and the DriveBank façade (Eqs. (26)-(27))."""
import numpy as np
import pytest

from thor_wbc.drives.bank import DriveBank, DriveInputError, DriveMode
from thor_wbc.drives.mechanisms import MechanismError, inverse_statics
from thor_wbc.params import PARAMS_DIR, load_params
from thor_wbc.robot import JOINT_NAMES

P = load_params("sim_bridge", PARAMS_DIR / "drives.yaml")["drives"]
DT = 5e-4
N = len(JOINT_NAMES)
IDX = {n: k for k, n in enumerate(JOINT_NAMES)}


@pytest.fixture
def bank():
    return DriveBank(P, JOINT_NAMES)


def test_moment_arms_at_zero_match_contract(bank):
    _, jac = bank.parallel.kinematics(np.zeros((4, 2)))
    # mechanisms: l hip, l ankle, r hip, r ankle; columns (yaw|pitch, roll)
    for m, (a0, a1) in enumerate([(0.020, 0.070), (0.0405, 0.0405)] * 2):
        np.testing.assert_allclose(np.abs(jac[m][:, 0]), a0, atol=1e-6)
        np.testing.assert_allclose(np.abs(jac[m][:, 1]), a1, atol=1e-6)
    np.testing.assert_allclose(bank.linear.r, 0.054)
    # peak torques of the contract from 2225 N per SEA
    f = np.full(2, 2225.0)
    assert 2225.0 * np.abs(jac[0][:, 0]).sum() == pytest.approx(89.0, abs=0.1)
    assert 2225.0 * np.abs(jac[0][:, 1]).sum() == pytest.approx(311.5, abs=0.1)     # hip roll
    assert (np.abs(jac[1]).T @ f) == pytest.approx([180.2, 180.2], abs=0.1)


def test_mechanism_jacobian_matches_finite_differences(bank):
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 0.5, (4, 2))
    ell, jac = bank.parallel.kinematics(q)
    h = 1e-6
    for j in range(2):
        dq = np.zeros((4, 2))
        dq[:, j] = h
        ell_p, _ = bank.parallel.kinematics(q + dq)
        ell_m, _ = bank.parallel.kinematics(q - dq)
        np.testing.assert_allclose((ell_p - ell_m) / (2 * h), jac[:, :, j], atol=1e-8)


def test_mechanism_lengths_match_direct_rotation(bank):
    """The folded (bilinear-form) kinematics equal ℓ = ‖Rot(e0,q0) Rot(e1,q1) p − a‖ − ℓ(0)
    computed with scipy rotations, and J_ℓ = u · (ω × R p)."""
    from scipy.spatial.transform import Rotation
    mech = bank.parallel
    rng = np.random.default_rng(4)
    q = rng.uniform(-0.6, 0.6, (4, 2))
    ell, jac = mech.kinematics(q)
    for m in range(4):
        e0, e1 = mech.axes[m]
        r0 = Rotation.from_rotvec(e0 * q[m, 0]).as_matrix()
        rot = r0 @ Rotation.from_rotvec(e1 * q[m, 1]).as_matrix()
        for i in range(2):
            rp = rot @ mech.p[m, i]
            d = rp - mech.a[m, i]
            length = np.linalg.norm(d)
            assert ell[m, i] == pytest.approx(length - np.linalg.norm(mech.p[m, i] - mech.a[m, i]), abs=1e-14)
            u = d / length
            np.testing.assert_allclose(jac[m, i], [u @ np.cross(e0, rp), u @ np.cross(r0 @ e1, rp)], atol=1e-14)


def test_multi_period_step_equals_extrapolated_single_periods(bank):
    """A step of k drive periods = k one-period steps along q + q̇ t, torques averaged."""
    other = DriveBank(P, JOINT_NAMES)
    rng = np.random.default_rng(6)
    q, qd = rng.uniform(-0.3, 0.3, N), rng.uniform(-1, 1, N)
    tau_cmd, qd_cmd = rng.uniform(-30, 30, N), rng.uniform(-1, 1, N)
    bank.reset(q)
    other.reset(q)
    tau4 = bank.step(q, qd, tau_cmd, qd_cmd, q, 4 * DT).copy()
    acc = np.zeros(N)
    for k in range(4):
        acc += other.step(q + qd * (k * DT), qd, tau_cmd, qd_cmd, q, DT)
    np.testing.assert_allclose(tau4[:12], acc[:12] / 4, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(bank.plant.x, other.plant.x, rtol=1e-12, atol=1e-15)


def test_inverse_statics_round_trip_and_power(bank):
    rng = np.random.default_rng(1)
    q = rng.uniform(-0.5, 0.5, (4, 2))
    _, jac = bank.parallel.kinematics(q)
    tau = rng.uniform(-100, 100, (4, 2))
    f = inverse_statics(jac, tau)
    np.testing.assert_allclose(np.einsum("mij,mi->mj", jac, f), tau, atol=1e-9)
    qd = rng.normal(size=(4, 2))
    ell_dot = np.einsum("mij,mj->mi", jac, qd)
    np.testing.assert_allclose(np.sum(f * ell_dot, 1), np.sum(tau * qd, 1), rtol=1e-9)
    with pytest.raises(MechanismError):
        inverse_statics(np.zeros((1, 2, 2)), np.ones((1, 2)))


def test_bank_step_refuses_a_singular_mechanism(bank):
    """A joint state where a parallel mechanism's J_ℓ is singular raises, naming it, and
    does not step the drives."""
    bank.parallel.coefficients[1, 2:] = 0.0        # left ankle: J_ℓ = 0 at every q
    x0 = bank.plant.x.copy()
    with pytest.raises(MechanismError, match="mechanism 1"):
        bank.step(np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N), DT)
    np.testing.assert_array_equal(bank.plant.x, x0)


def _run(bank, tau_cmd, steps, q=None, qd=None, qd_cmd=None):
    q = np.zeros(N) if q is None else q
    qd = np.zeros(N) if qd is None else qd
    qd_cmd = np.zeros(N) if qd_cmd is None else qd_cmd
    for _ in range(steps):
        tau = bank.step(q, qd, tau_cmd, qd_cmd, q, DT)
    return tau


def test_sea_joints_track_static_torque(bank):
    rng = np.random.default_rng(2)
    q = rng.uniform(-0.3, 0.3, N)
    bank.reset(q)
    tau_cmd = np.zeros(N)
    tau_cmd[:12] = rng.uniform(-60, 60, 12)
    tau = _run(bank, tau_cmd, 1000, q=q)
    np.testing.assert_allclose(tau[:12], tau_cmd[:12], atol=2.0)
    np.testing.assert_allclose(bank.tau_measured[:12], tau_cmd[:12], atol=3.0)


def test_sea_load_side_moves_with_joint(bank):
    """Moving the joint at constant speed with zero torque command: the spring force
    (hence the joint torque) is that of the Eq. (27) actuator damping, not zero lag."""
    qd = np.zeros(N)
    qd[IDX["l_knee_pitch"]] = 1.0
    q = np.zeros(N)
    for k in range(600):
        q = q + qd * DT
        tau = bank.step(q, qd, np.zeros(N), np.zeros(N), q, DT)
    expected = -P["impedance"]["b_l_Nspm"] * 0.054 ** 2 * 1.0   # b_l (eta*0 - ell_dot) via J^T
    assert tau[IDX["l_knee_pitch"]] == pytest.approx(expected, rel=0.25)


def test_upper_body_velocity_control_and_saturation(bank):
    tau_cmd = np.zeros(N)
    tau_cmd[IDX["waist_yaw"]] = 5.0
    qd = np.zeros(N)
    qd_cmd = np.zeros(N)
    qd_cmd[IDX["waist_yaw"]] = 0.5
    qd_cmd[IDX["neck_yaw"]] = 100.0
    tau = _run(bank, tau_cmd, 1, qd=qd, qd_cmd=qd_cmd)
    assert tau[IDX["waist_yaw"]] == pytest.approx(5.0 + 40.0 * 0.5)
    assert tau[IDX["neck_yaw"]] == pytest.approx(10.0)         # saturated at 10 Nm


def test_ideal_mode_and_safe_damping():
    bank = DriveBank(dict(P, model="ideal"), JOINT_NAMES)
    tau_cmd = np.full(N, 500.0)
    tau = _run(bank, tau_cmd, 1)
    np.testing.assert_allclose(tau, bank.tau_max)
    qd = np.linspace(-1, 1, N)
    bank.set_mode(slice(None), DriveMode.DAMPING)
    np.testing.assert_allclose(_run(bank, tau_cmd, 1, qd=qd), -bank.b_safe * qd)
    bank.set_mode(slice(None), DriveMode.DISABLED)
    np.testing.assert_allclose(_run(bank, tau_cmd, 1, qd=qd), 0.0)


def test_damping_mode_through_the_seas(bank):
    qd = np.zeros(N)
    qd[IDX["l_hip_pitch"]] = 0.5
    bank.set_mode(slice(None), DriveMode.DAMPING)
    q = np.zeros(N)
    for _ in range(600):
        q = q + qd * DT
        tau = bank.step(q, qd, np.full(N, 50.0), np.zeros(N), q, DT)
    b_total = bank.b_safe[IDX["l_hip_pitch"]] + P["impedance"]["b_l_Nspm"] * 0.054 ** 2
    assert tau[IDX["l_hip_pitch"]] == pytest.approx(-b_total * 0.5, rel=0.25)
    assert abs(tau[IDX["r_hip_pitch"]]) < 3.0


def test_bad_inputs_are_rejected(bank):
    z = np.zeros(N)
    bad = z.copy()
    bad[3] = np.nan
    with pytest.raises(DriveInputError, match="l_knee_pitch"):
        bank.step(z, z, bad, z, z, DT)
    with pytest.raises(DriveInputError):
        bank.step(z, z, z, z, z[:5], DT)
    with pytest.raises(DriveInputError):
        bank.step(z, z, z, z, z, 0.7e-3)
    tau = bank.step(z, z, z, z, z, 2e-3)                      # 4 drive periods: fine
    assert tau.shape == (N,)
