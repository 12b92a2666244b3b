"""Joint commands and the "ideal torque" drive path of the simulator.

A :class:`JointCommandData` is the ROS-free content of ``thor_msgs/JointCommand``
(Sec. 5.1.1: torque and velocity setpoints per joint). A drive path turns it into the
MuJoCo joint torques once per physics step (2 kHz) and reports what it measured.

:class:`IdealDrives` is the joint impedance law of Eq. (26) applied without actuator
dynamics, ``tau = sat(tau* + k_q (q* - q) + b_q (qd* - qd))``, with the true joint state at
every physics step; in safe damping ``tau = -b_safe qd``; disabled ``tau = 0``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from sim_bridge.errors import SimRequestError
from thor_wbc.finite import is_finite, why_not_finite

MODE_IMPEDANCE, MODE_DAMPING, MODE_DISABLED = 0, 1, 2
"""Same values as ``thor_msgs/JointCommand.MODE_*``."""
MODE_NAMES = {MODE_IMPEDANCE: "impedance", MODE_DAMPING: "damping", MODE_DISABLED: "disabled"}


@dataclass
class JointCommandData:
    """A validated joint command in stack joint order (arrays of length n).

    Attributes:
        mode: MODE_IMPEDANCE, MODE_DAMPING or MODE_DISABLED.
        effort: tau* [Nm]; velocity: qd* [rad/s]; position: q* [rad];
        stiffness: k_q [Nm/rad]; damping: b_q [Nm s/rad].
        sensor_stamp_ns: stamp of the sensor sample it answers [ns].
    """

    mode: int
    effort: NDArray[np.float64]
    velocity: NDArray[np.float64]
    position: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    damping: NDArray[np.float64]
    sensor_stamp_ns: int = 0

    @classmethod
    def zeros(cls, n: int, mode: int = MODE_DAMPING) -> "JointCommandData":
        return cls(mode, *(np.zeros(n) for _ in range(5)))


class CommandError(SimRequestError):
    """A joint command is malformed: unknown joints, wrong lengths, NaN, bad mode."""


def _field(name: str, values, n: int, required: bool) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=np.float64)
    if arr.size == 0 and not required:
        return np.zeros(n)
    if arr.shape != (n,):
        raise CommandError(f"command field '{name}' has {arr.size} entries, expected {n}")
    if not is_finite(arr):   # the drives' own check: what passes here, they accept
        raise CommandError(f"command field '{name}': {why_not_finite(name, arr)}")
    return arr


@dataclass
class CommandDecoder:
    """Map commands keyed by joint names onto the stack order (cached per name tuple).

    Attributes:
        joint_names: the stack's joint order.
    """

    joint_names: tuple[str, ...]
    _perm_cache: dict[tuple[str, ...], NDArray[np.intp]] = field(default_factory=dict)

    def decode(self, mode: int, joint_names, effort, velocity, position, stiffness, damping,
               sensor_stamp_ns: int) -> JointCommandData:
        """Validate a command and return it in stack order.

        ``velocity``, ``position``, ``stiffness``, ``damping`` may be empty (= zeros);
        ``effort`` must be complete in impedance mode.

        Raises:
            CommandError: bad mode, joint names not exactly the stack's joints, wrong lengths, NaN,
                negative gains.
        """
        if mode not in MODE_NAMES:
            raise CommandError(f"unknown command mode {mode} (0 impedance, 1 damping, 2 disabled)")
        names = tuple(joint_names)
        perm = self._perm_cache.get(names)
        if perm is None:
            if sorted(names) != sorted(self.joint_names):
                missing = sorted(set(self.joint_names) - set(names))
                extra = sorted(set(names) - set(self.joint_names))
                raise CommandError(f"command joints differ from the robot's: missing {missing}, unknown {extra}")
            index = {j: i for i, j in enumerate(names)}
            perm = np.array([index[j] for j in self.joint_names])
            self._perm_cache[names] = perm
        n = len(self.joint_names)
        arrays = [_field(k, v, n, k == "effort" and mode == MODE_IMPEDANCE)[perm]
                  for k, v in (("effort", effort), ("velocity", velocity), ("position", position),
                               ("stiffness", stiffness), ("damping", damping))]
        if np.any(arrays[3] < 0.0) or np.any(arrays[4] < 0.0):
            raise CommandError("stiffness and damping must be >= 0")
        return JointCommandData(mode, *arrays, sensor_stamp_ns=int(sensor_stamp_ns))


class DrivePath(Protocol):
    """What the simulator needs from a drive path (ideal or CAN + SEA)."""

    def set_command(self, command: JointCommandData) -> None: ...

    def enter_safe_damping(self, reason: str) -> None: ...

    def torque(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float64]:
        """Joint torques [Nm] to apply over the next physics step (called at the physics rate)."""

    def end_control_period(self) -> None:
        """Called once after the physics steps of a control period (feedback exchange)."""

    def measured_torque(self) -> NDArray[np.float64]:
        """(n,) joint torques the drives report (load cells / applied torque) [Nm]."""

    def status(self) -> dict[str, object]:
        """Diagnostic key/values; key ``level`` (0 ok, 1 warn, 2 error) and ``message``."""

    def mode_state(self) -> tuple[int, str]:
        """(level, message) of :meth:`status`, cheap enough to check every control period."""

    def reset(self, q: NDArray[np.float64]) -> None:
        """Restart at rest at joint angles ``q`` (n,) [rad], in safe damping until a command."""


class IdealDrives:
    """Ideal torque sources with the impedance law of Eq. (26) evaluated at the physics rate.

    Args:
        tau_max: (n,) symmetric torque limits [Nm].
        safe_damping: (n,) or scalar b_safe of the safe mode [Nm s/rad].
    """

    def __init__(self, tau_max: NDArray[np.float64], safe_damping: float | NDArray[np.float64]) -> None:
        self.n = len(tau_max)
        self.tau_max = np.asarray(tau_max, dtype=float)
        self.safe_damping = np.broadcast_to(np.asarray(safe_damping, dtype=float), (self.n,)).copy()
        if np.any(self.safe_damping < 0) or not np.all(np.isfinite(self.safe_damping)):
            raise ValueError("safe_damping must be finite and >= 0")
        self._cmd = JointCommandData.zeros(self.n)
        self._tau = np.zeros(self.n)
        self._tmp = np.zeros(self.n)
        self._safe_reason = "no command yet"
        self.saturated = 0

    def reset(self, q: NDArray[np.float64]) -> None:
        self._cmd = JointCommandData.zeros(self.n)
        self._tau[:] = 0.0
        self._safe_reason = "no command yet"

    def set_command(self, command: JointCommandData) -> None:
        self._cmd = command
        self._safe_reason = "" if command.mode == MODE_IMPEDANCE else f"commanded {MODE_NAMES[command.mode]}"

    def enter_safe_damping(self, reason: str) -> None:
        self._cmd = JointCommandData.zeros(self.n, MODE_DAMPING)
        self._safe_reason = reason

    def torque(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float64]:
        c, tau, tmp = self._cmd, self._tau, self._tmp
        if c.mode == MODE_IMPEDANCE:
            np.subtract(c.velocity, qd, out=tau)
            tau *= c.damping
            np.subtract(c.position, q, out=tmp)
            tmp *= c.stiffness
            tau += tmp
            tau += c.effort
        elif c.mode == MODE_DAMPING:
            np.multiply(self.safe_damping, qd, out=tau)
            np.negative(tau, out=tau)
        else:
            tau[:] = 0.0
        np.clip(tau, -self.tau_max, self.tau_max, out=tau)
        return tau

    def end_control_period(self) -> None:
        self.saturated = int(np.count_nonzero(np.abs(self._tau) >= self.tau_max))

    def measured_torque(self) -> NDArray[np.float64]:
        return self._tau

    def mode_state(self) -> tuple[int, str]:
        safe = self._cmd.mode != MODE_IMPEDANCE
        return (1, f"safe damping: {self._safe_reason}") if safe else (0, "ok")

    def status(self) -> dict[str, object]:
        level, message = self.mode_state()
        return {"level": level, "message": message, "drive_model": "ideal", "mode": MODE_NAMES[self._cmd.mode],
                "saturated_joints": self.saturated}

