"""The THOR-like MJCF: structure promised by the robot contract, the standing keyframe, toe-off limits."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.robot import (CONTACT_SITES, FT_SENSORS, FT_SITES, HAND_SITES, IMU_SENSORS, IMU_SITE,
                            JOINT_NAMES, MODEL_PATH, PELVIS, SEA_JOINTS, SOLE_SITES, STAND_KEYFRAME)

# Peak torque limits of the contract (Nm), by joint name suffix.
CONTRACT_TORQUE = {"hip_yaw": 89, "hip_roll": 311, "hip_pitch": 120, "knee_pitch": 120, "ankle_pitch": 180,
                   "ankle_roll": 180, "waist_yaw": 150, "waist_pitch": 150, "shoulder_pitch": 80,
                   "shoulder_roll": 80, "shoulder_yaw": 80, "elbow_pitch": 60, "wrist_yaw": 20, "wrist_roll": 20,
                   "wrist_pitch": 20, "neck_yaw": 10, "neck_pitch": 10}


def contract_torque(joint: str) -> float:
    return CONTRACT_TORQUE[joint[2:] if joint[:2] in ("l_", "r_") else joint]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))


def obj_id(model, kind, name) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    assert idx >= 0, f"missing {kind} {name}"
    return idx


def test_joints_and_actuators_follow_the_contract(model):
    assert model.opt.timestep == 0.0005
    assert (model.nq, model.nv, model.nu) == (37, 36, 30)
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert model.body(model.jnt_bodyid[0]).name == PELVIS
    names = tuple(model.joint(i).name for i in range(1, model.njnt))
    assert names == JOINT_NAMES
    assert np.all(model.jnt_type[1:] == mujoco.mjtJoint.mjJNT_HINGE)
    assert np.all(model.body_jntnum <= 1), "one joint per body (pinocchio merges joints of one body)"
    for i, joint in enumerate(JOINT_NAMES):
        tau = contract_torque(joint)
        assert model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
        assert model.actuator_trnid[i, 0] == i + 1, f"actuator {i} must drive {joint}"
        np.testing.assert_array_equal(model.actuator_gear[i], [1, 0, 0, 0, 0, 0])
        np.testing.assert_array_equal(model.actuator_ctrlrange[i], [-tau, tau])
        assert model.actuator_ctrllimited[i]
        np.testing.assert_array_equal(model.jnt_actfrcrange[i + 1], [-tau, tau])
        assert 0 < model.dof_armature[i + 6] <= 0.01 and 0 < model.dof_damping[i + 6] <= 0.1
    assert SEA_JOINTS == JOINT_NAMES[:12]


def test_frames_sites_and_sensors_exist(model):
    for body in (PELVIS, "l_foot", "r_foot", "l_sole", "r_sole", "torso", "head", "l_hand", "r_hand"):
        obj_id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    for side, s in (("left", "l"), ("right", "r")):
        sole = obj_id(model, mujoco.mjtObj.mjOBJ_BODY, f"{s}_sole")
        assert model.body_jntnum[sole] == 0 and model.body(model.body_parentid[sole]).name == f"{s}_foot"
        for site in (*CONTACT_SITES[side], SOLE_SITES[side], FT_SITES[side]):
            assert model.site_bodyid[obj_id(model, mujoco.mjtObj.mjOBJ_SITE, site)] == sole
        hand = obj_id(model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITES[side])
        assert model.body(model.site_bodyid[hand]).name == f"{s}_hand"
        force, torque = (obj_id(model, mujoco.mjtObj.mjOBJ_SENSOR, n) for n in FT_SENSORS[side])
        assert model.sensor_type[force] == mujoco.mjtSensor.mjSENS_FORCE
        assert model.sensor_type[torque] == mujoco.mjtSensor.mjSENS_TORQUE
        ft_site = obj_id(model, mujoco.mjtObj.mjOBJ_SITE, FT_SITES[side])
        assert model.sensor_objid[force] == model.sensor_objid[torque] == ft_site
    imu = obj_id(model, mujoco.mjtObj.mjOBJ_SITE, IMU_SITE)
    assert model.body(model.site_bodyid[imu]).name == PELVIS
    for key, kind in (("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT), ("gyro", mujoco.mjtSensor.mjSENS_GYRO),
                      ("accel", mujoco.mjtSensor.mjSENS_ACCELEROMETER)):
        sensor = obj_id(model, mujoco.mjtObj.mjOBJ_SENSOR, IMU_SENSORS[key])
        assert model.sensor_type[sensor] == kind and model.sensor_objid[sensor] == imu


def test_sole_is_025_by_0125_with_corner_sites_in_order(model):
    for side in ("left", "right"):
        pos = np.array([model.site_pos[obj_id(model, mujoco.mjtObj.mjOBJ_SITE, s)] for s in CONTACT_SITES[side]])
        toe_outer, toe_inner, heel_outer, heel_inner = pos
        assert toe_outer[0] - heel_outer[0] == pytest.approx(0.25)
        assert abs(toe_outer[1] - toe_inner[1]) == pytest.approx(0.125)
        outward = 1.0 if side == "left" else -1.0
        assert outward * (toe_outer[1] - toe_inner[1]) > 0 and outward * (heel_outer[1] - heel_inner[1]) > 0
        assert np.allclose(pos[:, 2], pos[0, 2])
        centre = model.site_pos[obj_id(model, mujoco.mjtObj.mjOBJ_SITE, SOLE_SITES[side])]
        np.testing.assert_allclose(centre, pos.mean(axis=0), atol=1e-12)


def test_sole_corners_and_the_shell_above_the_knees_touch_the_floor_only_and_inertias_are_physical(model):
    floor = obj_id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    corners = {obj_id(model, mujoco.mjtObj.mjOBJ_GEOM, s) for side in CONTACT_SITES for s in CONTACT_SITES[side]}
    collides = lambda a, b: bool(model.geom_contype[a] & model.geom_conaffinity[b]  # noqa: E731
                                 or model.geom_contype[b] & model.geom_conaffinity[a])
    lower_leg = ("shin", "ankle", "foot")
    shell = set()
    for g in range(model.ngeom):
        if g in corners or g == floor:
            continue
        body = g_body = int(model.geom_bodyid[g])
        names = []
        while body:
            names.append(model.body(body).name)
            body = int(model.body_parentid[body])
        if any(k in n for n in names for k in lower_leg):
            assert not collides(g, floor), f"{model.body(g_body).name}: below the knee only the corners touch"
        else:
            assert collides(g, floor), f"{model.body(g_body).name}: a fallen robot must lie on the floor"
            shell.add(g)
    assert len(shell) > 10 and not any(collides(a, b) for a in shell | corners for b in shell | corners)
    for a in corners:
        assert collides(a, floor)
        assert not any(collides(a, b) for b in corners)
        assert model.geom_size[a, 0] == pytest.approx(0.005)
    for b in range(1, model.nbody):
        inertia = model.body_inertia[b]
        assert model.body_mass[b] > 0 and np.all(inertia > 0), model.body(b).name
        assert np.all(inertia.sum() - inertia >= inertia - 1e-12), f"{model.body(b).name}: triangle inequality"


def test_stand_keyframe_touches_floor_with_all_corners_and_com_over_support(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, obj_id(model, mujoco.mjtObj.mjOBJ_KEY, STAND_KEYFRAME))
    mujoco.mj_forward(model, data)
    corner_geoms = {obj_id(model, mujoco.mjtObj.mjOBJ_GEOM, s) for side in CONTACT_SITES for s in CONTACT_SITES[side]}
    floor = obj_id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    touching = {int(c.geom1) if c.geom2 == floor else int(c.geom2) for c in data.contact[:data.ncon]}
    assert data.ncon == 8 and touching == corner_geoms
    sites = [obj_id(model, mujoco.mjtObj.mjOBJ_SITE, s) for side in CONTACT_SITES for s in CONTACT_SITES[side]]
    np.testing.assert_allclose(data.site_xpos[sites, 2], 0.0, atol=2e-6)
    mass, com = model.body_subtreemass[0], data.subtree_com[0]
    assert 55.0 <= mass <= 65.0
    assert 0.85 <= com[2] <= 0.95
    hull = ConvexHull(data.site_xpos[sites, :2])
    margins = -(hull.equations[:, :2] @ com[:2] + hull.equations[:, 2])
    assert margins.min() > 0.03, f"CoM only {margins.min():.3f} m inside the support polygon"
    # the nominal stance is a slightly bent-knee posture, within every joint limit
    q = data.qpos[7:]
    assert np.all((q > model.jnt_range[1:, 0]) & (q < model.jnt_range[1:, 1]))


def flat_foot_leg_ik(dyn: RobotDynamics, x_behind: float) -> np.ndarray | None:
    """Sagittal hip pitch, knee, ankle pitch of a flat foot x_behind the hip at the nominal hip height.

    Pelvis upright at its nominal height; returns None when the ankle is out of reach.
    """
    dyn.update(dyn.q_nominal, np.zeros(dyn.nv))
    hip, knee, ankle = (dyn.position(f"l_{j}") for j in ("hip_pitch", "knee_pitch", "ankle_pitch"))
    thigh, shin = np.linalg.norm(knee - hip), np.linalg.norm(ankle - knee)
    height = hip[2] - ankle[2]
    reach = math.hypot(height, x_behind)
    if reach > thigh + shin:
        return None
    k = math.acos((reach**2 - thigh**2 - shin**2) / (2 * thigh * shin))
    p = math.atan2(x_behind, height) - math.atan2(shin * math.sin(k), thigh + shin * math.cos(k))
    return np.array([p, k, -(p + k)])


@pytest.mark.parametrize("x_behind", [0.0, 0.05, 0.10, 0.15, 0.17, -0.10, -0.17, 0.18, 0.20, 0.25])
def test_stride_beyond_0175_m_needs_toe_off(x_behind):
    """Flat-footed double support at the nominal pelvis height fits the limits only up to 0.175 m.

    At 0.175 m between hip and trailing ankle the knee reaches its 0 rad limit (straight leg), so
    longer strides need the paper's toe-off (Sec. 4.2); the ankle dorsiflexion limit (-0.35 rad)
    stays clear of this range (it binds first when the pelvis is lowered).
    """
    dyn = RobotDynamics.from_mjcf()
    idx = [JOINT_NAMES.index(f"l_{j}") for j in ("hip_pitch", "knee_pitch", "ankle_pitch")]
    angles = flat_foot_leg_ik(dyn, x_behind)
    feasible = angles is not None and bool(np.all((angles >= dyn.q_lower[idx]) & (angles <= dyn.q_upper[idx])))
    assert feasible == (abs(x_behind) < 0.175)
    if angles is not None:  # the IK is consistent with the model's forward kinematics
        q = dyn.q_nominal.copy()
        q[7 + np.array(idx)] = angles
        dyn.update(q, np.zeros(dyn.nv))
        offset = dyn.position("l_hip_pitch") - dyn.position("l_ankle_pitch")
        assert offset[0] == pytest.approx(x_behind, abs=1e-9)
        np.testing.assert_allclose(dyn.placement("l_sole").rotation, np.eye(3), atol=1e-9)
