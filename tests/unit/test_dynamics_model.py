"""RobotDynamics (pinocchio) against MuJoCo on the same MJCF, finite differences and conventions."""
from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from thor_wbc.dynamics.conventions import StateError, mujoco_to_pinocchio, pinocchio_to_mujoco
from thor_wbc.dynamics.model import NotUpdatedError, RobotDynamics, UnknownFrameError
from thor_wbc.robot import CONTACT_SITES, FT_SITES, HAND_SITES, IMU_SITE, JOINT_NAMES, MODEL_PATH, SOLE_SITES

ATOL = 1e-8
POINT_SITES = [*CONTACT_SITES["left"], *CONTACT_SITES["right"], *SOLE_SITES.values(), *FT_SITES.values(),
               *HAND_SITES.values(), IMU_SITE]


@pytest.fixture(scope="module")
def dyn() -> RobotDynamics:
    return RobotDynamics.from_mjcf()


@pytest.fixture(scope="module")
def mj() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    return model, mujoco.MjData(model)


def random_mujoco_state(model: mujoco.MjModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random base pose, joint angles within limits, random velocities (MuJoCo convention)."""
    qpos = np.empty(model.nq)
    qpos[0:3] = rng.uniform(-1.0, 1.0, 3) + (0, 0, 1)
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    lo, hi = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
    qpos[7:] = rng.uniform(lo, hi)
    qvel = rng.normal(scale=1.0, size=model.nv)
    return qpos, qvel


def base_velocity_map(qpos: np.ndarray, nv: int) -> np.ndarray:
    """T with qvel_mujoco = T v_pinocchio: rotates the base linear velocity from pelvis to world."""
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, qpos[3:7])
    T = np.eye(nv)
    T[0:3, 0:3] = rot.reshape(3, 3)
    return T


def states(model: mujoco.MjModel, count: int = 5, seed: int = 0):
    rng = np.random.default_rng(seed)
    return [random_mujoco_state(model, rng) for _ in range(count)]


def mujoco_forward(model, data, qpos, qvel):
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    mujoco.mj_forward(model, data)


def test_mass_matrix_matches_mujoco(dyn, mj):
    model, data = mj
    M_mj = np.zeros((model.nv, model.nv))
    for qpos, qvel in states(model):
        mujoco_forward(model, data, qpos, qvel)
        mujoco.mj_fullM(model, data, M_mj)
        q, v = mujoco_to_pinocchio(qpos, qvel)
        dyn.update(q, v)
        T = base_velocity_map(qpos, model.nv)
        np.testing.assert_allclose(dyn.H, T.T @ M_mj @ T, rtol=0, atol=ATOL)


def test_bias_forces_match_mujoco(dyn, mj):
    """nle = T^T (qfrc_bias + M Ṫ v): MuJoCo's base coordinates differ by T (see base_velocity_map).

    With q̈_mj = T v̇ + Ṫ v and Ṫ v = [R (ω × v_lin); 0], projecting MuJoCo's equation of motion by
    T^T gives pinocchio's H v̇ + C.
    """
    model, data = mj
    M_mj = np.zeros((model.nv, model.nv))
    for qpos, qvel in states(model, seed=1):
        mujoco_forward(model, data, qpos, qvel)
        mujoco.mj_fullM(model, data, M_mj)
        q, v = mujoco_to_pinocchio(qpos, qvel)
        dyn.update(q, v)
        T = base_velocity_map(qpos, model.nv)
        tdot_v = np.zeros(model.nv)
        tdot_v[0:3] = T[0:3, 0:3] @ np.cross(v[3:6], v[0:3])
        np.testing.assert_allclose(dyn.C, T.T @ (data.qfrc_bias + M_mj @ tdot_v), rtol=0, atol=ATOL)


def test_com_mass_and_momentum_match_mujoco(dyn, mj):
    model, data = mj
    assert dyn.mass == pytest.approx(model.body_subtreemass[0], abs=1e-12)
    for qpos, qvel in states(model, seed=2):
        mujoco_forward(model, data, qpos, qvel)
        mujoco.mj_subtreeVel(model, data)
        dyn.update(*mujoco_to_pinocchio(qpos, qvel))
        np.testing.assert_allclose(dyn.com, data.subtree_com[1], rtol=0, atol=ATOL)
        np.testing.assert_allclose(dyn.com_velocity, data.subtree_linvel[1], rtol=0, atol=ATOL)
        h = dyn.A @ mujoco_to_pinocchio(qpos, qvel)[1]
        np.testing.assert_allclose(h[:3], dyn.mass * data.subtree_linvel[1], rtol=0, atol=ATOL)
        np.testing.assert_allclose(h[3:], data.subtree_angmom[1], rtol=0, atol=ATOL)


def test_site_jacobians_and_positions_match_mujoco(dyn, mj):
    model, data = mj
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    for qpos, qvel in states(model, count=3, seed=3):
        mujoco_forward(model, data, qpos, qvel)
        dyn.update(*mujoco_to_pinocchio(qpos, qvel))
        T = base_velocity_map(qpos, model.nv)
        for site in POINT_SITES:
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
            mujoco.mj_jacSite(model, data, jacp, jacr, sid)
            np.testing.assert_allclose(dyn.point_jacobian(site), jacp @ T, rtol=0, atol=ATOL)
            np.testing.assert_allclose(dyn.frame_jacobian(site)[3:], jacr @ T, rtol=0, atol=ATOL)
            np.testing.assert_allclose(dyn.position(site), data.site_xpos[sid], rtol=0, atol=ATOL)
            np.testing.assert_allclose(dyn.placement(site).rotation, data.site_xmat[sid].reshape(3, 3),
                                       rtol=0, atol=ATOL)


def test_drift_terms_match_finite_differences(dyn, mj):
    """Ȧq̇ (Eq. 3) and J̇q̇ (Eq. 10) = d/dt of A q̇ and J q̇ along q(t) = q ⊕ t v (there q̈ = 0)."""
    model, _ = mj
    eps = 1e-5
    for qpos, qvel in states(model, count=3, seed=4):
        q, v = mujoco_to_pinocchio(qpos, qvel)
        samples = {}
        for sign in (-1.0, 1.0):
            dyn.update(pin.integrate(dyn.model, q, sign * eps * v), v)
            samples[sign] = (dyn.A @ v, {s: dyn.frame_jacobian(s) @ v for s in POINT_SITES})
        dyn.update(q, v)
        adot_fd = (samples[1.0][0] - samples[-1.0][0]) / (2 * eps)
        np.testing.assert_allclose(dyn.Adot_v, adot_fd, rtol=0, atol=1e-6 * max(1.0, np.abs(adot_fd).max()))
        for s in POINT_SITES:
            jdot_fd = (samples[1.0][1][s] - samples[-1.0][1][s]) / (2 * eps)
            np.testing.assert_allclose(dyn.frame_jdot_v(s), jdot_fd, rtol=0, atol=1e-6 * max(1.0, np.abs(jdot_fd).max()))
            np.testing.assert_array_equal(dyn.point_jdot_v(s), dyn.frame_jdot_v(s)[:3])


def test_point_kinematics_stacks_the_per_frame_quantities(dyn, mj):
    """The QP's batched call fills exactly what point_jacobian / point_jdot_v / position give."""
    model, _ = mj
    ids = [dyn.frame_id(s) for s in POINT_SITES]
    J = np.full((3 * len(ids), dyn.nv), np.nan)
    jdot_v, r = np.full(3 * len(ids), np.nan), np.full((len(ids), 3), np.nan)
    for qpos, qvel in states(model, count=2, seed=7):
        dyn.update(*mujoco_to_pinocchio(qpos, qvel))
        dyn.point_kinematics(ids, J, jdot_v, r)
        for i, s in enumerate(POINT_SITES):
            np.testing.assert_array_equal(J[3 * i: 3 * i + 3], dyn.point_jacobian(s))
            np.testing.assert_array_equal(jdot_v[3 * i: 3 * i + 3], dyn.point_jdot_v(s))
            np.testing.assert_array_equal(r[i], dyn.position(s))
    with pytest.raises(NotUpdatedError):
        RobotDynamics.from_mjcf().point_kinematics(ids, J, jdot_v, r)


def test_momentum_derivative_along_accelerated_trajectory(dyn, mj):
    """ḣ = Ȧq̇ + Aq̈ (Eq. 3) with q̈ ≠ 0: central differences of h along q(t) = q ⊕ (t v + t²/2 a)."""
    model, _ = mj
    eps = 1e-5
    rng = np.random.default_rng(5)
    qpos, qvel = random_mujoco_state(model, rng)
    q, v = mujoco_to_pinocchio(qpos, qvel)
    a = rng.normal(size=model.nv)
    h = {}
    for t in (-eps, eps):
        dyn.update(pin.integrate(dyn.model, q, t * v + 0.5 * t * t * a), v + t * a)
        h[t] = dyn.A @ (v + t * a)
    dyn.update(q, v)
    hdot_fd = (h[eps] - h[-eps]) / (2 * eps)
    np.testing.assert_allclose(dyn.Adot_v + dyn.A @ a, hdot_fd, rtol=0, atol=1e-6 * np.abs(hdot_fd).max())


def test_rnea_is_h_qdd_plus_c(dyn, mj):
    model, _ = mj
    qpos, qvel = states(model, count=1, seed=6)[0]
    q, v = mujoco_to_pinocchio(qpos, qvel)
    a = np.random.default_rng(6).normal(size=model.nv)
    dyn.update(q, v)
    np.testing.assert_allclose(dyn.rnea(q, v, a), dyn.H @ a + dyn.C, rtol=0, atol=ATOL)
    h_before = dyn.H.copy()
    dyn.rnea(dyn.q_nominal, np.zeros(model.nv), a)  # must not disturb the last update
    np.testing.assert_array_equal(dyn.H, h_before)


def test_conventions_round_trip_and_velocity_meaning(mj):
    model, data = mj
    for qpos, qvel in states(model, seed=7):
        q, v = mujoco_to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q[3:7], [*qpos[4:7], qpos[3]], atol=1e-15)
        back_qpos, back_qvel = pinocchio_to_mujoco(q, v)
        np.testing.assert_allclose(back_qpos, qpos, atol=1e-14)
        np.testing.assert_allclose(back_qvel, qvel, atol=1e-14)
        # v[0:3] is the pelvis-frame linear velocity: R v_lin = world velocity of the pelvis origin
        mujoco_forward(model, data, qpos, qvel)
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, 1, vel, 1)  # local frame
        np.testing.assert_allclose(v[0:3], vel[3:6], atol=1e-12)
        np.testing.assert_allclose(v[3:6], vel[0:3], atol=1e-12)


def test_model_attributes(dyn):
    assert (dyn.nq, dyn.nv, dyn.n) == (37, 36, 30)
    assert dyn.joint_names == JOINT_NAMES
    assert dyn.q_lower.shape == dyn.q_upper.shape == dyn.tau_max.shape == (30,)
    assert np.all(dyn.q_lower < dyn.q_upper)
    assert np.all((dyn.q_nominal[7:] >= dyn.q_lower) & (dyn.q_nominal[7:] <= dyn.q_upper))
    assert dyn.tau_max[JOINT_NAMES.index("l_hip_roll")] == 311.0  # 2 SEAs x 0.070 m hip-roll lever (docs/drives.md)
    assert "mass=60" in repr(dyn)


def test_bad_input_raises_clear_errors():
    dyn = RobotDynamics.from_mjcf()
    with pytest.raises(NotUpdatedError):
        _ = dyn.H
    q, v = dyn.q_nominal.copy(), np.zeros(dyn.nv)
    with pytest.raises(StateError, match="shape"):
        dyn.update(q[:-1], v)
    with pytest.raises(StateError, match="shape"):
        dyn.update(q, np.zeros((dyn.nv, 1)))
    bad = q.copy()
    bad[10] = np.nan
    with pytest.raises(StateError, match="non-finite"):
        dyn.update(bad, v)
    bad_v = v.copy()
    bad_v[3] = np.inf
    with pytest.raises(StateError, match=r"non-finite entries in v at \[3\]"):
        dyn.update(q, bad_v)
    bad_v[3] = 1e200  # finite, but no physical rate: refused as well, with its own reason
    with pytest.raises(StateError, match="too large"), np.errstate(over="ignore"):
        dyn.update(q, bad_v)
    bad = q.copy()
    bad[3:7] = (0, 0, 0, 2)
    with pytest.raises(StateError, match="quaternion"):
        dyn.update(bad, v)
    with pytest.raises(StateError, match="non-finite entries in a"):
        dyn.rnea(q, v, np.full(dyn.nv, np.nan))
    dyn.update(q, v)
    with pytest.raises(UnknownFrameError, match="no_such_site"):
        dyn.point_jacobian("no_such_site")
    with pytest.raises(ValueError):
        dyn.H[0, 0] = 1.0  # read-only: callers cannot corrupt the cached terms
    with pytest.raises(StateError, match="quaternion"):
        mujoco_to_pinocchio(np.zeros(37), np.zeros(36))
    with pytest.raises(StateError, match="len"):
        pinocchio_to_mujoco(np.zeros(37), np.zeros(37))
