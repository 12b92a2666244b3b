"""The simulator core (ROS-free): model, drives, sensors, requests, and the control-period step.

:class:`SimCore` is what ``sim_bridge.node`` wraps, and what tests and benchmarks drive
directly. Sim time is an integer number of nanoseconds, ``t_k = k * period``, monotonic
across resets (a reset starts a new sample ``t_{k+1}`` at the standing keyframe), so
stamps compare exactly in the lockstep protocol.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any

from numpy.typing import ArrayLike

from sim_bridge.actuation import CommandDecoder, DrivePath, IdealDrives, JointCommandData
from sim_bridge.disturbances import Push, PushLimits
from sim_bridge.errors import SimConfigError, SimRequestError
from sim_bridge.lockstep import CommandWatchdog, LockstepGate
from sim_bridge.model import ModelOptions, robot_mass, build_model, edit_scene, validate_hand_load
from sim_bridge.physics import SimPhysics
from sim_bridge.sensors import SensorConfig, SensorModel, SensorSample
from sim_bridge.terrain import PARAM_DOCS as TERRAIN_DOCS, TerrainRequest, validate_terrain
from thor_wbc.params import PARAMS_DIR, ParamDoc, field_docs, load_params, prefixed
from thor_wbc.robot import JOINT_NAMES, MODEL_PATH

DRIVE_MODES = ("ideal", "sea")

PARAM_DOCS: dict[str, ParamDoc] = {
    "control_rate_hz": ParamDoc("control rate: one sensor sample and one command per period, a whole number of "
                                "0.5 ms physics steps (500 Hz: 4)", "Hz", gt=0),
    "drive_mode": ParamDoc("ideal: ideal torque sources with Eq. (26) at the physics rate; sea: SEA drive models "
                           "(params/drives.yaml) at the physics rate", "enum: " + "|".join(DRIVE_MODES)),
    "sea_transport": ParamDoc("sea only: can = host → virtual CAN bus → drive endpoint; direct = setpoints "
                              "straight into the drive models", "enum: can|direct"),
    "can_feedback_timeout": ParamDoc("sea over CAN: a drive whose state feedback the host has not had for this "
                                     "long latches every drive in safe damping until /sim/reset", "s", ge=0),
    "seed": ParamDoc("seed of the sensor-noise generator (a run is reproducible bit for bit)", "-"),
    "fixed_base": ParamDoc("pelvis welded to the world (hanging robot; the free joint removed)", "bool"),
    "fixed_base_height": ParamDoc("pelvis height when fixed_base (1.3 m: feet ~0.3 m above the floor)", "m"),
    "safe_damping": ParamDoc("ideal drives: b of the safe mode τ = −b q̇ (the SEA drives use their own, "
                             "drives.safe_damping_Nmsprad)", "N m s/rad", ge=0),
    "command_timeout": ParamDoc("real time: the newest command's sensor stamp older than this puts the drives in "
                                "safe damping", "s", ge=0),
    "hand_load.left": ParamDoc("mass added at the left hand site at start (a request is built at the next "
                               "/sim/reset)", "kg", ge=0),
    "hand_load.right": ParamDoc("mass added at the right hand site", "kg", ge=0),
    "hand_load.max": ParamDoc("largest accepted hand load", "kg", ge=0),
    **field_docs(PushLimits, "push."),
    **field_docs(SensorConfig, "sensors."),
    **prefixed("terrain.", TERRAIN_DOCS),
}
"""Description, unit and range of every parameter :class:`SimCore` reads (``params/sim_bridge.yaml``)."""


def default_params() -> dict[str, Any]:
    """The ``sim_bridge`` section of ``params/sim_bridge.yaml``."""
    return load_params("sim_bridge")


def scene_editor(overrides: dict[str, str]):
    """A function that adds the terrain and hand loads of the sim parameters (``params/sim_bridge.yaml``
    with ``overrides``, dotted names as the runner's, e.g. ``{"terrain.name": "loose"}``) to a model
    spec: the video draws the scene the simulator ran. Moving terrain is drawn at rest.

    Raises:
        SimRequestError: an invalid terrain or hand load.
    """
    import yaml
    p = default_params()
    for key, text in overrides.items():
        section, _, name = key.partition(".")
        if section in ("terrain", "hand_load") and name:
            p[section][name] = yaml.safe_load(str(text))
    core_options = SimCore.model_options(p)
    mass = robot_mass(MODEL_PATH)
    return lambda spec: edit_scene(spec, core_options, mass)


def default_drive_params() -> dict[str, Any]:
    """The ``sim_bridge`` section of ``params/drives.yaml`` (keys ``drives`` and ``can``)."""
    return load_params("sim_bridge", PARAMS_DIR / "drives.yaml")


class SimCore:
    """Simulated robot: one :meth:`step` per control period.

    Args:
        params: the ``sim_bridge`` parameters (``params/sim_bridge.yaml``), possibly overridden.
        drive_params: the ``sim_bridge`` section of ``params/drives.yaml`` (drive models and
            CAN bus), needed for ``drive_mode: sea``.

    Raises:
        SimConfigError: inconsistent parameters.
        SimRequestError: an invalid terrain or hand load in the parameters.
    """

    def __init__(self, params: dict[str, Any], drive_params: dict[str, Any] | None = None) -> None:
        self.params = params
        self.drive_params = drive_params or {}
        rate = float(params["control_rate_hz"])
        if not rate > 0:
            raise SimConfigError(f"control_rate_hz must be > 0, got {rate}")
        self.period_ns = int(round(1e9 / rate))
        self.period = self.period_ns * 1e-9
        self.drive_mode = str(params["drive_mode"])
        if self.drive_mode not in DRIVE_MODES:
            raise SimConfigError(f"drive_mode must be one of {DRIVE_MODES}, got '{self.drive_mode}'")
        self.terrain_limits = params["terrain"]["limits"]
        self.hand_load_max = float(params["hand_load"]["max"])
        self.options = self.model_options(params)
        p = params["push"]
        self.push_limits = PushLimits(float(p["max_force"]), float(p["max_duration"]), float(p["max_offset"]))
        self.sensor_cfg = SensorConfig.from_params(params["sensors"])
        self.seed = int(params["seed"])
        self.joint_names = JOINT_NAMES
        self.n = len(JOINT_NAMES)
        self.decoder = CommandDecoder(JOINT_NAMES)
        self.gate = LockstepGate()
        self.watchdog = CommandWatchdog(int(round(float(params["command_timeout"]) * 1e9)))
        self._pending = self.options
        self.tick = 0
        self.sample = SensorSample.empty(self.n)
        self.physics: SimPhysics
        self.drives: DrivePath
        self._build()
        self._measure()

    # ------------------------------------------------------------------ construction
    @staticmethod
    def model_options(params: dict[str, Any]) -> ModelOptions:
        """The validated model description of the ``sim_bridge`` parameters (terrain, base, hand loads).

        Raises:
            SimRequestError: an invalid terrain or hand load.
        """
        t, hl = params["terrain"], params["hand_load"]
        loads = tuple((side, validate_hand_load(side, hl[side], float(hl["max"]))) for side in ("left", "right"))
        return ModelOptions(
            terrain=validate_terrain(str(t["name"]), t["parameter"], t["limits"], t["friction"], t["direction"]),
            fixed_base=bool(params["fixed_base"]), fixed_base_height=float(params["fixed_base_height"]),
            hand_loads=loads, terrain_cfg=t, terrain_seed=int(t["seed"]))

    def _make_drives(self) -> DrivePath:
        if self.drive_mode == "ideal":
            drives: DrivePath = IdealDrives(self.physics.tau_max, float(self.params["safe_damping"]))
        else:
            from sim_bridge.sea_path import CanSeaDrives, SeaDrives  # drive models only when used
            if "drives" not in self.drive_params or "can" not in self.drive_params:
                raise SimConfigError("drive_mode 'sea' needs the drive parameters (params/drives.yaml)")
            transport = str(self.params["sea_transport"])
            if transport == "can":
                drives = CanSeaDrives(self.drive_params, self.physics.dt, self.period,
                                      float(self.params["can_feedback_timeout"]))
            elif transport == "direct":
                drives = SeaDrives(self.drive_params["drives"], self.physics.dt)
            else:
                raise SimConfigError(f"sea_transport must be 'can' or 'direct', got '{transport}'")
        drives.reset(self.physics.q)
        return drives

    def _build(self) -> None:
        try:
            built = build_model(self._pending)
        except SimRequestError:
            self._pending = self.options  # keep the running model; drop the request
            raise
        self.options = self._pending
        self.physics = SimPhysics(built, self.period, self.push_limits)
        self.sensors = SensorModel(built.model, self.sensor_cfg, self.period, self.seed)
        if hasattr(self, "drives"):
            self.close()
        self.drives = self._make_drives()

    def _measure(self) -> SensorSample:
        ph = self.physics
        stamp = self.tick * self.period_ns
        self.sensors.read(ph.model, ph.data, ph.q, self.drives.measured_torque(), stamp, self.sample)
        self.gate.expect(stamp)
        return self.sample

    # ------------------------------------------------------------------ time
    @property
    def stamp_ns(self) -> int:
        """Sim time of the current sample [ns]."""
        return self.tick * self.period_ns

    @property
    def time(self) -> float:
        """Sim time of the current sample [s]."""
        return self.stamp_ns * 1e-9

    # ------------------------------------------------------------------ stepping
    def step(self, command: JointCommandData | None = None, enforce_timeout: bool = False) -> SensorSample:
        """Apply ``command`` (``None``: keep the previous one), advance one period, measure.

        Args:
            command: the new command, or ``None``.
            enforce_timeout: real-time mode: safe damping while the newest command's sensor stamp
                is older than ``command_timeout``.

        Returns:
            The new sample (the same preallocated object every call; copy it to keep it).
        """
        if command is not None:
            self.drives.set_command(command)
            self.watchdog.command_received(command.sensor_stamp_ns)
        if enforce_timeout:
            was_tripped = self.watchdog.tripped
            if not self.watchdog.check(self.stamp_ns) and (command is not None or not was_tripped):
                age = self.watchdog.age_ns(self.stamp_ns)
                why = "no command yet" if age is None else f"command {age * 1e-9:.3f} s old"
                self.drives.enter_safe_damping(f"timeout: {why}")
        self.physics.step_control_period(self.drives)
        self.tick += 1
        return self._measure()

    def decode(self, mode: int, joint_names, effort: ArrayLike, velocity: ArrayLike, position: ArrayLike,
               stiffness: ArrayLike, damping: ArrayLike, sensor_stamp_ns: int) -> JointCommandData:
        """Validate a command (see :meth:`CommandDecoder.decode`)."""
        return self.decoder.decode(mode, joint_names, effort, velocity, position, stiffness, damping,
                                   sensor_stamp_ns)

    # ------------------------------------------------------------------ requests
    def request_push(self, body: str, point: ArrayLike, force: ArrayLike, duration: float,
                     start_ns: int = 0) -> Push:
        """Queue a push starting with the next step, or with the first physics step at or after the sim
        time ``start_ns`` (0: now); raises ``SimRequestError`` if invalid or ``start_ns`` is past."""
        if start_ns and start_ns < self.stamp_ns:
            raise SimRequestError(f"push start t={start_ns * 1e-9:.4f} s is before the sim time t={self.time:.4f} s")
        delay = (start_ns - self.stamp_ns) * 1e-9 if start_ns else 0.0
        return self.physics.pushes.request(body, point, force, duration, delay)

    def request_terrain(self, name: str, parameter: float, friction: float = 0.0,
                        direction: float = 0.0, damping_ratio: float = 0.0) -> TerrainRequest:
        """Validate a terrain (see :func:`~sim_bridge.terrain.validate_terrain`); it is built at the
        next :meth:`reset`."""
        terrain = validate_terrain(name, parameter, self.terrain_limits, friction, direction, damping_ratio)
        self._pending = replace(self._pending, terrain=terrain)
        return terrain

    def request_hand_load(self, side: str, mass: float) -> None:
        """Validate a hand load [kg]; it is built at the next :meth:`reset`."""
        mass = validate_hand_load(side, mass, self.hand_load_max)
        loads = dict(self._pending.hand_loads)
        loads[side] = mass
        self._pending = replace(self._pending, hand_loads=tuple(sorted(loads.items())))

    def reset(self) -> SensorSample:
        """Back to the standing keyframe (rebuilding the model if terrain/loads changed).

        Drives, sensor noise stream and pushes restart; sim time continues (``t_{k+1}``).
        """
        if self._pending != self.options:
            self._build()
            self.tick += 1
            return self._measure()
        self.physics.reset()
        self.drives.reset(self.physics.q)
        self.sensors.reset()
        self.tick += 1
        return self._measure()

    def close(self) -> None:
        """Release the drive path's resources (the CAN path's virtual buses)."""
        close = getattr(self.drives, "close", None)
        if close is not None:
            close()

    def status(self) -> dict[str, Any]:
        """Drive-path status plus protocol counters (for ``/drives/diagnostics``)."""
        st = dict(self.drives.status())
        age = self.watchdog.age_ns(self.stamp_ns)
        st.update(stale_commands=self.gate.stale, future_commands=self.gate.future,
                  command_timeouts=self.watchdog.timeouts,
                  command_age=float("nan") if age is None else age * 1e-9,
                  terrain=self.options.terrain.label(),
                  sim_time=self.time)
        return st

