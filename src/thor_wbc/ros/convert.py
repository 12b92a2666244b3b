"""Conversions between ROS messages and the numpy/dataclass types of the cores."""
from __future__ import annotations

import array
import math
import struct
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, Vector3


def stamp_to_sec(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_to_ns(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` as integer nanoseconds (exact, as the nodes key samples)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def sec_to_stamp(t: float) -> Time:
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def cdr_stamp_ns(data: bytes, field: str = "header") -> int:
    """Stamp [ns] of a serialised message that starts with ``std_msgs/Header``, without decoding it.

    ``field`` is ``"header"`` (``header.stamp``) or ``"sensor_stamp"`` (the ``Time`` right after
    the header, as in ``RobotState``). CDR: 4-byte encapsulation (byte 1: 0 big, 1 little endian),
    then stamp sec int32, nanosec uint32, frame_id (uint32 length incl. NUL, chars), 4-aligned.
    """
    e = "<" if data[1] & 1 else ">"
    offset = 4
    if field == "sensor_stamp":
        (n,) = struct.unpack_from(e + "I", data, 12)
        offset = 4 + ((12 + n + 3) & ~3)
    sec, nsec = struct.unpack_from(e + "iI", data, offset)
    return sec * 1_000_000_000 + nsec


def ns_to_stamp(ns: int) -> Time:
    """The ``builtin_interfaces/Time`` of an integer stamp [ns]."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class CdrReader:
    """Reads the fields of one serialised message in order, without building Python messages.

    Classic CDR (XCDR1, what rmw_fastrtps sends), either endianness: 4-byte encapsulation, then
    each primitive aligned to its size relative to the payload start; a sequence is a uint32
    count followed by its elements (an empty one adds no alignment). ``struct.error`` or
    ``ValueError`` means the data ended early or is not such a message.
    """

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[0] != 0 or data[1] > 1:
            raise ValueError(f"not classic CDR (encapsulation {bytes(data[:2]).hex()})")
        self.data = data
        self.pos = 4                           # absolute offset of the next field
        self._e = "<" if data[1] else ">"
        self._u32 = struct.Struct(self._e + "I")
        self._time = struct.Struct(self._e + "iI")
        self._f64 = np.dtype(self._e + "f8")

    def align(self, n: int) -> None:
        self.pos += -(self.pos - 4) % n

    def u8(self) -> int:
        self.pos += 1
        return self.data[self.pos - 1]

    def u32(self) -> int:
        self.align(4)
        (v,) = self._u32.unpack_from(self.data, self.pos)
        self.pos += 4
        return v

    def stamp_ns(self) -> int:
        """A ``builtin_interfaces/Time`` [ns]."""
        self.align(4)
        sec, nsec = self._time.unpack_from(self.data, self.pos)
        self.pos += 8
        return sec * 1_000_000_000 + nsec

    def string(self) -> str:
        n = self.u32()                         # length including the terminating NUL
        self.pos += n
        return self.data[self.pos - n:self.pos - 1].decode()

    def strings(self) -> list[str]:
        return [self.string() for _ in range(self.u32())]

    def skip_header(self) -> None:
        """Skip a ``std_msgs/Header`` (stamp and frame_id)."""
        self.stamp_ns()
        n = self.u32()
        self.pos += n

    def skip_if_next(self, raw: bytes) -> bool:
        """Skip ``raw`` when the data continue with exactly these bytes (e.g. a known name list)."""
        if not raw or not self.data.startswith(raw, self.pos):
            return False
        self.pos += len(raw)
        return True

    def raw_since(self, start: int) -> bytes:
        """The bytes read since absolute offset ``start``."""
        return self.data[start:self.pos]

    def f64(self, n: int) -> np.ndarray:
        """``n`` float64 (a read-only view of the data)."""
        if n == 0:
            return np.empty(0)
        self.align(8)
        out = np.frombuffer(self.data, self._f64, n, self.pos)
        self.pos += 8 * n
        return out

    def f64_seq(self) -> np.ndarray:
        return self.f64(self.u32())

    def bool_seq(self) -> np.ndarray:
        n = self.u32()
        self.pos += n
        return np.frombuffer(self.data, np.uint8, n, self.pos - n) != 0

    def points(self) -> np.ndarray:
        """A ``geometry_msgs/Point[]`` as (N, 3)."""
        return self.f64(3 * self.u32()).reshape(-1, 3)


class CdrWriter:
    """Builds one serialised message field by field, as rclpy would serialise it (little-endian classic CDR).

    The counterpart of :class:`CdrReader` for the stack's hot publishers: rclpy's conversion of
    a Python message (30 joint-name strings and all) costs 20-70 us per publish;
    publishing :meth:`data` costs only the DDS write. Constant parts (a list of names) are
    written once with :meth:`block` and then appended as bytes with :meth:`raw`.
    """

    _U32 = struct.Struct("<I")
    _TIME = struct.Struct("<iI")

    def __init__(self) -> None:
        self.buf = bytearray(b"\x00\x01\x00\x00")   # encapsulation: CDR little endian

    @classmethod
    def block(cls, names: Sequence[str]) -> bytes:
        """The serialised ``string[]`` ``names``, to :meth:`raw` into messages (any 4-aligned offset)."""
        w = cls()
        w.strings(names)
        return bytes(w.buf[4:])

    def align(self, n: int) -> None:
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += bytes(pad)

    def raw(self, data: bytes, alignment: int = 4) -> None:
        self.align(alignment)
        self.buf += data

    def u8(self, value: int) -> None:
        self.buf.append(value)

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += self._U32.pack(value)

    def stamp(self, ns: int) -> None:
        """A ``builtin_interfaces/Time`` from an integer stamp [ns]."""
        self.align(4)
        self.buf += self._TIME.pack(*divmod(ns, 1_000_000_000))

    def string(self, text: str) -> None:
        data = text.encode()
        self.u32(len(data) + 1)
        self.buf += data + b"\x00"

    def strings(self, texts: Sequence[str]) -> None:
        self.u32(len(texts))
        for t in texts:
            self.string(t)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        """A ``std_msgs/Header``."""
        self.stamp(stamp_ns)
        self.string(frame_id)

    def f64(self, values) -> None:
        """Float64 values (a fixed-size field or array: no count)."""
        data = np.ascontiguousarray(values, dtype="<f8")
        if data.size:
            self.align(8)
            self.buf += data.tobytes()

    def f64_seq(self, values) -> None:
        self.u32(len(values))
        self.f64(values)

    def bool_seq(self, values) -> None:
        self.u32(len(values))
        self.buf += np.asarray(values, dtype=bool).tobytes()

    def points(self, values) -> None:
        """A ``geometry_msgs/Point[]`` from (N, 3)."""
        self.u32(len(values))
        self.f64(values)

    def data(self) -> bytes:
        """The message, for ``Publisher.publish`` (which takes ``bytes`` as serialised data)."""
        return bytes(self.buf)


def yaw_from_quaternion(q: Quaternion) -> float:
    """Heading (rotation about world z) of a unit quaternion."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion_from_yaw(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def xyz(v: Point | Vector3) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def points(array: np.ndarray) -> list[Point]:
    return [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in np.asarray(array, dtype=float)]


def vectors(array: np.ndarray) -> list[Vector3]:
    return [Vector3(x=float(a), y=float(b), z=float(c)) for a, b, c in np.asarray(array, dtype=float)]


class FloatArray:
    """An ``array('d')`` and a numpy view of it: fill the view, assign ``.array`` to a ``float64[]`` field.

    rclpy's generated setters keep an ``array('d')`` as it is and serialise it with one memcpy;
    a numpy array or a list is checked and converted element by element on every assignment.
    """

    def __init__(self, n: int) -> None:
        self.array = array.array("d", bytes(8 * n))
        self.view = np.frombuffer(self.array, dtype=np.float64)

    def set(self, values) -> array.array:
        """Copy ``values`` (length n) into the buffer and return the ``array('d')``."""
        self.view[:] = values
        return self.array


def set_vectors(target: list, array_: np.ndarray, kind=Vector3) -> list:
    """``target`` (a list of ``kind`` messages) updated in place to the rows of ``array_`` (N x 3).

    Reallocates only when N changes, so a per-tick field like a list of contact forces
    costs no message construction.
    """
    a = np.asarray(array_, dtype=float)
    if len(target) != len(a):
        target = [kind() for _ in range(len(a))]
    for v, (x, y, z) in zip(target, a.tolist()):
        v.x, v.y, v.z = x, y, z
    return target
