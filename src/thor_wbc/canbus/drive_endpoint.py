"""Drive side of the emulated CAN network, run by the simulator at the drive rate.

:class:`DriveEndpoint` plays all dual-axis drives of the robot: it reads host frames from
the python-can buses, holds the latest setpoints per joint, steps the
:class:`~thor_wbc.drives.bank.DriveBank`, and answers each setpoint with a FEEDBACK_STATE
frame (and a FEEDBACK_TORQUE frame every ``torque_feedback_divider``-th setpoint). It also
sends drive heartbeats (torque feedback and heartbeats are staggered by node ID so
that they do not all fall into the same control period), and protects the robot:

- no setpoint for ``command_timeout_s`` or no host heartbeat for ``heartbeat_timeout_s``
  on an enabled drive → both axes go to safe damping (``τ = −b q̇``), a FAULT frame is
  sent and the fault stays latched until the host sends COMMAND again;
- a malformed setpoint (wrong length, reserved value) → same, with INVALID_SETPOINT;
- ESTOP → every drive to damping.

Drives start DISABLED; the host enables them with COMMAND. :class:`FaultInjection` adds
frame loss (both directions), a transmit delay, and drives that stop answering (their
transmitter is silent; they still receive and run).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Any, Sequence

import can
import numpy as np
from numpy.typing import NDArray

from thor_wbc.canbus import protocol as p
from thor_wbc.canbus.layout import DriveInfo, DriveLayout
from thor_wbc.drives.bank import DriveBank, DriveMode


@dataclass
class FaultInjection:
    """Communication faults to emulate (mutable: change them during a run).

    Attributes:
        loss_rate: probability that any received or transmitted frame is lost.
        delay_s: extra delay before a drive's frames reach the bus (s).
        jitter_s: a further delay drawn uniformly from [0, jitter_s] per frame (s); a drive's
            frames keep their order (a frame waits for the one sent before it).
        silent_nodes: node IDs whose transmitter stops (no feedback, heartbeat, fault).
        seed: random seed of the loss and jitter processes.
    """

    loss_rate: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    silent_nodes: set[int] = field(default_factory=set)
    seed: int = 0


@dataclass
class _DriveState:
    info: DriveInfo
    fault: p.FaultCode = p.FaultCode.NONE
    last_setpoint: float = -np.inf
    setpoints: int = 0
    replied: int = 0
    hb_counter: int = 0
    next_heartbeat: float = -np.inf


class DriveEndpoint:
    """All drives of the robot behind their CAN interface.

    Args:
        buses: one python-can bus per bus index of ``layout``.
        layout: drive table (:class:`DriveLayout`). bank: the drive models.
        params: the ``can`` parameter dict (rates, timeouts, scaling).
        faults: communication faults to inject (none by default).
    """

    def __init__(self, buses: Sequence[can.BusABC], layout: DriveLayout, bank: DriveBank,
                 params: dict[str, Any], faults: FaultInjection | None = None) -> None:
        if len(buses) != layout.n_buses:
            raise ValueError(f"layout uses {layout.n_buses} buses, got {len(buses)}")
        if layout.joint_names != bank.joint_names:
            raise ValueError("drive layout and drive bank use different joint orders")
        self.buses, self.layout, self.bank = list(buses), layout, bank
        self.scaling = p.Scaling.from_params(params["scaling"])
        self.command_timeout = float(params["command_timeout_s"])
        self.heartbeat_timeout = float(params["heartbeat_timeout_s"])
        self.heartbeat_period = 1.0 / float(params["heartbeat_hz"])
        self.torque_divider = int(params["torque_feedback_divider"])
        self.faults = faults or FaultInjection()
        self._rng = np.random.default_rng(self.faults.seed)
        self.state = {d.node: _DriveState(d) for d in layout.drives}
        n = bank.n
        self.tau_cmd, self.qd_cmd, self.q_cmd = np.zeros(n), np.zeros(n), np.zeros(n)
        self._q_cmd_set = np.zeros(n, dtype=bool)
        self.last_host_heartbeat = -np.inf
        self._enabled_at = -np.inf
        self._tx_queue: list[tuple[float, int, can.Message]] = []
        self._last_release: dict[int, float] = {}     # jitter: per drive, the last frame's release
        self.rx_frames = self.rx_lost = self.tx_frames = self.tx_lost = self.decode_errors = 0
        self.saturated = 0          # feedback values sent at full scale (a reading beyond it)
        # supervision and heartbeats run only once a deadline can have passed
        self._oldest_setpoint = -np.inf      # min over drives of last_setpoint
        self._next_heartbeat = -np.inf       # min over drives of next_heartbeat
        self._any_q_cmd = False
        self._setpoint_ids = {p.arbitration_id(p.MessageKind.SETPOINT, d.node): self.state[d.node]
                              for d in layout.drives}
        self._host_hb_id = p.arbitration_id(p.MessageKind.HOST_HEARTBEAT, 0)
        self._state_fmt = {1: "<2h", 2: "<4h"}
        bank.set_mode(slice(None), DriveMode.DISABLED)

    # ------------------------------------------------------------------ public
    def step(self, q: NDArray, qd: NDArray, now: float, dt: float, poll: bool = True) -> NDArray:
        """One simulator step: receive, supervise, run the drives, answer.

        Args:
            q, qd: joint positions (rad) and velocities (rad/s) (n,).
            now: simulation time (s). dt: step (s), a multiple of the drive period.
            poll: read the buses first. A simulator that knows no host frame can be waiting
                (all host frames are sent at the start of a control period) passes ``False``
                on the other steps; supervision, heartbeats and delayed transmissions still
                run at ``now``.

        Returns:
            Joint torques applied by the actuators (n,) (Nm).
        """
        replies = self._receive(now) if poll else ()
        if (now - self._oldest_setpoint > self.command_timeout
                or now - self.last_host_heartbeat > self.heartbeat_timeout):
            self._supervise(now)
        q_cmd = np.where(self._q_cmd_set, self.q_cmd, q) if self._any_q_cmd else q
        tau = self.bank.step(q, qd, self.tau_cmd, self.qd_cmd, q_cmd, dt)
        if replies:
            self._reply_all(replies, q, qd, now)
        if now >= self._next_heartbeat:
            self._heartbeats(now)
        if self._tx_queue:
            self._flush(now)
        return tau

    def modes(self, node: int) -> tuple[int, ...]:
        """Current axis modes of a drive."""
        return self._modes(self.state[node].info)

    # ------------------------------------------------------------------ receive
    def _receive(self, now: float) -> list[int]:
        replies: list[int] = []
        setpoints, loss = self._setpoint_ids, self.faults.loss_rate
        for bus in self.buses:
            while (msg := bus.recv(timeout=0.0)) is not None:
                if loss > 0.0 and self._rng.random() < loss:
                    self.rx_lost += 1
                    continue
                self.rx_frames += 1
                st = None if msg.is_extended_id else setpoints.get(msg.arbitration_id)
                if st is not None and self._fast_setpoint(st, msg, now):
                    replies.append(st.info.node)
                    continue
                if msg.arbitration_id == self._host_hb_id and not msg.is_extended_id:
                    self.last_host_heartbeat = now
                    continue
                try:
                    self._handle(msg, now, replies)
                except p.CanDecodeError:
                    self.decode_errors += 1
        self._oldest_setpoint = min(st.last_setpoint for st in self.state.values())
        return replies

    def _fast_setpoint(self, st: _DriveState, msg: can.Message, now: float) -> bool:
        """A well-formed SETPOINT, applied directly; ``False`` leaves anything else to
        :meth:`_handle` (which reports malformed frames exactly as the decoder does)."""
        j = st.info.joints
        n = len(j)
        if msg.dlc != 4 * n:
            return False
        vals = struct.unpack_from(self._state_fmt[n], msg.data)
        if p.INT16_INVALID in vals:
            return False
        lt, lv = self.scaling.torque, self.scaling.velocity
        for k in range(n):
            self.tau_cmd[j[k]] = vals[2 * k] * lt
            self.qd_cmd[j[k]] = vals[2 * k + 1] * lv
        st.last_setpoint = now
        st.setpoints += 1
        return True

    def _handle(self, msg: can.Message, now: float, replies: list[int]) -> None:
        kind, node = p.parse_id(msg.arbitration_id)
        if kind == p.MessageKind.ESTOP:
            for st in self.state.values():
                self._trip(st, p.FaultCode.ESTOP, now)
            return
        if kind == p.MessageKind.HOST_HEARTBEAT:
            self.last_host_heartbeat = now
            return
        st = self.state.get(node)
        if st is None or kind not in (p.MessageKind.SETPOINT, p.MessageKind.SETPOINT_POSITION,
                                      p.MessageKind.COMMAND):
            return  # drive-to-host traffic, or another network's node
        j = list(st.info.joints)
        if kind == p.MessageKind.COMMAND:
            _, modes = p.decode_command(msg)
            if len(modes) != len(j):
                raise p.CanDecodeError(f"COMMAND for {st.info.name}: {len(modes)} axes, drive has {len(j)}")
            for k, m in zip(j, modes):
                self.bank.set_mode([k], DriveMode(m))
            st.fault = p.FaultCode.NONE
            st.last_setpoint = now
            self.last_host_heartbeat = max(self.last_host_heartbeat, now)
            return
        try:
            if kind == p.MessageKind.SETPOINT:
                _, tau, qd = p.decode_setpoint(msg, self.scaling)
                if len(tau) != len(j):
                    raise p.CanDecodeError(f"SETPOINT for {st.info.name}: {len(tau)} axes, drive has {len(j)}")
                self.tau_cmd[j], self.qd_cmd[j] = tau, qd
                st.last_setpoint = now
                st.setpoints += 1
                replies.append(node)
            else:
                _, q = p.decode_position_setpoint(msg, self.scaling)
                if len(q) != len(j):
                    raise p.CanDecodeError(f"SETPOINT_POSITION for {st.info.name}: wrong axis count")
                self.q_cmd[j] = q
                self._q_cmd_set[j] = True
                self._any_q_cmd = True
        except p.CanDecodeError:
            self._trip(st, p.FaultCode.INVALID_SETPOINT, now)
            raise

    # ------------------------------------------------------------------ supervise
    def _supervise(self, now: float) -> None:
        """Trip enabled drives whose setpoints or host heartbeats timed out (called only
        once a timeout can have passed, see :meth:`step`)."""
        mode = self.bank.mode.tolist()
        for st in self.state.values():
            if not any(mode[k] == DriveMode.ENABLED for k in st.info.joints):
                continue
            if now - st.last_setpoint > self.command_timeout:
                self._trip(st, p.FaultCode.HOST_TIMEOUT, now)
            elif now - self.last_host_heartbeat > self.heartbeat_timeout:
                self._trip(st, p.FaultCode.HEARTBEAT_LOST, now)

    def _heartbeats(self, now: float) -> None:
        """Drive heartbeats, staggered by node over the heartbeat period."""
        for st in self.state.values():
            if now >= st.next_heartbeat:
                if st.next_heartbeat == -np.inf:
                    st.next_heartbeat = now + self.heartbeat_period * st.info.node / (p.MAX_NODE + 1)
                    continue
                st.next_heartbeat += self.heartbeat_period
                self._send(st.info, p.encode_drive_heartbeat(st.info.node, self._modes(st.info),
                                                             st.fault, st.hb_counter), now)
                st.hb_counter = (st.hb_counter + 1) & 0xFF
        self._next_heartbeat = min(st.next_heartbeat for st in self.state.values())

    def _trip(self, st: _DriveState, code: p.FaultCode, now: float) -> None:
        j = list(st.info.joints)
        self.bank.set_mode(j, DriveMode.FAULT)
        self.tau_cmd[j] = 0.0
        self.qd_cmd[j] = 0.0
        st.fault = code
        self._send(st.info, p.encode_fault(st.info.node, code, (1 << len(j)) - 1, self._modes(st.info)), now)

    # ------------------------------------------------------------------ transmit
    def _modes(self, info: DriveInfo) -> tuple[int, ...]:
        return tuple(int(self.bank.mode[k]) for k in info.joints)

    def _saturate(self, values: NDArray, lsb: float) -> NDArray:
        """A reading beyond a 16-bit field's full scale reads full scale, as a drive's sensor
        saturates (counted in :attr:`saturated`); a robot falling hard must not stop the bus."""
        values, over = p.saturate16(values, lsb)
        self.saturated += over
        return values

    def _reply(self, st: _DriveState, q: NDArray, qd: NDArray, now: float) -> None:
        j = list(st.info.joints)
        self._send(st.info, p.encode_feedback_state(st.info.node, q[j], qd[j], self.scaling), now)
        if (st.replied + st.info.node) % self.torque_divider == 0:   # staggered across drives
            self._send(st.info, p.encode_feedback_torque(st.info.node, self._saturate(self.bank.tau_measured[j],
                                                                                      self.scaling.torque),
                                                         self._modes(st.info), self.scaling), now)
        st.replied += 1

    def _reply_all(self, nodes: Sequence[int], q: NDArray, qd: NDArray, now: float) -> None:
        """:meth:`_reply` for every drive that received a setpoint, with the joint vectors
        quantised at once (same frames; any value out of range takes the per-frame path,
        which raises :class:`~thor_wbc.canbus.protocol.CanEncodeError` as before)."""
        sc = self.scaling
        q, qd = self._saturate(q, sc.position), self._saturate(qd, sc.velocity)
        tau = self._saturate(self.bank.tau_measured, sc.torque)
        try:
            pos = p.quantise_array(q, sc.position, 16, "position")
            vel = p.quantise_array(qd, sc.velocity, 16, "velocity")
            trq = p.quantise_array(tau, sc.torque, 16, "measured torque")
        except p.CanEncodeError:
            for node in nodes:
                self._reply(self.state[node], q, qd, now)
            return
        mode = self.bank.mode.tolist()
        for node in nodes:
            st = self.state[node]
            info = st.info
            j = info.joints
            self._send(info, p.frame(p.MessageKind.FEEDBACK_STATE, node,
                                     p.pack_axes("h", [x for k in j for x in (pos[k], vel[k])])), now)
            if (st.replied + node) % self.torque_divider == 0:   # staggered across drives
                self._send(info, p.frame(p.MessageKind.FEEDBACK_TORQUE, node,
                                         p.pack_axes("h", [trq[k] for k in j]) + bytes(mode[k] for k in j)),
                           now)
            st.replied += 1

    def _send(self, info: DriveInfo, msg: can.Message, now: float) -> None:
        if info.node in self.faults.silent_nodes:
            return
        if self.faults.loss_rate > 0.0 and self._rng.random() < self.faults.loss_rate:
            self.tx_lost += 1
            return
        release = now + self.faults.delay_s
        if self.faults.jitter_s > 0.0:
            release = max(release + self._rng.uniform(0.0, self.faults.jitter_s),
                          self._last_release.get(info.node, -np.inf))
            self._last_release[info.node] = release
        self._tx_queue.append((release, info.bus, msg))

    def _flush(self, now: float) -> None:
        keep = []
        for release, bus, msg in self._tx_queue:
            if release <= now + 1e-12:
                self.buses[bus].send(msg)
                self.tx_frames += 1
            else:
                keep.append((release, bus, msg))
        self._tx_queue = keep
