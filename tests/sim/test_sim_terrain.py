"""The moving and tilted terrains of the simulator (no ROS): incline, balance board, loose pieces,
friction on any terrain, and the ``--terrain`` spec."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim_bridge.core import SimCore, default_params
from sim_bridge.errors import SimRequestError
from sim_bridge.terrain import parse_terrain_spec
from thor_wbc.robot import CONTACT_NAMES


def core_on(name: str, parameter: float, **terrain) -> SimCore:
    p = default_params()
    p["terrain"].update(name=name, parameter=parameter, **terrain)
    return SimCore(p)


def ground_z(core: SimCore, x: float, y: float) -> float:
    """Height of the highest ground geom (not the robot) under (x, y)."""
    m, d = core.physics.model, core.physics.data
    geomid = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(m, d, np.array([x, y, 5.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
    assert m.geom_bodyid[geomid[0]] == 0 or m.body(m.geom_bodyid[geomid[0]]).name.startswith("terrain_"), \
        "the ray hit the robot: pick a point beside it"
    return 5.0 - dist


def corner_positions(core: SimCore) -> np.ndarray:
    m, d = core.physics.model, core.physics.data
    return np.array([d.site_xpos[m.site(n).id] for n in CONTACT_NAMES])


def test_the_incline_tilts_the_ground_towards_its_direction_and_the_robot_starts_flat_on_it():
    core = core_on("incline", 5.0, direction=90.0, friction=0.4)
    s = math.tan(math.radians(5.0))
    assert ground_z(core, 1.0, 0.5) == pytest.approx(0.5 * s, abs=1e-6), "rises towards +y"
    assert ground_z(core, 1.0, -0.5) == pytest.approx(-0.5 * s, abs=1e-6)
    assert ground_z(core, 2.0, 0.0) == pytest.approx(0.0, abs=1e-6), "level along x"
    corners = corner_positions(core)
    assert np.allclose(corners[:, 2], corners[:, 1] * s, atol=2e-4), "every sole corner on the plane"
    for _ in range(4):
        core.step()
    d = core.physics.data
    assert d.ncon > 0 and np.allclose(d.contact.friction[: d.ncon, 0], 0.4)
    assert core.status()["terrain"] == "incline(5, direction 90, μ 0.4)"


def test_friction_applies_to_every_terrain_geom():
    core = core_on("slope", 5.0, friction=0.4)
    m = core.physics.model
    assert m.geom("terrain_ramp").friction[0] == pytest.approx(0.4)
    assert m.geom("floor").friction[0] == pytest.approx(0.4)
    with pytest.raises(SimRequestError, match="friction"):
        core.request_terrain("slope", 5.0, friction=5.0)


def test_the_balance_board_turns_about_its_pivot_under_the_feet():
    core = core_on("balance_board", 0.1)
    cfg = core.params["terrain"]["balance_board"]
    m, d = core.physics.model, core.physics.data
    hinge = m.joint("terrain_board_hinge")
    depth, y, phi = 0.1, 0.3, 0.05
    assert ground_z(core, 0.28, y) == pytest.approx(0.0, abs=1e-6), "the board's top is the start's ground"
    assert hinge.range[1] == pytest.approx(math.radians(float(cfg["tilt_limit"])))
    assert corner_positions(core)[:, 2] == pytest.approx(np.zeros(8), abs=2e-4)
    d.qpos[m.jnt_qposadr[hinge.id]] = phi                           # roll: the +y side rises
    mujoco.mj_forward(m, d)
    top = depth * math.cos(phi) - depth + math.tan(phi) * (y + depth * math.sin(phi))   # plane through the pivot's arc
    assert ground_z(core, 0.28, y) == pytest.approx(top, abs=1e-6)
    assert core.physics.q is not None and len(core.physics.q) == len(core.joint_names), "robot joints first"


def test_loose_pieces_shift_under_a_tangential_load_against_their_springs():
    k = 2e4
    core = core_on("loose", k)
    cfg = core.params["terrain"]["loose"]
    m, d = core.physics.model, core.physics.data
    piece = m.body("terrain_piece_3_2")
    slide = m.joint("terrain_piece_3_2_x")
    assert m.jnt_stiffness[slide.id] == pytest.approx(k)
    assert m.jnt_range[slide.id][1] == pytest.approx(float(cfg["max_shift"]))
    before = d.xpos[piece.id].copy()
    d.xfrc_applied[piece.id, :3] = [100.0, 0.0, 0.0]                 # 100 N along x: 5 mm at rest
    for _ in range(400):
        mujoco.mj_step(m, d)
    assert d.xpos[piece.id][0] - before[0] == pytest.approx(100.0 / k, rel=0.05)
    tops = [ground_z(core, x, 0.0) for x in np.arange(0.35, 2.3, 0.1)]
    assert 0.0 <= min(tops) and max(tops) <= float(cfg["height_jitter"]) + 1e-6


@pytest.mark.parametrize("name, parameter, terrain, reason", [
    ("incline", 30.0, {}, "outside"), ("balance_board", -0.1, {}, "outside"), ("loose", 1.0, {}, "outside"),
    ("flat", 0.0, {"friction": 0.01}, "friction"), ("incline", 5.0, {"direction": math.nan}, "finite"),
    ("compliant", 1e4, {"damping_ratio": -1.0}, "damping ratio"),
])
def test_invalid_terrain_settings_are_rejected(name, parameter, terrain, reason):
    core = SimCore(default_params())
    with pytest.raises(SimRequestError, match=reason):
        core.request_terrain(name, parameter, **terrain)


def test_terrain_specs_become_parameter_overrides():
    assert parse_terrain_spec("incline=5,direction=90,friction=0.4") == {
        "terrain.name": "incline", "terrain.parameter": "5.0", "terrain.direction": "90.0", "terrain.friction": "0.4"}
    assert parse_terrain_spec("debris=0.03,seed=2")["terrain.seed"] == "2"
    assert parse_terrain_spec("compliant=1e4,damping=0.3")["terrain.compliant.damping_ratio"] == "0.3"
    assert parse_terrain_spec("flat") == {"terrain.name": "flat", "terrain.parameter": "0.0"}
    for bad, why in (("lava", "unknown terrain"), ("slope=steep", "number"), ("slope=5,mu=0.4", "KEY=VALUE"),
                     ("debris=0.03,seed=1.5", "integer")):
        with pytest.raises(ValueError, match=why):
            parse_terrain_spec(bad)


@pytest.mark.slow
def test_the_robot_stands_30_s_on_the_balance_board_with_sea_drives():
    """The board (pivot 0.1 m below the soles) rolls onto a stop; the robot stands on it, upright."""
    from sim_bridge.closed_loop import ClosedLoop
    from sim_bridge.core import default_params as sim_params

    terrain = sim_params()["terrain"]
    terrain.update(name="balance_board", parameter=0.1)
    loop = ClosedLoop("sea", sim_overrides={"terrain": terrain})
    try:
        m, d = loop.sim.physics.model, loop.sim.physics.data
        hinge = m.jnt_qposadr[m.joint("terrain_board_hinge").id]
        roll = []
        for _ in range(30):
            st = loop.run(1.0)
            roll.append(abs(float(d.qpos[hinge])))
        assert not st.fell and loop.behavior.status.ok, loop.behavior.status.message
        assert loop.behavior.state == "double_support"
        assert max(roll) > math.radians(2.0), "the board did not move: the test is vacuous"
    finally:
        loop.close()
