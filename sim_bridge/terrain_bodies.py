"""Terrain that moves or tilts the start: the balance board, loose ground, the incline.

Each function edits a ``mujoco.MjSpec`` in place (:func:`sim_bridge.terrain.apply_terrain`
calls them). Moving terrain is added after the robot in the world body, so the robot's joints
keep the first qpos/qvel addresses; its geoms collide with the robot only (the floor's
``contype``/``conaffinity``), never with each other or the floor.
"""
from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np


def uphill_rotation(angle_deg: float, direction_deg: float) -> np.ndarray:
    """(4,) quaternion (w, x, y, z) tilting the ground so it rises by ``angle_deg`` towards the
    horizontal direction ``direction_deg`` (0: +x, 90: +y)."""
    psi = math.radians(direction_deg)
    axis = np.array([-math.sin(psi), math.cos(psi), 0.0])      # z x d: the hinge line of the tilt
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, axis, -math.radians(angle_deg))
    return quat


def tilt_start(stand_qpos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """The standing keyframe rotated about the world origin (the soles' ground point) by ``quat``,
    so the robot starts with its soles flat on the tilted ground; joints unchanged."""
    q = stand_qpos.copy()
    pos = np.zeros(3)
    mujoco.mju_rotVecQuat(pos, stand_qpos[:3], quat)
    q[:3] = pos
    mujoco.mju_mulQuat(q[3:7], quat, stand_qpos[3:7])
    return q


def _box_inertia(body: Any, mass: float, half: np.ndarray) -> None:
    """Explicit mass and box inertia (the robot file's compiler does not infer them from geoms)."""
    a, b, c = (2.0 * h for h in half)
    body.mass = mass
    body.inertia = [mass * (b * b + c * c) / 12.0, mass * (a * a + c * c) / 12.0, mass * (a * a + b * b) / 12.0]
    body.explicitinertial = True


def ground_box(body: Any, floor: Any, name: str, half: np.ndarray, pos: np.ndarray) -> Any:
    """A box geom of ``body`` (half extents ``half`` at ``pos``) with the floor's contact filtering,
    friction, softness and colour, and the floor's contact ``priority`` 1."""
    geom = body.add_geom()
    geom.name = name
    geom.type = mujoco.mjtGeom.mjGEOM_BOX
    geom.size = [float(h) for h in half]
    geom.pos = [float(p) for p in pos]
    geom.contype, geom.conaffinity = floor.contype, floor.conaffinity
    geom.rgba = floor.rgba
    geom.friction = list(floor.friction)
    geom.solref, geom.solimp = list(floor.solref), list(floor.solimp)
    geom.priority = 1
    return geom


def add_balance_board(world: Any, floor: Any, depth: float, cfg: dict[str, Any]) -> None:
    """A board under both feet (top face at z = 0) on a hinge ``depth`` below its top face.

    The hinge axis is ``cfg["axis"]`` (``x``: the board rolls and one foot rises as the other
    sinks; ``y``: it pitches), free within ±``tilt_limit`` deg apart from viscous ``damping``.
    The floor is lowered so the board's edges clear it within that range.
    """
    half = np.array([float(v) for v in cfg["half_size"]] + [0.5 * float(cfg["thickness"])])
    board = world.add_body()
    board.name = "terrain_board"
    board.pos = [0.0, 0.0, -depth]
    hinge = board.add_joint()
    hinge.name = "terrain_board_hinge"
    hinge.type = mujoco.mjtJoint.mjJNT_HINGE
    hinge.axis = [1.0, 0.0, 0.0] if str(cfg["axis"]) == "x" else [0.0, 1.0, 0.0]
    limit = math.radians(float(cfg["tilt_limit"]))
    hinge.range = [-limit, limit]
    hinge.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    hinge.damping = [float(cfg["damping"]), 0.0, 0.0]   # (linear, polynomial terms)
    geom = ground_box(board, floor, "terrain_board", half, np.array([0.0, 0.0, depth - half[2]]))
    _box_inertia(board, float(cfg["mass"]), half)
    board.ipos = [0.0, 0.0, depth - half[2]]
    geom.rgba = [0.55, 0.4, 0.25, 1.0]
    reach = float(np.hypot(half[0] if str(cfg["axis"]) == "y" else half[1], depth))
    floor.pos = [0.0, 0.0, -depth - reach * math.sin(limit) - 2.0 * half[2] - 0.01]


def add_loose_pieces(world: Any, floor: Any, stiffness: float, cfg: dict[str, Any], seed: int) -> None:
    """Loose ground: square pieces that slide horizontally under load, like gravel shifting.

    Each piece rests on two slide joints (x, y) with a spring of ``stiffness`` [N/m] and
    ``damping`` [N s/m] towards its rest place, free within ±``max_shift`` [m]; rest heights
    are seeded, uniform in 0..``height_jitter`` [m]. Pieces cover ``region`` (x_min, x_max,
    y_min, y_max) in a grid of ``piece_size`` [m]; the start patch stays solid floor.
    """
    rng = np.random.default_rng(seed)
    x_lo, x_hi, y_lo, y_hi = (float(v) for v in cfg["region"])
    size, shift = float(cfg["piece_size"]), float(cfg["max_shift"])
    thick = 0.02
    nx, ny = int(round((x_hi - x_lo) / size)), int(round((y_hi - y_lo) / size))
    for i in range(nx):
        for j in range(ny):
            piece = world.add_body()
            piece.name = f"terrain_piece_{i}_{j}"
            top = rng.uniform(0.0, float(cfg["height_jitter"]))
            piece.pos = [x_lo + (i + 0.5) * size, y_lo + (j + 0.5) * size, top - 0.5 * thick]
            for k, axis in enumerate(([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])):
                slide = piece.add_joint()
                slide.name = f"terrain_piece_{i}_{j}_{'xy'[k]}"
                slide.type = mujoco.mjtJoint.mjJNT_SLIDE
                slide.axis = axis
                slide.range = [-shift, shift]
                slide.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                slide.stiffness = [float(stiffness), 0.0, 0.0]
                slide.damping = [float(cfg["damping"]), 0.0, 0.0]
            half = np.array([0.5 * size - 0.002, 0.5 * size - 0.002, 0.5 * thick])
            geom = ground_box(piece, floor, f"terrain_piece_{i}_{j}", half, np.zeros(3))
            _box_inertia(piece, float(cfg["piece_mass"]), half)
            shade = 0.45 + 0.25 * rng.uniform()
            geom.rgba = [shade, shade * 0.95, shade * 0.85, 1.0]
