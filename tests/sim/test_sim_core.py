"""Simulator core (no ROS): determinism, hanging robot under gravity compensation, requests."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim_bridge.actuation import MODE_IMPEDANCE, CommandError
from sim_bridge.core import SimCore, default_drive_params, default_params
from sim_bridge.errors import SimRequestError
from thor_wbc.control.gravity_comp import GravityCompensator
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.params import PARAMS_DIR, load_params


@pytest.fixture(scope="module")
def dynamics() -> RobotDynamics:
    return RobotDynamics.from_mjcf()


DRIVES_YAML = PARAMS_DIR / "drives.yaml"
needs_drive_params = pytest.mark.skipif(not DRIVES_YAML.is_file(), reason=f"{DRIVES_YAML} missing")


def make_core(**overrides) -> SimCore:
    p = default_params()
    for key, value in overrides.items():
        p[key] = value
    return SimCore(p, default_drive_params() if p["drive_mode"] == "sea" else None)


def gravity_comp_run(core: SimCore, comp: GravityCompensator, periods: int, record=None) -> None:
    for _ in range(periods):
        s = core.sample
        c = comp.compute(s.q, s.imu_quat)
        cmd = core.decode(MODE_IMPEDANCE, core.joint_names, c.effort, c.velocity, c.position,
                          c.stiffness, c.damping, s.stamp_ns)
        core.step(cmd)
        if record is not None:
            record.append(core.sample.copy())


def stream_bytes(samples) -> bytes:
    keys = ("q", "qd", "tau", "imu_quat", "imu_gyro", "imu_accel", "ft_left", "ft_right", "base_pos", "com")
    return b"".join(s.stamp_ns.to_bytes(8, "little") + b"".join(getattr(s, k).tobytes() for k in keys)
                    for s in samples)


def test_identical_runs_give_identical_sensor_streams(dynamics):
    streams = []
    for seed in (3, 3, 4):
        core = make_core(seed=seed)
        comp = GravityCompensator.from_params(load_params("gravity_comp"), dynamics)
        rec = []
        gravity_comp_run(core, comp, 50, rec)
        core.request_push("torso", (0.05, 0.0, 0.2), (0.0, 80.0, 0.0), 0.02)
        gravity_comp_run(core, comp, 100, rec)
        streams.append(stream_bytes(rec))
        assert rec[-1].stamp_ns == 150 * core.period_ns
    assert streams[0] == streams[1], "same seed and commands must reproduce the sensor stream exactly"
    assert streams[0] != streams[2], "the seed must change the sensor noise (else the check above is vacuous)"


@pytest.mark.parametrize("drive_mode, transport", [
    ("ideal", "can"), pytest.param("sea", "direct", marks=needs_drive_params),
    pytest.param("sea", "can", marks=needs_drive_params)])
def test_hanging_robot_holds_its_pose_under_gravity_compensation(dynamics, drive_mode, transport):
    core = make_core(fixed_base=True, drive_mode=drive_mode, sea_transport=transport)
    comp = GravityCompensator.from_params(load_params("gravity_comp"), dynamics)
    q0 = core.sample.q.copy()
    gravity_comp_run(core, comp, int(2.0 / core.period))
    drift = np.abs(core.sample.q - q0)
    assert core.time == pytest.approx(2.0)
    assert drift.max() < 0.01, f"{drive_mode}: joint {core.joint_names[int(np.argmax(drift))]} drifted {drift.max():.4f} rad"
    assert np.all(core.sample.ft_left[:3] < 10) and core.status()["level"] == 0
    core.close()


def test_hanging_robot_falls_without_compensation():
    """The hold test can fail: in safe damping only, the legs and arms sag under gravity."""
    core = make_core(fixed_base=True)
    q0 = core.sample.q.copy()
    for _ in range(int(1.0 / core.period)):
        core.step()
    assert np.abs(core.sample.q - q0).max() > 0.05
    assert core.status()["level"] == 1


def test_push_delivers_the_requested_impulse_and_moment():
    core = make_core(seed=0)
    m, d = core.physics.model, core.physics.data
    m.opt.gravity[:] = 0.0
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    core.reset()  # recompute the first step's forward quantities without gravity and contacts
    mass = float(m.body_subtreemass[1])
    point, force, duration = np.array([0.0, 0.1, 0.05]), np.array([300.0, 0.0, 0.0]), 0.01
    push = core.request_push("pelvis", point, force, duration)
    np.testing.assert_allclose(push.impulse, force * duration)
    p_world = d.xpos[1] + d.xmat[1].reshape(3, 3) @ point
    lever = p_world - d.subtree_com[1]
    for _ in range(10):
        core.step()
    mujoco.mj_subtreeVel(m, d)
    np.testing.assert_allclose(mass * d.subtree_linvel[1], push.impulse, atol=0.02)
    np.testing.assert_allclose(d.subtree_angmom[1], np.cross(lever, push.impulse), atol=0.01)
    assert not d.xfrc_applied.any(), "the push must end after its duration"


@pytest.mark.parametrize("args, reason", [
    (("no_such_body", (0, 0, 0), (1, 0, 0), 0.1), "unknown body"),
    (("pelvis", (0, 0, 0), (math.nan, 0, 0), 0.1), "finite"),
    (("pelvis", (0, 0, 0), (1, 0, 0), -0.1), "positive"),
    (("pelvis", (0, 0, 0), (1, 0, 0), math.inf), "positive"),
    (("pelvis", (0, 0, 0), (1e6, 0, 0), 0.1), "exceeds"),
    (("pelvis", (0, 0, 0), (1, 0, 0), 100.0), "exceeds"),
    (("pelvis", (5, 0, 0), (1, 0, 0), 0.1), "offset"),
    (("pelvis", (0, 0), (1, 0, 0), 0.1), "3 components"),
])
def test_invalid_pushes_are_rejected_with_a_reason(args, reason):
    core = make_core()
    with pytest.raises(SimRequestError, match=reason):
        core.request_push(*args)
    assert not core.physics.pushes.active


@pytest.mark.parametrize("name, parameter, reason", [
    ("lava", 0.0, "unknown terrain"), ("slope", math.nan, "finite"), ("slope", 60.0, "outside"),
    ("compliant", 1.0, "outside"), ("low_friction", -0.1, "outside"), ("debris", 1.0, "outside"),
])
def test_invalid_terrains_are_rejected(name, parameter, reason):
    core = make_core()
    with pytest.raises(SimRequestError, match=reason):
        core.request_terrain(name, parameter)
    assert core.reset() is core.sample and core.options.terrain.name == "flat"


def _ground_height(core: SimCore, x: float) -> float:
    m, d = core.physics.model, core.physics.data
    geomid = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(m, d, np.array([x, 0.3, 5.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
    return 5.0 - dist


def test_terrains_are_built_at_reset():
    core = make_core()
    t = core.params["terrain"]
    core.request_terrain("slope", 10.0)
    assert core.options.terrain.name == "flat", "a terrain request takes effect at the next reset"
    core.reset()
    x0, length = float(t["slope"]["start_x"]), float(t["slope"]["length"])
    s = math.tan(math.radians(10.0))
    assert _ground_height(core, 0.0) == pytest.approx(0.0, abs=1e-9)
    assert _ground_height(core, x0 + 1.0) == pytest.approx(s * 1.0, abs=1e-6)
    assert _ground_height(core, x0 + 20.0) == pytest.approx(length * math.sin(math.radians(10.0)), abs=1e-6)
    core.request_terrain("slope", -10.0)
    core.reset()
    assert _ground_height(core, 0.0) == pytest.approx(0.0, abs=1e-9)
    assert _ground_height(core, x0 + 1.0) == pytest.approx(-s * 1.0, abs=1e-6)

    core.request_terrain("low_friction", 0.1)
    core.reset()
    for _ in range(20):
        core.step()
    d = core.physics.data
    assert d.ncon > 0 and np.allclose(d.contact.friction[: d.ncon, 0], 0.1)

    core.request_terrain("compliant", 5e4)
    core.reset()
    for _ in range(20):
        core.step()
    d = core.physics.data
    assert d.ncon > 0 and np.all(d.contact.solref[: d.ncon, 0] > 0.02), "softer than the default ground"

    core.request_terrain("debris", 0.03)
    core.reset()
    m = core.physics.model
    heights = [2 * m.geom(f"terrain_debris_{i}").size[2] for i in range(int(t["debris"]["count"]))]
    assert max(heights) <= 0.03 + 1e-12 and min(heights) >= 0.009
    assert core.stamp_ns > 0 and core.sample.stamp_ns == core.stamp_ns, "sim time continues across resets"


def test_hand_load_adds_mass_at_reset():
    core = make_core()
    m0 = float(core.physics.model.body_subtreemass[1])
    core.request_hand_load("left", 2.5)
    with pytest.raises(SimRequestError):
        core.request_hand_load("left", -1.0)
    with pytest.raises(SimRequestError):
        core.request_hand_load("middle", 1.0)
    core.reset()
    assert float(core.physics.model.body_subtreemass[1]) == pytest.approx(m0 + 2.5)


def test_malformed_commands_are_rejected():
    core = make_core()
    n = core.n
    names = list(core.joint_names)
    good = dict(mode=0, joint_names=names, effort=np.zeros(n), velocity=[], position=[], stiffness=[],
                damping=np.ones(n), sensor_stamp_ns=0)
    cmd = core.decode(**{**good, "joint_names": names[::-1], "effort": np.arange(n, dtype=float)})
    assert cmd.effort[0] == n - 1, "commands are reordered into the stack's joint order"
    for bad, reason in ((dict(mode=7), "mode"), (dict(joint_names=names[:-1]), "missing"),
                        (dict(effort=np.full(n, np.nan)), "non-finite"), (dict(effort=[]), "entries"),
                        (dict(damping=-np.ones(n)), ">= 0"), (dict(velocity=np.full(n, 1e200)), "too large")):
        with pytest.raises(CommandError, match=reason), np.errstate(over="ignore"):
            core.decode(**{**good, **bad})


def test_realtime_watchdog_puts_drives_in_safe_damping():
    core = make_core(fixed_base=True)
    n = core.n
    cmd = core.decode(0, core.joint_names, np.full(n, 1.0), [], [], [], [], core.stamp_ns)
    core.step(cmd, enforce_timeout=True)
    assert core.status()["mode"] == "impedance"
    steps = int(float(core.params["command_timeout"]) / core.period) + 2
    for _ in range(steps):
        core.step(None, enforce_timeout=True)
    st = core.status()
    assert st["mode"] == "damping" and "timeout" in st["message"] and st["command_timeouts"] == 1
    qd = core.physics.qd
    np.testing.assert_allclose(core.drives.torque(core.physics.q, qd), -float(core.params["safe_damping"]) * qd)


@needs_drive_params
def test_can_frame_loss_is_tolerated_and_counted(dynamics):
    core = make_core(fixed_base=True, drive_mode="sea", sea_transport="can")
    core.drives.faults.loss_rate = 0.05
    comp = GravityCompensator.from_params(load_params("gravity_comp"), dynamics)
    q0 = core.sample.q.copy()
    gravity_comp_run(core, comp, int(1.0 / core.period))
    st = core.status()
    assert st["rx_lost"] > 0 and st["tx_lost"] > 0
    assert st["level"] == 0, st["message"]
    assert np.abs(core.sample.q - q0).max() < 0.01
    assert np.all(np.isfinite(core.sample.tau)), "torque feedback arrives despite losses"
    core.close()


@needs_drive_params
def test_a_silent_drive_is_detected_and_all_drives_go_to_damping(dynamics):
    core = make_core(fixed_base=True, drive_mode="sea", sea_transport="can")
    comp = GravityCompensator.from_params(load_params("gravity_comp"), dynamics)
    gravity_comp_run(core, comp, 50)
    assert core.status()["level"] == 0
    node = core.drives.layout.drives[1]  # l_thigh: hip pitch + knee
    core.drives.faults.silent_nodes.add(node.node)
    timeout = float(core.params["can_feedback_timeout"])
    gravity_comp_run(core, comp, int(timeout / core.period) + 3)
    st = core.status()
    assert st["level"] == 2 and node.name in st["message"], st["message"]
    assert np.all(core.drives.bank.mode >= 2), "every drive in damping (or fault) mode"
    gravity_comp_run(core, comp, 50)  # commands keep coming: the fault stays latched, no crash
    assert core.status()["level"] == 2 and np.all(core.drives.bank.mode >= 2)
    core.drives.faults.silent_nodes.clear()
    core.reset()
    gravity_comp_run(core, comp, 10)
    assert core.status()["level"] == 0, "a reset clears the latched fault"
    core.close()


def test_a_control_rate_off_the_physics_steps_is_refused_with_the_rates_near_it():
    from sim_bridge.errors import SimConfigError

    with pytest.raises(SimConfigError, match=r"\(450 Hz\) is not a whole number of physics steps of 0.0005 s; "
                                             r"control rates near it that are: 500.0 Hz, 400.0 Hz"):
        make_core(control_rate_hz=450.0)
    with pytest.raises(SimConfigError, match=r"near it that are: 333.3333333333333 Hz"):
        make_core(control_rate_hz=333.333)
