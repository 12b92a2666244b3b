"""Terrains of the simulation, applied to the model spec (``mujoco.MjSpec``) before compiling.

The robot always starts on a flat patch around the origin; the terrain feature lies ahead
of it (+x), so a standing test works on every terrain and a walking test meets the feature.

=============  ===========================  =================================================
name           ``parameter``                what changes
=============  ===========================  =================================================
flat           ignored                      nothing (MuJoCo plane ``floor``)
slope          angle [deg], + = uphill      a ramp starting at ``slope.start_x``, then a plateau
compliant      vertical stiffness [N/m]     floor contact softness (``solref`` time constant)
debris         max box height [m]           seeded random static boxes ahead of the robot
block          height [m]                   one box at ``block.center`` (a step up under a foothold)
low_friction   Coulomb friction mu [-]      floor friction
incline        angle [deg]                  the whole ground tilted, rising towards ``direction``;
                                            the robot starts on it, soles flat
balance_board  pivot depth [m]              a board under both feet on a hinge below its top
loose          piece stiffness [N/m]        sliding pieces ahead, sprung to their rest places
=============  ===========================  =================================================

Every terrain also takes ``friction`` (μ of the floor and of every terrain geom; 0: the model's)
and ``direction`` (the incline's uphill direction [deg], 0 = +x, 90 = +y; ignored by the others).
Moving terrain (board, loose pieces) and the tilted start are in :mod:`sim_bridge.terrain_bodies`.

Compliant ground: ``parameter`` is the stiffness of the whole robot on the ground,
``k = m_robot omega^2``; MuJoCo's contact spring (``solref = (timeconst, dampratio)``,
reference acceleration ``-b v - k r`` with ``k = 1/(d_max^2 timeconst^2 dampratio^2)``) gets
the time constant that makes ``omega`` its natural frequency. The floor geoms get a higher
``priority`` than the foot corner spheres so their friction/solref are the ones used.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from sim_bridge.errors import SimConfigError, SimRequestError
from sim_bridge.terrain_bodies import add_balance_board, add_loose_pieces, ground_box, uphill_rotation
from thor_wbc.params import ParamDoc

TERRAINS: tuple[str, ...] = ("flat", "slope", "compliant", "debris", "block", "low_friction", "incline",
                             "balance_board", "loose")
FLOOR_GEOM = "floor"

PARAM_DOCS: dict[str, ParamDoc] = {
    "name": ParamDoc("terrain built at start (/sim/set_terrain requests another, built at the next /sim/reset)",
                     "enum: " + "|".join(TERRAINS)),
    "parameter": ParamDoc("its parameter: slope or incline angle (+ = uphill) [deg], compliant ground stiffness "
                          "[N/m], debris or block height [m], floor friction μ [-], balance board pivot depth [m], "
                          "loose piece stiffness [N/m]; ignored for flat", "deg, N/m, m or -"),
    "friction": ParamDoc("Coulomb μ of the floor and every terrain geom, with any terrain (0: the model's, 1)", "-",
                         ge=0),
    "direction": ParamDoc("incline only: the direction the ground rises towards (0 = +x: uphill ahead, 180: "
                          "downhill, 90: rising to the robot's left)", "deg"),
    "seed": ParamDoc("seed of the debris layout and of the loose pieces' heights", "-"),
    "limits.slope": ParamDoc("[min, max] accepted slope angle (at start and by /sim/set_terrain)", "deg"),
    "limits.compliant": ParamDoc("[min, max] accepted ground stiffness k = m_robot ω²", "N/m", gt=0),
    "limits.debris": ParamDoc("[min, max] accepted largest debris box height", "m", ge=0),
    "limits.block": ParamDoc("[min, max] accepted block height", "m", ge=0),
    "limits.low_friction": ParamDoc("[min, max] accepted floor friction coefficient μ", "-", ge=0),
    "limits.incline": ParamDoc("[min, max] accepted incline angle", "deg"),
    "limits.balance_board": ParamDoc("[min, max] accepted depth of the board's pivot below its top", "m", ge=0),
    "limits.loose": ParamDoc("[min, max] accepted stiffness of a loose piece's spring", "N/m", gt=0),
    "limits.friction": ParamDoc("[min, max] accepted friction (besides 0: the model's)", "-", gt=0),
    "slope.start_x": ParamDoc("the ramp starts this far ahead of the origin (x)", "m"),
    "slope.length": ParamDoc("ramp length along the incline", "m", gt=0),
    "slope.thickness": ParamDoc("thickness of the ramp and plateau boxes", "m", gt=0),
    "slope.half_width": ParamDoc("half width (y) of the ramp and plateau", "m", gt=0),
    "slope.plateau_length": ParamDoc("flat part after an uphill ramp, or before a downhill one", "m", gt=0),
    "compliant.damping_ratio": ParamDoc("MuJoCo solref damping ratio of the soft ground", "-", gt=0),
    "debris.count": ParamDoc("number of debris boxes (heights uniform in 0.3-1 × the parameter, random yaw)",
                             "-", ge=0),
    "debris.region": ParamDoc("x_min, x_max, y_min, y_max of the box centres", "m"),
    "debris.half_size": ParamDoc("min, max half extent of a box in x and y", "m", ge=0),
    "block.center": ParamDoc("x, y of the block's centre (under the right sole's second landing of a straight "
                             "walk)", "m"),
    "block.half_size": ParamDoc("half extent of the block in x and y", "m", gt=0),
    "balance_board.axis": ParamDoc("hinge axis: x (the board rolls, one foot rises as the other sinks) or y "
                                   "(it pitches)", "enum: x|y"),
    "balance_board.tilt_limit": ParamDoc("the board turns at most this far either way (joint range)", "deg", gt=0),
    "balance_board.half_size": ParamDoc("half extent of the board in x and y", "m", gt=0),
    "balance_board.thickness": ParamDoc("board thickness", "m", gt=0),
    "balance_board.mass": ParamDoc("board mass", "kg", gt=0),
    "balance_board.damping": ParamDoc("viscous damping of the hinge", "N m s/rad", ge=0),
    "loose.region": ParamDoc("x_min, x_max, y_min, y_max covered by loose pieces", "m"),
    "loose.piece_size": ParamDoc("edge of a square piece (a sole covers about 2 x 1 of 0.1 m)", "m", gt=0),
    "loose.max_shift": ParamDoc("a piece slides at most this far from its rest place in x and y", "m", gt=0),
    "loose.damping": ParamDoc("viscous damping of a piece's slide", "N s/m", ge=0),
    "loose.piece_mass": ParamDoc("mass of a piece", "kg", gt=0),
    "loose.height_jitter": ParamDoc("rest heights of the pieces' tops, uniform in 0..this (seeded)", "m", ge=0),
}
"""The ``terrain`` parameters (relative names): :func:`validate_terrain` and :func:`apply_terrain` read them."""


@dataclass(frozen=True)
class TerrainRequest:
    """A validated terrain choice.

    Attributes:
        name: one of :data:`TERRAINS`.
        parameter: slope angle [deg], stiffness [N/m], debris or block height [m] or friction [-].
        friction: μ of all ground geoms (0: the model's).
        direction: incline's uphill direction [deg] (0 for every other terrain).
        damping_ratio: compliant ground's damping ratio (0: ``compliant.damping_ratio`` of the params).
    """

    name: str = "flat"
    parameter: float = 0.0
    friction: float = 0.0
    direction: float = 0.0
    damping_ratio: float = 0.0

    def label(self) -> str:
        """Short text for logs and status, e.g. ``incline(5, direction 90, μ 0.4)``."""
        extra = ([f"direction {self.direction:g}"] if self.name == "incline" else []) + (
            [f"μ {self.friction:g}"] if self.friction > 0.0 else []) + (
            [f"damping ratio {self.damping_ratio:g}"] if self.damping_ratio > 0.0 else [])
        return f"{self.name}({', '.join([f'{self.parameter:g}'] + extra)})"


def _number(value: Any, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SimRequestError(f"terrain {what} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise SimRequestError(f"terrain {what} must be finite, got {x}")
    return x


def validate_terrain(name: str, parameter: float, limits: dict[str, Any], friction: float = 0.0,
                     direction: float = 0.0, damping_ratio: float = 0.0) -> TerrainRequest:
    """Check a terrain request against ``limits`` (params ``terrain.limits``).

    Args:
        name: terrain name.
        parameter: its parameter (ignored for ``flat``).
        limits: ``{terrain: [min, max]}`` allowed parameter range, and ``friction``'s.
        friction: μ of all ground geoms, 0 for the model's.
        direction: the incline's uphill direction [deg] (ignored by the other terrains).
        damping_ratio: the compliant ground's damping ratio, 0 for the parameter file's (others: ignored).

    Raises:
        SimRequestError: unknown name, non-finite or out-of-range parameter, friction or direction.
    """
    if name not in TERRAINS:
        raise SimRequestError(f"unknown terrain '{name}' (choose from {', '.join(TERRAINS)})")
    value, mu = _number(parameter, "parameter"), _number(friction, "friction")
    psi, zeta = _number(direction, "direction"), _number(damping_ratio, "damping ratio")
    if zeta < 0.0 or zeta > 10.0:
        raise SimRequestError(f"terrain damping ratio {zeta:g} outside [0, 10] (0: the parameter file's)")
    if mu != 0.0:
        lo, hi = (float(x) for x in limits["friction"])
        if not lo <= mu <= hi:
            raise SimRequestError(f"terrain friction {mu:g} outside the allowed range [{lo:g}, {hi:g}] (0: the model's)")
    if name == "flat":
        return TerrainRequest("flat", 0.0, mu)
    lo, hi = (float(x) for x in limits[name])
    if not lo <= value <= hi:
        raise SimRequestError(f"{name} parameter {value:g} outside the allowed range [{lo:g}, {hi:g}]")
    return TerrainRequest(name, value, mu, (psi + 180.0) % 360.0 - 180.0 if name == "incline" else 0.0,
                          zeta if name == "compliant" else 0.0)


def _add_box(world: Any, floor: Any, name: str, center: np.ndarray, half: np.ndarray,
             pitch: float = 0.0) -> Any:
    geom = ground_box(world, floor, name, half, center)
    # rotation about +y by -pitch so that a positive pitch raises the +x end
    geom.quat = [math.cos(-pitch / 2.0), 0.0, math.sin(-pitch / 2.0), 0.0]
    return geom


def apply_terrain(spec: mujoco.MjSpec, request: TerrainRequest, cfg: dict[str, Any],
                  robot_mass: float, timestep: float, seed: int) -> np.ndarray | None:
    """Edit ``spec`` in place to build the requested terrain.

    Args:
        spec: model spec containing the plane geom ``floor``.
        request: validated terrain.
        cfg: params ``terrain`` section (slope / compliant / debris geometry settings).
        robot_mass: total robot mass [kg] (for the compliant ground conversion).
        timestep: physics time step [s] (MuJoCo needs ``timeconst >= 2 timestep``).
        seed: random seed of the debris layout and the loose pieces.

    Returns:
        The (4,) quaternion the robot's start pose is to be tilted by (incline), else ``None``.

    Raises:
        SimConfigError: the floor geom is missing.
        SimRequestError: the stiffness is too high for the time step.
    """
    floor = spec.geom(FLOOR_GEOM)
    if floor is None:
        raise SimConfigError(f"model has no geom '{FLOOR_GEOM}'")
    floor.priority = 1
    if request.friction > 0.0 or request.name == "low_friction":
        friction = list(floor.friction)
        friction[0] = request.friction if request.friction > 0.0 else request.parameter
        floor.friction = friction
    world = spec.worldbody
    if request.name == "incline":
        quat = uphill_rotation(request.parameter, request.direction)
        floor.quat = [float(v) for v in quat]
        return quat
    if request.name == "balance_board":
        add_balance_board(world, floor, request.parameter, cfg["balance_board"])
    elif request.name == "loose":
        add_loose_pieces(world, floor, request.parameter, cfg["loose"], seed)
    elif request.name == "slope":
        s = cfg["slope"]
        theta = math.radians(request.parameter)
        x0, length, thick = float(s["start_x"]), float(s["length"]), float(s["thickness"])
        half_w = float(s["half_width"])
        rise = length * math.sin(theta)
        # ramp: top face from (x0, 0) along (cos, sin) for `length`
        top_mid = np.array([x0 + 0.5 * length * math.cos(theta), 0.0, 0.5 * rise])
        normal = np.array([-math.sin(theta), 0.0, math.cos(theta)])
        _add_box(world, floor, "terrain_ramp", top_mid - 0.5 * thick * normal,
                 np.array([0.5 * length, half_w, 0.5 * thick]), theta)
        # plateau after the ramp (uphill) or the floor lowered to the ramp's foot (downhill)
        x1 = x0 + length * math.cos(theta)
        plateau = float(s["plateau_length"])
        # boxes reach `thick` below their lower edge, so none is flat even for a tiny angle
        if rise >= 0.0:
            _add_box(world, floor, "terrain_plateau", np.array([x1 + 0.5 * plateau, 0.0, 0.5 * (rise - thick)]),
                     np.array([0.5 * plateau, half_w, 0.5 * (rise + thick)]))
        else:
            floor.pos = [0.0, 0.0, rise]
            _add_box(world, floor, "terrain_platform", np.array([x0 - 0.5 * plateau, 0.0, 0.5 * (rise - thick)]),
                     np.array([0.5 * plateau, half_w, 0.5 * (thick - rise)]))
    elif request.name == "compliant":
        c = cfg["compliant"]
        dampratio = request.damping_ratio if request.damping_ratio > 0.0 else float(c["damping_ratio"])
        dmax = float(floor.solimp[1])
        omega = math.sqrt(request.parameter / robot_mass)
        timeconst = 1.0 / (dmax * dampratio * omega)
        if timeconst < 2.0 * timestep:
            raise SimRequestError(
                f"ground stiffness {request.parameter:g} N/m needs solref time constant {timeconst:.2e} s "
                f"< 2 x timestep ({2 * timestep:g} s): too stiff for this time step")
        floor.solref = [timeconst, dampratio]
    elif request.name == "debris":
        d = cfg["debris"]
        rng = np.random.default_rng(seed)
        x_lo, x_hi, y_lo, y_hi = (float(v) for v in d["region"])
        s_lo, s_hi = (float(v) for v in d["half_size"])
        for i in range(int(d["count"])):
            height = rng.uniform(0.3, 1.0) * request.parameter
            half = np.array([rng.uniform(s_lo, s_hi), rng.uniform(s_lo, s_hi), 0.5 * height])
            center = np.array([rng.uniform(x_lo, x_hi), rng.uniform(y_lo, y_hi), 0.5 * height])
            box = _add_box(world, floor, f"terrain_debris_{i}", center, half)
            yaw = rng.uniform(-math.pi, math.pi)
            box.quat = [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]
    elif request.name == "block":
        b = cfg["block"]
        cx, cy = (float(v) for v in b["center"])
        hx, hy = (float(v) for v in b["half_size"])
        _add_box(world, floor, "terrain_block", np.array([cx, cy, 0.5 * request.parameter]),
                 np.array([hx, hy, 0.5 * request.parameter]))
    return None


SPEC_KEYS = {"friction": "terrain.friction", "direction": "terrain.direction", "seed": "terrain.seed",
             "damping": "terrain.compliant.damping_ratio"}
"""Keys a terrain spec may set besides the name and its parameter, and the parameter each sets
(:func:`parse_terrain_spec`)."""


def parse_terrain_spec(text: str) -> dict[str, str]:
    """``NAME[=PARAMETER][,friction=MU][,direction=DEG][,seed=N][,damping=ZETA]`` → ``terrain.*``
    parameter overrides (``damping``: the compliant ground's damping ratio).

    E.g. ``incline=5,direction=90,friction=0.4``, ``compliant=1e4,damping=0.3`` or ``debris=0.03,seed=2`` (the ``--terrain``
    option of ``scripts/run_stack.py`` and ``scripts/demo.py``). Values are checked by the
    sim_bridge at start like any parameter.

    Raises:
        ValueError: unknown terrain or key, or a value that is not a number.
    """
    head, *rest = [part.strip() for part in text.split(",")]
    name, _, parameter = head.partition("=")
    if name not in TERRAINS:
        raise ValueError(f"--terrain: unknown terrain '{name}' (choose from {', '.join(TERRAINS)})")
    out = {"terrain.name": name, "terrain.parameter": parameter or "0.0"}
    for part in rest:
        key, sep, value = part.partition("=")
        if key not in SPEC_KEYS or not sep:
            raise ValueError(f"--terrain: expected KEY=VALUE with KEY one of {', '.join(SPEC_KEYS)}, got {part!r}")
        out[SPEC_KEYS[key]] = value
    for key, value in list(out.items())[1:]:       # ROS parameters: doubles, and an integer seed
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"--terrain: {key.rsplit('.', 1)[1]} must be a number, got {value!r}") from None
        if key == "terrain.seed" and number != int(number):
            raise ValueError(f"--terrain: seed must be an integer, got {value!r}")
        out[key] = str(int(number)) if key == "terrain.seed" else repr(number)
    return out
