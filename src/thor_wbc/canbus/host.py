"""Host side of the drive network: whole-body joint arrays ↔ frames on python-can buses.

Works with any :class:`can.BusABC` (SocketCAN, PCAN, ... or ``interface="virtual"`` in
tests and simulation). One bus object per physical bus, indexed as in the drive table.
"""
from __future__ import annotations

import struct
import time
from typing import Any, Callable, Sequence

import can
import numpy as np
from numpy.typing import NDArray

from thor_wbc.canbus import protocol as p
from thor_wbc.canbus.layout import DriveLayout


class CanHost:
    """Sends setpoints/commands/heartbeats and collects feedback for all drives.

    Args:
        buses: one python-can bus per bus index of ``layout``.
        layout: drive table. scaling: fixed-point resolutions.
        clock: time source (s) used to stamp feedback; defaults to ``time.monotonic``.

    Attributes:
        q, qd, tau: latest joint position (rad), velocity (rad/s), measured torque (Nm),
            NaN until the first feedback of that joint.
        modes: latest reported mode per joint (-1 = unknown).
        feedback_time: time of the latest state feedback per drive node.
        faults: list of ``(time, node, FaultCode, axis_mask)`` received.
        decode_errors: count of malformed frames received.
    """

    def __init__(self, buses: Sequence[can.BusABC], layout: DriveLayout, scaling: p.Scaling,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if len(buses) != layout.n_buses:
            raise ValueError(f"layout uses {layout.n_buses} buses, got {len(buses)}")
        self.buses, self.layout, self.scaling, self.clock = list(buses), layout, scaling, clock
        n = len(layout.joint_names)
        self.q = np.full(n, np.nan)
        self.qd = np.full(n, np.nan)
        self.tau = np.full(n, np.nan)
        self.modes = np.full(n, -1, dtype=int)
        self.feedback_time: dict[int, float] = {}
        self.faults: list[tuple[float, int, p.FaultCode, int]] = []
        self.decode_errors = 0
        self.setpoints_saturated = 0     # torque/velocity setpoints beyond the fields' full scale, sent at it
        self._hb_counter = 0
        # feedback frames of known drives by arbitration id, for the fast path of poll()
        self._feedback_ids: dict[int, tuple[p.MessageKind, Any]] = {}
        for d in layout.drives:
            for kind in (p.MessageKind.FEEDBACK_STATE, p.MessageKind.FEEDBACK_TORQUE):
                self._feedback_ids[p.arbitration_id(kind, d.node)] = (kind, d)

    def _check(self, name: str, x: NDArray) -> NDArray:
        x = np.asarray(x, dtype=float)
        if x.shape != (len(self.layout.joint_names),):
            raise p.CanEncodeError(f"{name}: expected {len(self.layout.joint_names)} joints, got {x.shape}")
        if not np.all(np.isfinite(x)):
            bad = [self.layout.joint_names[k] for k in np.flatnonzero(~np.isfinite(x))]
            raise p.CanEncodeError(f"{name}: non-finite values for {bad}; nothing sent")
        return x

    def send_setpoints(self, tau: NDArray, qd: NDArray, q: NDArray | None = None) -> int:
        """Send one SETPOINT (and SETPOINT_POSITION if ``q`` is given) to every drive.

        All inputs are validated before the first frame leaves, so a bad vector never
        produces a partial command. A torque or velocity beyond its 16-bit field's full scale is
        sent at full scale and counted (:attr:`setpoints_saturated`), as a drive limits its
        command: a controller's wild setpoint must not stop the bus. Returns the number of frames sent.
        """
        tau, qd = self._check("tau", tau), self._check("qd", qd)
        q = None if q is None else self._check("q", q)
        sc = self.scaling
        t = p.quantise_array(self._saturate(tau, sc.torque), sc.torque, 16, "torque")
        v = p.quantise_array(self._saturate(qd, sc.velocity), sc.velocity, 16, "velocity")
        x = None if q is None else p.quantise_array(q, sc.position_setpoint, 32, "position setpoint")
        msgs = []
        for d in self.layout.drives:
            j = d.joints
            msgs.append((d.bus, p.frame(p.MessageKind.SETPOINT, d.node,
                                        p.pack_axes("h", [y for k in j for y in (t[k], v[k])]))))
            if x is not None:
                msgs.append((d.bus, p.frame(p.MessageKind.SETPOINT_POSITION, d.node,
                                            p.pack_axes("i", [x[k] for k in j]))))
        for bus, m in msgs:
            self.buses[bus].send(m)
        return len(msgs)

    def _saturate(self, x: NDArray, lsb: float) -> NDArray:
        x, over = p.saturate16(x, lsb)
        self.setpoints_saturated += over
        return x

    def send_command(self, mode: int, nodes: Sequence[int] | None = None) -> None:
        """Request ``mode`` (0 disabled, 1 enabled, 2 damping) on all axes of some drives."""
        for d in self.layout.drives:
            if nodes is None or d.node in nodes:
                self.buses[d.bus].send(p.encode_command(d.node, [mode] * d.n_axes))

    def send_estop(self, reason: int = 0) -> None:
        """Broadcast E-stop on every bus."""
        for bus in self.buses:
            bus.send(p.encode_estop(reason))

    def send_heartbeat(self, state: int = 0) -> None:
        """Broadcast the host heartbeat on every bus."""
        for bus in self.buses:
            bus.send(p.encode_host_heartbeat(self._hb_counter, state))
        self._hb_counter = (self._hb_counter + 1) & 0xFF

    def poll(self) -> int:
        """Read every frame waiting on every bus into the feedback arrays; returns count."""
        count = 0
        for bus in self.buses:
            while (msg := bus.recv(timeout=0.0)) is not None:
                count += 1
                if self._fast_feedback(msg):
                    continue
                try:
                    self._handle(msg)
                except p.CanDecodeError:
                    self.decode_errors += 1
        return count

    def _fast_feedback(self, msg: can.Message) -> bool:
        """Apply a well-formed FEEDBACK_STATE/FEEDBACK_TORQUE frame of a known drive; ``False``
        leaves anything else to :meth:`_handle` (and its decoders' error reporting)."""
        entry = None if msg.is_extended_id else self._feedback_ids.get(msg.arbitration_id)
        if entry is None:
            return False
        kind, drive = entry
        j, n, data = drive.joints, len(drive.joints), msg.data
        sc = self.scaling
        if kind == p.MessageKind.FEEDBACK_STATE:
            if msg.dlc != 4 * n:
                return False
            vals = struct.unpack_from(f"<{2 * n}h", data)
            if p.INT16_INVALID in vals:
                return False
            for k in range(n):
                self.q[j[k]] = vals[2 * k] * sc.position
                self.qd[j[k]] = vals[2 * k + 1] * sc.velocity
            self.feedback_time[drive.node] = self.clock()
            return True
        if msg.dlc != 3 * n:
            return False
        vals = struct.unpack_from(f"<{n}h", data)
        if p.INT16_INVALID in vals:
            return False
        for k in range(n):
            self.tau[j[k]] = vals[k] * sc.torque
            self.modes[j[k]] = data[2 * n + k]
        return True

    def _handle(self, msg: can.Message) -> None:
        kind, node = p.parse_id(msg.arbitration_id)
        drive = self.layout.by_node.get(node)
        if kind in (p.MessageKind.ESTOP, p.MessageKind.HOST_HEARTBEAT, p.MessageKind.COMMAND,
                    p.MessageKind.SETPOINT, p.MessageKind.SETPOINT_POSITION):
            return  # host-to-drive traffic of another host on the same bus
        if drive is None:
            raise p.CanDecodeError(f"frame from unknown node {node}")
        j = list(drive.joints)
        if kind == p.MessageKind.FEEDBACK_STATE:
            _, q, qd = p.decode_feedback_state(msg, self.scaling)
            self.q[j], self.qd[j] = q[: len(j)], qd[: len(j)]
            self.feedback_time[node] = self.clock()
        elif kind == p.MessageKind.FEEDBACK_TORQUE:
            _, tau, modes = p.decode_feedback_torque(msg, self.scaling)
            self.tau[j], self.modes[j] = tau[: len(j)], modes[: len(j)]
        elif kind == p.MessageKind.DRIVE_HEARTBEAT:
            _, modes, _, _ = p.decode_drive_heartbeat(msg)
            self.modes[j] = modes[: len(j)]
        elif kind == p.MessageKind.FAULT:
            _, code, mask, modes = p.decode_fault(msg)
            self.faults.append((self.clock(), node, code, mask))
            self.modes[j] = modes[: len(j)]

    def stale_drives(self, max_age: float) -> list[str]:
        """Drives whose last state feedback is older than ``max_age`` s (or never came)."""
        now = self.clock()
        return [d.name for d in self.layout.drives
                if now - self.feedback_time.get(d.node, -np.inf) > max_age]


def open_virtual_buses(n: int, prefix: str, **kwargs: Any) -> list[can.BusABC]:
    """``n`` python-can virtual buses (in-process) named ``{prefix}{k}``."""
    return [can.Bus(interface="virtual", channel=f"{prefix}{k}", **kwargs) for k in range(n)]
