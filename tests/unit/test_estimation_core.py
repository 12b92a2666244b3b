"""State estimator core (Sec. 5.2): Eq. (28) pelvis vs MuJoCo, contacts, CoM/DCM/momentum, bad input."""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from thor_wbc.dynamics.conventions import mujoco_to_pinocchio
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.estimation import (AccelerationInputError, ContactNameError, EstimatorConfig, JointNameError,
                                 SensorInput, StateEstimator, joint_index)
from thor_wbc.robot import CONTACT_NAMES, PHASE_DOUBLE_SUPPORT, PHASE_FLIGHT, PHASE_LEFT_SUPPORT
from thor_wbc.params import load_params
from thor_wbc.robot import CONTACT_SITES, JOINT_NAMES, MODEL_PATH, STAND_KEYFRAME

PERIOD_NS = 2_000_000
LEFT, RIGHT = list(CONTACT_SITES["left"]), list(CONTACT_SITES["right"])


@pytest.fixture(scope="module")
def dynamics() -> RobotDynamics:
    return RobotDynamics.from_mjcf()


@pytest.fixture(scope="module")
def config() -> EstimatorConfig:
    # the samples here are synthetic and noise-free: their IMU repeats exactly, so not checked for frozen
    return EstimatorConfig.from_params({**load_params("state_estimator"), "imu_frozen_samples": 0,
                                        "encoders_frozen_samples": 0})


def standing_sample(dyn: RobotDynamics, load: float = 300.0) -> SensorInput:
    s = SensorInput.zeros()
    s.joint_position[:] = dyn.q_nominal[7:]
    s.ft_left[2] = s.ft_right[2] = load
    return s


def simulate(config: EstimatorConfig, dyn: RobotDynamics, exact_input: bool, samples: int = 400) -> dict:
    """MuJoCo under joint PD control: a 1 Hz squat (feet flat), waist and arm swing; estimator fed
    with the simulated sensors (encoders, IMU, F/T), compared with the true pelvis state."""
    m = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(STAND_KEYFRAME).id)
    mujoco.mj_forward(m, d)
    est = StateEstimator(config, dyn)
    idx = {n: i for i, n in enumerate(JOINT_NAMES)}
    sensor = {n: slice(m.sensor(n).adr[0], m.sensor(n).adr[0] + m.sensor(n).dim[0]) for n in
              ("imu_quat", "imu_gyro", "l_ft_force", "r_ft_force")}
    corners = [m.site(n).id for n in CONTACT_NAMES]
    substeps = int(round(config.dt / m.opt.timestep))
    q0, lo, hi = d.qpos[7:].copy(), m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    s = SensorInput.zeros()
    out = {k: [] for k in ("pos_err", "quat_err", "vel_err", "corner_z")}
    v_prev = None
    for k in range(samples):
        t = k * config.dt
        ref = q0.copy()
        a = 0.12 * np.sin(2 * np.pi * t)
        for side in "lr":
            ref[idx[f"{side}_hip_pitch"]] -= a
            ref[idx[f"{side}_knee_pitch"]] += 2 * a
            ref[idx[f"{side}_ankle_pitch"]] -= a
        ref[idx["waist_yaw"]] += 0.3 * np.sin(2 * np.pi * 0.7 * t)
        ref[idx["l_shoulder_pitch"]] += 0.5 * np.sin(2 * np.pi * t)
        for _ in range(substeps):
            d.ctrl[:] = np.clip(2000.0 * (ref - d.qpos[7:]) - 40.0 * d.qvel[6:], lo, hi)
            mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        s.stamp_ns = k * PERIOD_NS
        s.joint_position[:] = d.qpos[7:]
        s.joint_velocity[:] = d.qvel[6:]
        w, x, y, z = d.sensordata[sensor["imu_quat"]]
        s.imu_quat[:] = (x, y, z, w)
        s.imu_gyro[:] = d.sensordata[sensor["imu_gyro"]]
        s.ft_left[:3] = -d.sensordata[sensor["l_ft_force"]]     # ground on foot, as sim_bridge publishes
        s.ft_right[:3] = -d.sensordata[sensor["r_ft_force"]]
        q_true, v_true = mujoco_to_pinocchio(d.qpos, d.qvel)
        if exact_input and v_prev is not None:
            est.set_acceleration_input((v_true - v_prev) / config.dt, s.stamp_ns - PERIOD_NS)
        v_prev = v_true
        e = est.step(s)
        assert e.valid, e.reason
        out["pos_err"].append(e.pelvis_position - d.qpos[:3])
        out["quat_err"].append(min(np.abs(e.pelvis_quat - q_true[3:7]).max(), np.abs(e.pelvis_quat + q_true[3:7]).max()))
        out["vel_err"].append(e.pelvis_linear_velocity - d.qvel[:3])
        out["corner_z"].append(d.site_xpos[corners, 2].copy())
    return {k: np.array(v) for k, v in out.items()} | {"estimator": est}


@pytest.fixture(scope="module")
def runs(config, dynamics) -> dict:
    return {False: simulate(config, dynamics, exact_input=False), True: simulate(config, dynamics, exact_input=True)}


def test_kinematic_pelvis_matches_mujoco_with_flat_static_feet(runs) -> None:
    r = runs[False]
    assert np.abs(r["corner_z"]).max() < 2e-3, "precondition: the soles stay flat on the floor"
    assert np.abs(r["pos_err"]).max() < 0.01                      # Eq. (28), < 1 cm
    assert r["quat_err"].max() < 1e-6                              # orientation = AHRS
    assert r["estimator"].estimate.phase == PHASE_DOUBLE_SUPPORT


def test_pelvis_velocity_from_contacts_and_qp_input(runs) -> None:
    rms = {k: np.sqrt((runs[k]["vel_err"][50:] ** 2).mean()) for k in runs}
    assert rms[False] < 0.03                                       # m/s, u = 0: filter lag only
    assert rms[True] < 0.5 * rms[False]                            # exact accelerations: lag removed


def test_com_dcm_momentum_consistent_with_robot_dynamics(config, dynamics) -> None:
    est = StateEstimator(config, dynamics)
    s = standing_sample(dynamics)
    rng = np.random.default_rng(3)
    for k in range(5):
        s.stamp_ns = k * PERIOD_NS
        s.joint_velocity[:] = rng.normal(0.0, 0.3, s.joint_velocity.shape)
        s.imu_gyro[:] = rng.normal(0.0, 0.1, 3)
        e = est.step(s)
    assert e.valid
    ref = RobotDynamics.from_mjcf()
    ref.update(e.q, e.v)
    np.testing.assert_allclose(e.com, ref.com, atol=1e-12)
    np.testing.assert_allclose(e.com_velocity, ref.com_velocity, atol=1e-12)
    h = ref.A @ e.v
    np.testing.assert_allclose(e.linear_momentum, h[:3], atol=1e-10)
    np.testing.assert_allclose(e.angular_momentum, h[3:], atol=1e-10)
    support = est.contacts.latched[est.contacts.active, 2].mean()
    assert e.omega == pytest.approx(np.sqrt(config.gravity / (ref.com[2] - support)))
    np.testing.assert_allclose(e.dcm, ref.com + ref.com_velocity / e.omega, atol=1e-12)   # Eq. (4)
    # first sample (filters start at the measurement): the pelvis velocity solves J_c q̇ = 0 on average
    first = StateEstimator(config, dynamics)
    e = first.step(s)
    ref.update(e.q, e.v)
    mean_point_velocity = np.mean([ref.point_jacobian(name) @ e.v for name in CONTACT_NAMES], axis=0)
    np.testing.assert_allclose(mean_point_velocity, 0.0, atol=1e-12)
    assert np.abs(e.pelvis_linear_velocity).max() > 1e-3
    fixed = StateEstimator(dataclasses.replace(config, omega=3.0), dynamics)
    assert fixed.step(s).omega == 3.0


def test_initial_latch_puts_the_lowest_sole_at_the_ground_height(config, dynamics) -> None:
    cfg = dataclasses.replace(config, initial_pelvis_xy=(0.5, -0.2), initial_ground_height=0.1)
    est = StateEstimator(cfg, dynamics)
    e = est.step(standing_sample(dynamics))
    assert e.pelvis_position[:2] == pytest.approx([0.5, -0.2])
    assert e.contact_positions[:, 2].min() == pytest.approx(0.1)
    assert e.pelvis_position[2] == pytest.approx(dynamics.q_nominal[2] + 0.1, abs=1e-5)
    assert e.contact_active.all() and e.phase == PHASE_DOUBLE_SUPPORT


def test_swing_foot_does_not_move_the_pelvis_and_relatches_at_touchdown(config, dynamics) -> None:
    est = StateEstimator(config, dynamics)
    s = standing_sample(dynamics)
    start = est.step(s).pelvis_position.copy()
    est.set_contacts(LEFT + RIGHT, [True] * 4 + [False] * 4)
    i_knee, i_hip = JOINT_NAMES.index("r_knee_pitch"), JOINT_NAMES.index("r_hip_pitch")
    for k in range(1, 20):                          # lift the right leg
        s.stamp_ns = k * PERIOD_NS
        s.joint_position[i_knee] += 0.02
        s.joint_position[i_hip] -= 0.01
        e = est.step(s)
        assert e.phase == PHASE_LEFT_SUPPORT and e.kinematic
    np.testing.assert_allclose(e.pelvis_position, start, atol=1e-12)
    right_now = e.contact_positions[4:].copy()
    assert right_now[:, 2].min() > 0.01             # the swing foot is up
    est.set_contacts(LEFT + RIGHT, [True] * 8)     # touchdown where the foot is now
    s.stamp_ns += PERIOD_NS
    e = est.step(s)
    assert e.phase == PHASE_DOUBLE_SUPPORT
    np.testing.assert_allclose(est.contacts.latched[4:], right_now, atol=1e-12)
    np.testing.assert_allclose(e.pelvis_position, start, atol=1e-12)


def test_force_gating_and_flight(config, dynamics) -> None:
    est = StateEstimator(config, dynamics)
    s = standing_sample(dynamics)
    est.step(s)
    s.ft_right[2] = 0.5 * config.contact_force_threshold          # right foot unloaded
    s.stamp_ns = PERIOD_NS
    e = est.step(s)
    assert e.phase == PHASE_LEFT_SUPPORT and not e.contact_active[4:].any()
    assert e.foot_normal_force == pytest.approx([300.0, 0.5 * config.contact_force_threshold])
    ungated = StateEstimator(dataclasses.replace(config, gate_contacts_by_force=False), dynamics)
    ungated.step(s)
    assert ungated.step(s).phase == PHASE_DOUBLE_SUPPORT
    est.set_contacts([], [])                                       # lifted robot: no contact
    s.stamp_ns = 2 * PERIOD_NS
    e = est.step(s)
    assert e.phase == PHASE_FLIGHT and not e.kinematic and e.valid


def test_nan_sample_is_flagged_and_leaves_the_filters_untouched(config, dynamics) -> None:
    est = StateEstimator(config, dynamics)
    s = standing_sample(dynamics)
    est.step(s)
    state = est.kalman.state.copy()
    s.imu_gyro[1] = np.nan
    e = est.step(s)
    assert not e.valid and "imu_gyro" in e.reason
    np.testing.assert_array_equal(est.kalman.state, state)
    s.imu_gyro[1] = 0.0
    s.imu_quat[:] = (0.0, 0.0, 0.0, 1.2)
    e = est.step(s)
    assert not e.valid and "quaternion" in e.reason
    s.imu_quat[:] = (0.0, 0.0, 0.0, 1.0)
    assert est.step(s).valid


def test_robot_down_has_no_dcm_but_the_rest_of_the_estimate(config, dynamics) -> None:
    """CoM less than min_com_height above the support: invalid, ω and ξ NaN, the rest estimated."""
    standing = StateEstimator(config, dynamics).step(standing_sample(dynamics))
    assert standing.valid and not standing.down
    height = standing.com[2] - standing.support_height
    est = StateEstimator(dataclasses.replace(config, min_com_height=height + 0.01), dynamics)
    e = est.step(standing_sample(dynamics))
    assert e.down and not e.valid and "robot down" in e.reason
    assert np.isnan(e.omega) and np.isnan(e.dcm).all()
    for name in ("q", "v", "com", "contact_positions", "linear_momentum"):
        np.testing.assert_allclose(getattr(e, name), getattr(standing, name), atol=1e-12, err_msg=name)
    s = standing_sample(dynamics)
    s.imu_gyro[1] = np.nan
    e = est.step(s)
    assert not e.down and not e.valid and "imu_gyro" in e.reason, "bad input is not 'down'"


def test_joint_name_and_length_errors_name_the_joints(config, dynamics) -> None:
    names = list(JOINT_NAMES)
    np.testing.assert_array_equal(joint_index(names[::-1]), np.arange(30)[::-1])
    with pytest.raises(JointNameError, match="missing \\['neck_pitch'\\].*unknown \\['nek_pitch'\\]"):
        joint_index(names[:-1] + ["nek_pitch"])
    est = StateEstimator(config, dynamics)
    s = standing_sample(dynamics)
    s.joint_position = s.joint_position[:29]
    with pytest.raises(JointNameError, match="joint_position must have 30"):
        est.step(s)


def test_bad_contact_and_acceleration_inputs(config, dynamics) -> None:
    est = StateEstimator(config, dynamics)
    with pytest.raises(ContactNameError, match="l_toe"):
        est.set_contacts(["l_toe"], [True])
    with pytest.raises(AccelerationInputError, match="36"):
        est.set_acceleration_input(np.zeros(30), 0)
    with pytest.raises(AccelerationInputError, match="non-finite"):
        est.set_acceleration_input(np.full(36, np.nan), 0)
    s = standing_sample(dynamics)
    est.set_acceleration_input(np.ones(36), 0)
    s.stamp_ns = PERIOD_NS
    assert est.step(s).acceleration_input
    s.stamp_ns = int(PERIOD_NS + config.input_timeout * 1e9 + 1)    # QP answer too old: u = 0
    assert not est.step(s).acceleration_input


def test_with_sim_bridge_sensors(config, dynamics) -> None:
    """The simulator's sensor conventions (IMU w-first quaternion, F/T ground-on-foot) end to end."""
    from sim_bridge.actuation import MODE_IMPEDANCE, JointCommandData
    from sim_bridge.core import SimCore, default_params

    core = SimCore(default_params())
    s = core.reset()
    n = len(JOINT_NAMES)
    q0 = s.q.copy()
    cmd = JointCommandData(MODE_IMPEDANCE, np.zeros(n), np.zeros(n), q0.copy(), np.full(n, 2000.0), np.full(n, 40.0))
    est = StateEstimator(config, dynamics)
    inp = SensorInput.zeros()
    waist = JOINT_NAMES.index("waist_yaw")
    pos_err, com_err = [], []
    for k in range(250):
        inp.stamp_ns = s.stamp_ns
        inp.joint_position[:], inp.joint_velocity[:] = s.q, s.qd
        w, x, y, z = s.imu_quat
        inp.imu_quat[:] = (x, y, z, w)
        inp.imu_gyro[:], inp.ft_left[:], inp.ft_right[:] = s.imu_gyro, s.ft_left, s.ft_right
        e = est.step(inp)
        assert e.valid, e.reason
        pos_err.append(e.pelvis_position - s.base_pos)
        com_err.append(e.com - s.com)
        cmd.position[waist] = q0[waist] + 0.3 * np.sin(2 * np.pi * k * config.dt)
        cmd.sensor_stamp_ns = s.stamp_ns
        s = core.step(cmd)
    assert np.abs(pos_err).max() < 0.01
    assert np.abs(com_err).max() < 0.01
    assert e.phase == PHASE_DOUBLE_SUPPORT
    assert np.all(e.foot_normal_force > config.contact_force_threshold)
    assert e.foot_normal_force.sum() == pytest.approx(dynamics.mass * config.gravity, rel=0.2)


def test_an_imu_repeating_bit_for_bit_is_frozen_and_the_estimate_invalid(dynamics) -> None:
    cfg = EstimatorConfig.from_params({**load_params("state_estimator"), "encoders_frozen_samples": 0})
    est = StateEstimator(cfg, dynamics)
    s = standing_sample(dynamics)
    rng = np.random.default_rng(0)
    for _ in range(3 * cfg.imu_frozen_samples):            # a live IMU: noise on the rates
        s.stamp_ns += 2_000_000
        s.imu_gyro[:] = rng.normal(0.0, 0.005, 3)
        assert est.step(s).valid
    for k in range(cfg.imu_frozen_samples):                # then stuck
        s.stamp_ns += 2_000_000
        e = est.step(s)
    assert not e.valid and "IMU frozen" in e.reason, e.reason
    s.stamp_ns += 2_000_000
    s.imu_gyro[0] += 1e-4                                  # alive again
    assert est.step(s).valid


def test_joint_encoders_all_repeating_bit_for_bit_are_frozen(dynamics) -> None:
    cfg = EstimatorConfig.from_params({**load_params("state_estimator"), "imu_frozen_samples": 0})
    est = StateEstimator(cfg, dynamics)
    s = standing_sample(dynamics)
    q0 = s.joint_position.copy()
    for k in range(3 * cfg.encoders_frozen_samples):       # one joint moving by an LSB is alive
        s.stamp_ns += 2_000_000
        s.joint_position[5] = q0[5] + (k % 2) * 2.4e-5
        assert est.step(s).valid
    for _ in range(cfg.encoders_frozen_samples):
        s.stamp_ns += 2_000_000
        e = est.step(s)
    assert not e.valid and "joint encoders frozen" in e.reason, e.reason
