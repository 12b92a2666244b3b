"""SEA drive paths: the robot's drives (:class:`thor_wbc.drives.bank.DriveBank`) at the physics rate,
fed directly (:class:`SeaDrives`) or through the emulated CAN bus (:class:`CanSeaDrives`).

One drive period per physics step (2 kHz, Sec. 5.1): the bank gets the true joint state,
runs the impedance law of Eq. (27) / (26), the SEA force loops (Fig. 5) and the SEA plants
(Eq. 25), and returns the torque the actuators apply, which becomes MuJoCo's ``ctrl``.
The measured joint torque is the bank's load-cell / spring-deflection estimate.

The command modes map onto the bank's per-joint modes: impedance → ENABLED, damping →
DAMPING (``τ = −b_safe q̇``, gains in ``params/drives.yaml``), disabled → DISABLED. The
joint impedance gains are the drives' own (``drives.impedance``); the ``stiffness`` and
``damping`` fields of a command are not used on this path.
"""
from __future__ import annotations

import itertools
import weakref
from typing import Any

import can
import numpy as np
from numpy.typing import NDArray

from sim_bridge.actuation import MODE_DAMPING, MODE_DISABLED, MODE_IMPEDANCE, MODE_NAMES, JointCommandData
from sim_bridge.errors import SimConfigError
from thor_wbc.canbus.drive_endpoint import DriveEndpoint, FaultInjection
from thor_wbc.canbus.host import CanHost
from thor_wbc.canbus.sim_bus import open_sim_buses
from thor_wbc.canbus.layout import DriveLayout
from thor_wbc.canbus.protocol import Scaling
from thor_wbc.canbus.timing import worst_case_bits
from thor_wbc.drives.bank import DriveBank, DriveMode
from thor_wbc.robot import JOINT_NAMES

_INSTANCES = itertools.count()

BANK_MODE = {MODE_IMPEDANCE: DriveMode.ENABLED, MODE_DAMPING: DriveMode.DAMPING, MODE_DISABLED: DriveMode.DISABLED}


class SeaDrives:
    """The drive bank fed directly with the command (no bus in between).

    Args:
        drive_params: the ``drives`` dict of ``params/drives.yaml`` (section ``sim_bridge``).
        physics_dt: physics step [s]; must equal the drive period.

    Raises:
        SimConfigError: drive rate different from the physics rate.
    """

    def __init__(self, drive_params: dict[str, Any], physics_dt: float) -> None:
        self.bank = DriveBank(drive_params, JOINT_NAMES)
        if abs(self.bank.dt - physics_dt) > 1e-12:
            raise SimConfigError(f"drive period {self.bank.dt} s must equal the physics step {physics_dt} s "
                                 "(one drive step per physics step)")
        self.dt = physics_dt
        self.n = self.bank.n
        self._cmd = JointCommandData.zeros(self.n)
        self._safe_reason = "no command yet"
        self.bank.set_mode(slice(None), DriveMode.DAMPING)

    def reset(self, q: NDArray[np.float64]) -> None:
        self.bank.reset(q)
        self.enter_safe_damping("no command yet")

    def set_command(self, command: JointCommandData) -> None:
        self._cmd = command
        self.bank.set_mode(slice(None), BANK_MODE[command.mode])
        self._safe_reason = "" if command.mode == MODE_IMPEDANCE else f"commanded {MODE_NAMES[command.mode]}"

    def enter_safe_damping(self, reason: str) -> None:
        self._cmd = JointCommandData.zeros(self.n, MODE_DAMPING)
        self.bank.set_mode(slice(None), DriveMode.DAMPING)
        self._safe_reason = reason

    def torque(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float64]:
        c = self._cmd
        return self.bank.step(q, qd, c.effort, c.velocity, c.position, self.dt)

    def end_control_period(self) -> None:
        """Nothing to exchange without a bus."""

    def measured_torque(self) -> NDArray[np.float64]:
        return self.bank.tau_measured

    def mode_state(self) -> tuple[int, str]:
        safe = self._cmd.mode != MODE_IMPEDANCE
        return (1, f"safe damping: {self._safe_reason}") if safe else (0, "ok")

    def status(self) -> dict[str, object]:
        modes = self.bank.mode
        level, message = self.mode_state()
        return {"level": level, "message": message, "drive_model": "sea", "mode": MODE_NAMES[self._cmd.mode],
                "joints_enabled": int(np.count_nonzero(modes == DriveMode.ENABLED)),
                "joints_damping": int(np.count_nonzero(modes >= DriveMode.DAMPING))}


class _CountingBus:
    """A python-can bus wrapper that adds the worst-case bit length of every sent frame to a
    per-bus counter shared by the host and drive ends (the bus load of :meth:`CanSeaDrives.status`)."""

    def __init__(self, bus: can.BusABC, bits: NDArray[np.int64], index: int) -> None:
        self.bus, self.bits, self.index = bus, bits, index

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.bits[self.index] += _FRAME_BITS[msg.dlc]
        self.bus.send(msg, timeout)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        return self.bus.recv(timeout)



_FRAME_BITS = [worst_case_bits(n) for n in range(9)]


def _shutdown(buses: list[can.BusABC]) -> None:
    for bus in buses:
        bus.shutdown()


class CanSeaDrives:
    """The full drive path inside the simulator process (Sec. 5.1.1).

    ``JointCommand`` → :class:`~thor_wbc.canbus.host.CanHost` (setpoint frames once per
    control period, COMMAND frames on mode changes, heartbeats) → in-process CAN buses →
    :class:`~thor_wbc.canbus.drive_endpoint.DriveEndpoint` → :class:`DriveBank` at the physics
    rate → joint torques; the drives' FEEDBACK_TORQUE frames, read by the host after each
    control period, are the measured joint torques (NaN until the first one arrives). The buses
    are in-process :class:`~thor_wbc.canbus.sim_bus.SimBus` channels (python-can interface,
    no per-frame copy); the drives read them when a host frame can be waiting.

    Supervision on the host side: a drive whose state feedback is older than
    ``feedback_timeout`` or a FAULT frame from any drive latches every drive into safe damping
    (COMMAND damping) until :meth:`reset`, and is reported in :meth:`status`; when every drive
    lost so far is ``limp_on_loss`` (arms, neck), only those are put in damping (their joints
    limp) and the others run on: degraded, reported at level 1 with the drives' names.

    Args:
        drive_params: the ``sim_bridge`` section of ``params/drives.yaml`` (``drives``, ``can``).
        physics_dt: physics step [s] (= drive period). period: control period [s].
        feedback_timeout: host-side stale-feedback limit [s].
        faults: communication faults to inject (mutable during a run).
    """

    def __init__(self, drive_params: dict[str, Any], physics_dt: float, period: float,
                 feedback_timeout: float, faults: FaultInjection | None = None) -> None:
        self.params = drive_params
        self.can_params = drive_params["can"]
        self.dt, self.period = physics_dt, period
        self.substeps = int(round(period / physics_dt))
        self.feedback_timeout = float(feedback_timeout)
        self.faults = faults or FaultInjection()
        self.layout = DriveLayout(self.can_params["drives"], JOINT_NAMES)
        self.scaling = Scaling.from_params(self.can_params["scaling"])
        self.bitrate = float(self.can_params["bitrate_bps"])
        self.heartbeat_steps = max(1, int(round(1.0 / (float(self.can_params["heartbeat_hz"]) * physics_dt))))
        self.n = len(JOINT_NAMES)
        self.bits = np.zeros(self.layout.n_buses, dtype=np.int64)
        self._finalizer: weakref.finalize | None = None
        self._instance = next(_INSTANCES)
        self._open()

    # ------------------------------------------------------------------ set-up
    def _open(self) -> None:
        self.close()
        prefix = f"thor_sim_{self._instance}_{next(_INSTANCES)}_"
        raw_host = open_sim_buses(self.layout.n_buses, prefix)
        raw_drive = open_sim_buses(self.layout.n_buses, prefix)
        self.bits[:] = 0
        self._finalizer = weakref.finalize(self, _shutdown, raw_host + raw_drive)
        host_buses = [_CountingBus(b, self.bits, k) for k, b in enumerate(raw_host)]
        drive_buses = [_CountingBus(b, self.bits, k) for k, b in enumerate(raw_drive)]
        self.bank = DriveBank(self.params["drives"], JOINT_NAMES)
        if abs(self.bank.dt - self.dt) > 1e-12:
            raise SimConfigError(f"drive period {self.bank.dt} s must equal the physics step {self.dt} s")
        self._now = 0.0
        self.host = CanHost(host_buses, self.layout, self.scaling, clock=lambda: self._now)
        self.endpoint = DriveEndpoint(drive_buses, self.layout, self.bank, self.can_params, self.faults)
        self._step = 0
        self._commanded = False
        self._cmd = JointCommandData.zeros(self.n)
        self._drive_mode = -1
        self._latched = ""
        self._limp: dict[str, str] = {}      # degraded: drive name → why it was lost
        self._safe_reason = "no command yet"
        self._faults_seen = 0
        self._bits_mark, self._time_mark, self._load = self.bits.copy(), 0.0, np.zeros(self.layout.n_buses)
        self._want_mode(DriveMode.DAMPING)

    def close(self) -> None:
        """Shut the virtual buses down (also done when the object is garbage-collected)."""
        if self._finalizer is not None:
            self._finalizer()

    def reset(self, q: NDArray[np.float64]) -> None:
        """New buses, drives and host (clears latched faults); drives at rest at ``q``."""
        self._open()
        self.bank.reset(q)

    # ------------------------------------------------------------------ commands
    def _want_mode(self, mode: DriveMode) -> None:
        if mode != self._drive_mode:
            limp = {self.layout.by_name[name].node for name in self._limp}
            self.host.send_command(int(mode), None if not limp or mode != DriveMode.ENABLED else
                                   [d.node for d in self.layout.drives if d.node not in limp])
            self._drive_mode = mode
            self._commanded = True

    def set_command(self, command: JointCommandData) -> None:
        if self._latched:
            return
        self._cmd = command
        self._want_mode(BANK_MODE[command.mode])
        self._safe_reason = "" if command.mode == MODE_IMPEDANCE else f"commanded {MODE_NAMES[command.mode]}"

    def enter_safe_damping(self, reason: str) -> None:
        self._cmd = JointCommandData.zeros(self.n, MODE_DAMPING)
        self._want_mode(DriveMode.DAMPING)
        self._safe_reason = self._latched or reason

    # ------------------------------------------------------------------ stepping
    def torque(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float64]:
        self._now = self._step * self.dt
        period_start = self._step % self.substeps == 0
        if period_start:
            c = self._cmd
            self.host.send_setpoints(c.effort, c.velocity, c.position if np.any(c.stiffness) else None)
        heartbeat = self._step % self.heartbeat_steps == 0
        if heartbeat:
            self.host.send_heartbeat()
        # host frames are only sent here and between control periods (commands): the drives
        # read the bus at the start of each period, and run their force loops every step
        tau = self.endpoint.step(q, qd, self._now, self.dt, poll=period_start or heartbeat or self._commanded)
        self._commanded = False
        self._step += 1
        return tau

    def end_control_period(self) -> None:
        """Read the feedback; latch safe damping on drive faults or silent drives."""
        self._now = self._step * self.dt
        self.host.poll()
        if self._now - self._time_mark >= 0.1:
            self._load = (self.bits - self._bits_mark) / (self.bitrate * (self._now - self._time_mark))
            self._bits_mark[:] = self.bits
            self._time_mark = self._now
        if self._latched or self._drive_mode != DriveMode.ENABLED:
            return
        stale = [name for name in self.host.stale_drives(self.feedback_timeout) if name not in self._limp]
        new_faults = self.host.faults[self._faults_seen:]
        lost = {name: "no feedback" for name in stale}
        lost.update({self.layout.by_node[n].name: f"fault {code.name}" for _, n, code, _ in new_faults
                     if self.layout.by_node[n].name not in self._limp})
        if lost and all(self.layout.by_name[name].limp_on_loss for name in lost):
            self._limp.update(lost)
            self.host.send_command(int(DriveMode.DAMPING), [self.layout.by_name[name].node for name in lost])
            self._faults_seen = len(self.host.faults)
            return
        if stale or new_faults:
            why = []
            if stale:
                why.append(f"no feedback from {', '.join(stale)}")
            if new_faults:
                why.append("fault frames " + ", ".join(f"{self.layout.by_node[n].name}:{code.name}"
                                                       for _, n, code, _ in new_faults[:4]))
            self._latched = "; ".join(why) + " (latched until reset)"
            self.enter_safe_damping(self._latched)
        self._faults_seen = len(self.host.faults)

    def measured_torque(self) -> NDArray[np.float64]:
        return self.host.tau

    def mode_state(self) -> tuple[int, str]:
        safe = self._cmd.mode != MODE_IMPEDANCE or bool(self._latched)
        if safe:
            return (2 if self._latched else 1), f"safe damping: {self._safe_reason}"
        if self._limp:
            lost = ", ".join(f"{name} ({why})" for name, why in sorted(self._limp.items()))
            return 1, f"degraded: {lost} limp in damping, the other drives run (until reset)"
        return 0, "ok"

    def status(self) -> dict[str, object]:
        e = self.endpoint
        level, message = self.mode_state()
        st: dict[str, object] = {
            "level": level, "message": message, "drive_model": "sea+can", "mode": MODE_NAMES[self._cmd.mode],
            "joints_enabled": int(np.count_nonzero(self.bank.mode == DriveMode.ENABLED)),
            "joints_fault": int(np.count_nonzero(self.bank.mode == DriveMode.FAULT)),
            "fault_frames": len(self.host.faults), "rx_lost": e.rx_lost, "tx_lost": e.tx_lost,
            "feedback_saturated": e.saturated, "setpoints_saturated": self.host.setpoints_saturated,
            "decode_errors": e.decode_errors + self.host.decode_errors,
            "stale_drives": ",".join(self.host.stale_drives(self.feedback_timeout)) or "none",
            "bus_load_max": float(self._load.max()),
        }
        for k, load in enumerate(self._load):
            st[f"bus{k}_load"] = float(load)
        return st
