"""Build the simulated MuJoCo model from ``thor.xml``: terrain, fixed base, hand loads.

Everything that changes the model structure is done on a ``mujoco.MjSpec`` and compiled
once; :class:`ModelOptions` is the complete description, so equal options give identical
models (the lockstep determinism relies on it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from sim_bridge.errors import SimConfigError, SimRequestError
from sim_bridge.terrain import TerrainRequest, apply_terrain
from sim_bridge.terrain_bodies import tilt_start
from thor_wbc.robot import HAND_SITES, JOINT_NAMES, MODEL_PATH, PELVIS, STAND_KEYFRAME

ROOT_JOINT = "root"


@dataclass(frozen=True)
class ModelOptions:
    """What the compiled model contains.

    Attributes:
        terrain: the (validated) terrain.
        fixed_base: pelvis welded to the world (the free joint is removed: exact, no drift),
            for hanging-robot tests.
        fixed_base_height: pelvis height [m] when ``fixed_base`` (high enough to keep the feet
            off the ground).
        hand_loads: ``{"left": kg, "right": kg}`` point-like masses added at the hand sites.
        terrain_cfg: params ``terrain`` section (geometry of slope/debris/compliant ground).
        terrain_seed: seed of the debris layout.
    """

    terrain: TerrainRequest = TerrainRequest()
    fixed_base: bool = False
    fixed_base_height: float = 1.3
    hand_loads: tuple[tuple[str, float], ...] = (("left", 0.0), ("right", 0.0))
    terrain_cfg: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    terrain_seed: int = 0


def validate_hand_load(side: str, mass: float, max_mass: float) -> float:
    """Return ``mass`` [kg] if it is a valid load for hand ``side``.

    Raises:
        SimRequestError: unknown side, non-finite, negative or above ``max_mass``.
    """
    if side not in HAND_SITES:
        raise SimRequestError(f"unknown hand '{side}' (choose from {', '.join(HAND_SITES)})")
    mass = float(mass)
    if not math.isfinite(mass) or mass < 0.0 or mass > max_mass:
        raise SimRequestError(f"hand load {mass!r} kg must be finite and in [0, {max_mass:g}] kg")
    return mass


@dataclass
class BuiltModel:
    """A compiled model and the index maps the simulator needs.

    Attributes:
        model: compiled ``mujoco.MjModel``.
        stand_qpos: (nq,) initial configuration (keyframe ``stand``; joints only when fixed).
        qpos_adr, dof_adr: (n,) qpos / qvel addresses of the actuated joints (stack order).
        actuator_ids: (n,) actuator of each joint (stack order).
        free_base: the model has the pelvis free joint.
    """

    model: mujoco.MjModel
    stand_qpos: np.ndarray
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    free_base: bool


def robot_mass(path: Path = MODEL_PATH) -> float:
    """Total robot mass [kg] of the MJCF (the compliant ground conversion needs it)."""
    m = mujoco.MjModel.from_xml_path(str(path))
    return float(m.body_subtreemass[m.body(PELVIS).id])


def edit_scene(spec: mujoco.MjSpec, options: ModelOptions, robot_mass: float) -> np.ndarray | None:
    """Terrain and hand loads of ``options`` added to ``spec`` (the simulator's model and the video's);
    returns the quaternion the start pose is tilted by (incline), else ``None``."""
    tilt = apply_terrain(spec, options.terrain, options.terrain_cfg, robot_mass, spec.option.timestep,
                         options.terrain_seed)
    for side, mass in options.hand_loads:
        if mass > 0.0:
            site = spec.site(HAND_SITES[side])
            load = site.parent.add_body()
            load.name = f"{side}_hand_load"
            load.pos = list(site.pos)
            load.mass = mass
            load.inertia = [1e-6 * mass] * 3  # a point mass (tiny isotropic inertia)
            load.explicitinertial = True
    return tilt


def build_model(options: ModelOptions, path: Path = MODEL_PATH) -> BuiltModel:
    """Compile the model described by ``options``.

    Raises:
        SimConfigError: the file lacks the keyframe, joints or actuators the stack expects.
        SimRequestError: the terrain cannot be built with this time step.
    """
    spec = mujoco.MjSpec.from_file(str(path))
    key = spec.key(STAND_KEYFRAME)
    if key is None:
        raise SimConfigError(f"{path}: no keyframe '{STAND_KEYFRAME}'")
    stand = np.array(key.qpos, dtype=float)
    tilt = edit_scene(spec, options, robot_mass(path))
    if options.fixed_base:
        root = spec.joint(ROOT_JOINT)
        if root is None:
            raise SimConfigError(f"{path}: no free joint '{ROOT_JOINT}' to remove for the fixed base")
        spec.delete(root)
        spec.body(PELVIS).pos = [float(stand[0]), float(stand[1]), float(options.fixed_base_height)]
        stand = stand[7:]
        key.qpos = stand
    if tilt is not None and not options.fixed_base:
        stand = tilt_start(stand, tilt)
        key.qpos = stand
    model = spec.compile()
    if model.nq > len(stand):          # moving terrain's joints follow the robot's: at their rest places
        stand = np.concatenate([stand, model.qpos0[len(stand):]])
    try:
        qpos_adr = np.array([model.jnt_qposadr[model.joint(j).id] for j in JOINT_NAMES])
        dof_adr = np.array([model.jnt_dofadr[model.joint(j).id] for j in JOINT_NAMES])
        actuator_ids = np.array([model.actuator(j).id for j in JOINT_NAMES])
    except KeyError as exc:
        raise SimConfigError(f"{path}: missing joint or actuator {exc}") from None
    return BuiltModel(model, stand, qpos_adr, dof_adr, actuator_ids, not options.fixed_base)
