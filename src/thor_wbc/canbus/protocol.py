"""Frame protocol of the dual-axis drives on classic CAN 2.0A (11-bit IDs, ≤ 8 bytes).

Arbitration ID = ``kind << 5 | node`` (node 1..31, node 0 = broadcast). CAN arbitration
lets the lowest ID win, so the message kind sets the priority (E-stop > fault > command
> setpoint > feedback > heartbeat) and, inside one kind, lower node IDs (the legs) win.

All multi-byte fields are little-endian. Fixed-point fields are signed integers of value
``round(x / lsb)``; ``INT16_MIN`` (0x8000) is reserved as "invalid" and never encoded.
Single-axis drives (the second axis unused) send the first half of a two-axis payload.

=================  ====  ==========  =====================================================
kind               code  direction   payload (per axis 0, then axis 1)
=================  ====  ==========  =====================================================
ESTOP              0     host → all  u8 reason
FAULT              1     drive→host  u8 fault code, u8 axis mask, u8 mode0, u8 mode1
COMMAND            2     host→drive  u8 mode per axis (DriveMode: 0 off, 1 on, 2 damping)
SETPOINT           3     host→drive  i16 torque, i16 velocity (per axis)
SETPOINT_POSITION  4     host→drive  i32 position (per axis)
FEEDBACK_STATE     5     drive→host  i16 position, i16 velocity (per axis)
FEEDBACK_TORQUE    6     drive→host  i16 torque (per axis), u8 mode0, u8 mode1
HOST_HEARTBEAT     7     host → all  u8 counter, u8 host state
DRIVE_HEARTBEAT    8     drive→host  u8 mode0, u8 mode1, u8 fault code, u8 counter
=================  ====  ==========  =====================================================
"""
from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass, field
from typing import Any, Sequence

import can
import numpy as np
from numpy.typing import NDArray

from thor_wbc.params import doc

NODE_BITS = 5
MAX_NODE = (1 << NODE_BITS) - 1
INT16_INVALID = -32768


class CanEncodeError(ValueError):
    """A value cannot be encoded (non-finite, out of the fixed-point range, bad node)."""


class CanDecodeError(ValueError):
    """A received frame is malformed (unknown ID, wrong length, reserved value)."""


class MessageKind(enum.IntEnum):
    """Message kinds, in priority order (lower code = higher CAN priority)."""

    ESTOP = 0
    FAULT = 1
    COMMAND = 2
    SETPOINT = 3
    SETPOINT_POSITION = 4
    FEEDBACK_STATE = 5
    FEEDBACK_TORQUE = 6
    HOST_HEARTBEAT = 7
    DRIVE_HEARTBEAT = 8


class FaultCode(enum.IntEnum):
    """Reasons a drive left normal operation."""

    NONE = 0
    HOST_TIMEOUT = 1        # no setpoint within command_timeout_s
    HEARTBEAT_LOST = 2      # no host heartbeat within heartbeat_timeout_s
    INVALID_SETPOINT = 3    # malformed setpoint frame or reserved value
    ESTOP = 4               # E-stop frame received


@dataclass(frozen=True)
class Scaling:
    """Fixed-point resolutions (value per LSB, ``can.scaling``); each field's meaning, unit and range
    is its :func:`~thor_wbc.params.doc` metadata."""

    torque: float = field(default=0.01, metadata=doc(
        "torque resolution of setpoint and feedback frames", "N m/LSB", gt=0, name="torque_Nm_per_lsb"))
    velocity: float = field(default=0.001, metadata=doc(
        "velocity resolution of setpoint and feedback frames", "rad/s/LSB", gt=0, name="velocity_radps_per_lsb"))
    position: float = field(default=1e-4, metadata=doc(
        "position resolution of the int16 feedback", "rad/LSB", gt=0, name="position_rad_per_lsb"))
    position_setpoint: float = field(default=1e-6, metadata=doc(
        "position resolution of the int32 position setpoints", "rad/LSB", gt=0, name="position_setpoint_rad_per_lsb"))

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> Scaling:
        return cls(float(p["torque_Nm_per_lsb"]), float(p["velocity_radps_per_lsb"]),
                   float(p["position_rad_per_lsb"]), float(p["position_setpoint_rad_per_lsb"]))


def arbitration_id(kind: MessageKind, node: int) -> int:
    """11-bit identifier ``kind << 5 | node``."""
    if not 0 <= node <= MAX_NODE:
        raise CanEncodeError(f"node {node} outside 0..{MAX_NODE}")
    return (int(kind) << NODE_BITS) | node


def parse_id(arb_id: int) -> tuple[MessageKind, int]:
    """Split an identifier into (kind, node)."""
    try:
        kind = MessageKind(arb_id >> NODE_BITS)
    except ValueError:
        raise CanDecodeError(f"unknown arbitration id 0x{arb_id:03X}") from None
    return kind, arb_id & MAX_NODE


def _quantise(values: Sequence[float], lsb: float, bits: int, what: str) -> list[int]:
    lim = (1 << (bits - 1)) - 1
    out = []
    for v in values:
        if not math.isfinite(v):
            raise CanEncodeError(f"{what}: non-finite value {v}")
        k = round(v / lsb)
        if not -lim <= k <= lim:
            raise CanEncodeError(f"{what}: {v} outside ±{lim * lsb:g}")
        out.append(k)
    return out


def saturate16(values: NDArray, lsb: float) -> tuple[NDArray, int]:
    """``values`` clipped to a signed 16-bit field's full scale (``±32767 lsb``), and how many were
    beyond it: a reading or setpoint out of range is sent at full scale, as a drive's sensor
    saturates and its command is limited, instead of stopping the bus."""
    full = ((1 << 15) - 1) * lsb
    over = np.abs(values) > full
    if not over.any():
        return values, 0
    return np.clip(values, -full, full), int(np.count_nonzero(over))


def quantise_array(values: np.ndarray, lsb: float, bits: int, what: str) -> list[int]:
    """Fixed-point values ``round(x / lsb)`` of a whole vector at once, as Python ints.

    The same rounding (half to even) and the same errors as the per-frame encoders, so
    a host or drive can quantise every joint once and pack the frames from the result.

    Raises:
        CanEncodeError: a value is non-finite or outside the signed ``bits``-bit range
            (the reserved minimum excluded).
    """
    x = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(x)):
        raise CanEncodeError(f"{what}: non-finite value {x[~np.isfinite(x)][0]}")
    k = np.rint(x / lsb)
    lim = (1 << (bits - 1)) - 1
    bad = np.abs(k) > lim
    if bad.any():
        raise CanEncodeError(f"{what}: {x[bad][0]} outside ±{lim * lsb:g}")
    return k.astype(np.int64).tolist()


_STRUCTS: dict[tuple[str, int], struct.Struct] = {}


def pack_axes(code: str, values: Sequence[int]) -> bytes:
    """Little-endian payload of ``values`` all of struct type ``code`` (e.g. ``"h"``)."""
    key = (code, len(values))
    st = _STRUCTS.get(key)
    if st is None:
        st = _STRUCTS[key] = struct.Struct(f"<{len(values)}{code}")
    return st.pack(*values)


def frame(kind: MessageKind, node: int, data: bytes) -> can.Message:
    """A classic-CAN data frame of this protocol (11-bit ID ``kind << 5 | node``)."""
    return can.Message(arbitration_id=arbitration_id(kind, node), is_extended_id=False, data=data)




def _axes_count(msg: can.Message, per_axis: int, extra: int, kind: MessageKind) -> int:
    for n in (1, 2):
        if msg.dlc == n * per_axis + extra:
            return n
    raise CanDecodeError(f"{kind.name}: unexpected length {msg.dlc}")


def _unpack_i16(data: bytes, n: int) -> tuple[int, ...]:
    vals = struct.unpack_from(f"<{n}h", data)
    if INT16_INVALID in vals:
        raise CanDecodeError("reserved value 0x8000 in payload")
    return vals


def _expect(msg: can.Message, kind: MessageKind) -> int:
    if msg.is_extended_id:
        raise CanDecodeError(f"extended id 0x{msg.arbitration_id:X} is not part of the protocol")
    k, node = parse_id(msg.arbitration_id)
    if k != kind:
        raise CanDecodeError(f"expected {kind.name}, got {k.name}")
    return node


# ------------------------------------------------------------------ setpoints
def encode_setpoint(node: int, torque: Sequence[float], velocity: Sequence[float],
                    scaling: Scaling) -> can.Message:
    """SETPOINT: torque τ*_a (Nm) and velocity q̇*_a (rad/s) for 1 or 2 axes."""
    t = _quantise(torque, scaling.torque, 16, "torque")
    v = _quantise(velocity, scaling.velocity, 16, "velocity")
    if len(t) != len(v) or len(t) not in (1, 2):
        raise CanEncodeError("setpoint needs 1 or 2 axes of torque and velocity")
    return frame(MessageKind.SETPOINT, node, struct.pack(f"<{2 * len(t)}h", *[x for p in zip(t, v) for x in p]))


def decode_setpoint(msg: can.Message, scaling: Scaling) -> tuple[int, np.ndarray, np.ndarray]:
    """Returns (node, torque (Nm), velocity (rad/s)) with one entry per axis."""
    node = _expect(msg, MessageKind.SETPOINT)
    n = _axes_count(msg, 4, 0, MessageKind.SETPOINT)
    vals = np.array(_unpack_i16(bytes(msg.data), 2 * n), dtype=float)
    return node, vals[0::2] * scaling.torque, vals[1::2] * scaling.velocity


def encode_position_setpoint(node: int, position: Sequence[float], scaling: Scaling) -> can.Message:
    """SETPOINT_POSITION: q*_a (rad) for 1 or 2 axes, int32."""
    p = _quantise(position, scaling.position_setpoint, 32, "position setpoint")
    if len(p) not in (1, 2):
        raise CanEncodeError("position setpoint needs 1 or 2 axes")
    return frame(MessageKind.SETPOINT_POSITION, node, struct.pack(f"<{len(p)}i", *p))


def decode_position_setpoint(msg: can.Message, scaling: Scaling) -> tuple[int, np.ndarray]:
    node = _expect(msg, MessageKind.SETPOINT_POSITION)
    n = _axes_count(msg, 4, 0, MessageKind.SETPOINT_POSITION)
    return node, np.array(struct.unpack_from(f"<{n}i", bytes(msg.data)), dtype=float) * scaling.position_setpoint


# ------------------------------------------------------------------ feedback
def encode_feedback_state(node: int, position: Sequence[float], velocity: Sequence[float],
                          scaling: Scaling) -> can.Message:
    """FEEDBACK_STATE: joint position (rad) and velocity (rad/s) for 1 or 2 axes."""
    p = _quantise(position, scaling.position, 16, "position")
    v = _quantise(velocity, scaling.velocity, 16, "velocity")
    if len(p) != len(v) or len(p) not in (1, 2):
        raise CanEncodeError("feedback needs 1 or 2 axes of position and velocity")
    return frame(MessageKind.FEEDBACK_STATE, node, struct.pack(f"<{2 * len(p)}h", *[x for q in zip(p, v) for x in q]))


def decode_feedback_state(msg: can.Message, scaling: Scaling) -> tuple[int, np.ndarray, np.ndarray]:
    """Returns (node, position (rad), velocity (rad/s))."""
    node = _expect(msg, MessageKind.FEEDBACK_STATE)
    n = _axes_count(msg, 4, 0, MessageKind.FEEDBACK_STATE)
    vals = np.array(_unpack_i16(bytes(msg.data), 2 * n), dtype=float)
    return node, vals[0::2] * scaling.position, vals[1::2] * scaling.velocity


def encode_feedback_torque(node: int, torque: Sequence[float], modes: Sequence[int],
                           scaling: Scaling) -> can.Message:
    """FEEDBACK_TORQUE: measured joint torque (Nm) per axis, then the axis modes (u8)."""
    t = _quantise(torque, scaling.torque, 16, "measured torque")
    if len(modes) != len(t) or len(t) not in (1, 2):
        raise CanEncodeError("torque feedback needs 1 or 2 axes of torque and mode")
    return frame(MessageKind.FEEDBACK_TORQUE, node,
                struct.pack(f"<{len(t)}h{len(t)}B", *t, *[int(m) for m in modes]))


def decode_feedback_torque(msg: can.Message, scaling: Scaling) -> tuple[int, np.ndarray, tuple[int, ...]]:
    """Returns (node, torque (Nm), modes)."""
    node = _expect(msg, MessageKind.FEEDBACK_TORQUE)
    n = _axes_count(msg, 3, 0, MessageKind.FEEDBACK_TORQUE)
    t = np.array(_unpack_i16(bytes(msg.data), n), dtype=float) * scaling.torque
    return node, t, tuple(msg.data[2 * n: 3 * n])


# ------------------------------------------------------------------ management
def encode_command(node: int, modes: Sequence[int]) -> can.Message:
    """COMMAND: requested mode per axis (0 disabled, 1 enabled, 2 damping)."""
    if len(modes) not in (1, 2) or any(int(m) not in (0, 1, 2) for m in modes):
        raise CanEncodeError(f"command modes must be 1-2 values in (0, 1, 2), got {modes}")
    return frame(MessageKind.COMMAND, node, bytes(int(m) for m in modes))


def decode_command(msg: can.Message) -> tuple[int, tuple[int, ...]]:
    node = _expect(msg, MessageKind.COMMAND)
    if msg.dlc not in (1, 2) or any(b > 2 for b in msg.data[: msg.dlc]):
        raise CanDecodeError(f"COMMAND: bad payload {bytes(msg.data).hex()}")
    return node, tuple(msg.data[: msg.dlc])


def encode_estop(reason: int = 0) -> can.Message:
    """ESTOP broadcast (highest priority, ID 0x000)."""
    return frame(MessageKind.ESTOP, 0, bytes([reason & 0xFF]))


def encode_host_heartbeat(counter: int, state: int = 0) -> can.Message:
    """HOST_HEARTBEAT broadcast: rolling counter, host state."""
    return frame(MessageKind.HOST_HEARTBEAT, 0, bytes([counter & 0xFF, state & 0xFF]))


def encode_drive_heartbeat(node: int, modes: Sequence[int], fault: int, counter: int) -> can.Message:
    """DRIVE_HEARTBEAT: axis modes, latched fault code, rolling counter."""
    m = list(modes) + [0] * (2 - len(modes))
    return frame(MessageKind.DRIVE_HEARTBEAT, node, bytes([m[0], m[1], fault & 0xFF, counter & 0xFF]))


def decode_drive_heartbeat(msg: can.Message) -> tuple[int, tuple[int, int], int, int]:
    node = _expect(msg, MessageKind.DRIVE_HEARTBEAT)
    if msg.dlc != 4:
        raise CanDecodeError(f"DRIVE_HEARTBEAT: unexpected length {msg.dlc}")
    d = msg.data
    return node, (d[0], d[1]), d[2], d[3]


def encode_fault(node: int, code: FaultCode, axis_mask: int, modes: Sequence[int]) -> can.Message:
    """FAULT: fault code, affected axes (bit mask), resulting axis modes."""
    m = list(modes) + [0] * (2 - len(modes))
    return frame(MessageKind.FAULT, node, bytes([int(code), axis_mask & 0x3, m[0], m[1]]))


def decode_fault(msg: can.Message) -> tuple[int, FaultCode, int, tuple[int, int]]:
    node = _expect(msg, MessageKind.FAULT)
    if msg.dlc != 4:
        raise CanDecodeError(f"FAULT: unexpected length {msg.dlc}")
    d = msg.data
    try:
        code = FaultCode(d[0])
    except ValueError:
        raise CanDecodeError(f"FAULT: unknown code {d[0]}") from None
    return node, code, d[1], (d[2], d[3])
