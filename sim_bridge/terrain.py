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
=============  ===========================  =================================================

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
from thor_wbc.params import ParamDoc

TERRAINS: tuple[str, ...] = ("flat", "slope", "compliant", "debris", "block", "low_friction")
FLOOR_GEOM = "floor"

PARAM_DOCS: dict[str, ParamDoc] = {
    "name": ParamDoc("terrain built at start (/sim/set_terrain requests another, built at the next /sim/reset)",
                     "enum: " + "|".join(TERRAINS)),
    "parameter": ParamDoc("its parameter: slope angle (+ = uphill) [deg], compliant ground stiffness [N/m], "
                          "debris or block height [m], floor friction μ [-]; ignored for flat", "deg, N/m, m or -"),
    "seed": ParamDoc("seed of the debris layout", "-"),
    "limits.slope": ParamDoc("[min, max] accepted slope angle (at start and by /sim/set_terrain)", "deg"),
    "limits.compliant": ParamDoc("[min, max] accepted ground stiffness k = m_robot ω²", "N/m", gt=0),
    "limits.debris": ParamDoc("[min, max] accepted largest debris box height", "m", ge=0),
    "limits.block": ParamDoc("[min, max] accepted block height", "m", ge=0),
    "limits.low_friction": ParamDoc("[min, max] accepted floor friction coefficient μ", "-", ge=0),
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
}
"""The ``terrain`` parameters (relative names): :func:`validate_terrain` and :func:`apply_terrain` read them."""


@dataclass(frozen=True)
class TerrainRequest:
    """A validated terrain choice.

    Attributes:
        name: one of :data:`TERRAINS`.
        parameter: slope angle [deg], stiffness [N/m], debris or block height [m] or friction [-].
    """

    name: str = "flat"
    parameter: float = 0.0


def validate_terrain(name: str, parameter: float, limits: dict[str, Any]) -> TerrainRequest:
    """Check a terrain request against ``limits`` (params ``terrain.limits``).

    Args:
        name: terrain name.
        parameter: its parameter (ignored for ``flat``).
        limits: ``{terrain: [min, max]}`` allowed parameter range.

    Raises:
        SimRequestError: unknown name, non-finite or out-of-range parameter.
    """
    if name not in TERRAINS:
        raise SimRequestError(f"unknown terrain '{name}' (choose from {', '.join(TERRAINS)})")
    try:
        value = float(parameter)
    except (TypeError, ValueError):
        raise SimRequestError(f"terrain parameter must be a number, got {parameter!r}") from None
    if not math.isfinite(value):
        raise SimRequestError(f"terrain parameter must be finite, got {value}")
    if name == "flat":
        return TerrainRequest("flat", 0.0)
    lo, hi = (float(x) for x in limits[name])
    if not lo <= value <= hi:
        raise SimRequestError(f"{name} parameter {value:g} outside the allowed range [{lo:g}, {hi:g}]")
    return TerrainRequest(name, value)


def _style_floor(geom: Any, floor: Any) -> None:
    """Give a new terrain geom the contact filtering and material of the floor plane."""
    geom.contype = floor.contype
    geom.conaffinity = floor.conaffinity
    geom.rgba = floor.rgba
    geom.priority = 1


def _add_box(world: Any, floor: Any, name: str, center: np.ndarray, half: np.ndarray,
             pitch: float = 0.0) -> Any:
    geom = world.add_geom()
    geom.name = name
    geom.type = mujoco.mjtGeom.mjGEOM_BOX
    geom.size = [float(h) for h in half]
    geom.pos = [float(c) for c in center]
    # rotation about +y by -pitch so that a positive pitch raises the +x end
    geom.quat = [math.cos(-pitch / 2.0), 0.0, math.sin(-pitch / 2.0), 0.0]
    _style_floor(geom, floor)
    return geom


def apply_terrain(spec: mujoco.MjSpec, request: TerrainRequest, cfg: dict[str, Any],
                  robot_mass: float, timestep: float, seed: int) -> None:
    """Edit ``spec`` in place to build the requested terrain.

    Args:
        spec: model spec containing the plane geom ``floor``.
        request: validated terrain.
        cfg: params ``terrain`` section (slope / compliant / debris geometry settings).
        robot_mass: total robot mass [kg] (for the compliant ground conversion).
        timestep: physics time step [s] (MuJoCo needs ``timeconst >= 2 timestep``).
        seed: random seed of the debris layout.

    Raises:
        SimConfigError: the floor geom is missing.
        SimRequestError: the stiffness is too high for the time step.
    """
    floor = spec.geom(FLOOR_GEOM)
    if floor is None:
        raise SimConfigError(f"model has no geom '{FLOOR_GEOM}'")
    floor.priority = 1
    world = spec.worldbody
    if request.name == "slope":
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
        dampratio, dmax = float(c["damping_ratio"]), float(floor.solimp[1])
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
    elif request.name == "low_friction":
        friction = list(floor.friction)
        friction[0] = request.parameter
        floor.friction = friction
