"""Classic-CAN frame timing: exact bit lengths, bus load, and arbitration delays.

A CAN 2.0A data frame is SOF (1) + identifier (11) + RTR (1) + IDE (1) + r0 (1) + DLC (4)
+ data (8·n) + CRC (15), followed by the CRC delimiter (1), ACK slot + delimiter (2), EOF
(7) and the intermission IFS (3): ``47 + 8n`` bits. The transmitter inserts a stuff bit
after five equal bits from SOF to the end of the CRC (``34 + 8n`` bits), at worst
``⌊(34 + 8n − 1)/4⌋`` of them (Davis et al., 2007), so the worst case is
``8n + 47 + ⌊(33 + 8n)/4⌋`` bits (135 bits for 8 bytes); :func:`frame_bits` also counts
the stuff bits of a given frame exactly from its bit stream and CRC-15. For a 29-bit
identifier the header is 20 bits longer (``67 + 8n``, stuffed region ``54 + 8n``).

:func:`arbitrate` replays CAN's non-preemptive priority arbitration: whenever the bus goes
idle, the pending frame with the lowest identifier is sent next. Frames that do not fit in
their period are delayed (and reported), never dropped.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import can

CRC15_POLY = 0x4599


def worst_case_bits(dlc: int, extended: bool = False) -> int:
    """Worst-case length of a data frame with ``dlc`` bytes, including stuffing and IFS."""
    if not 0 <= dlc <= 8:
        raise ValueError(f"classic CAN DLC must be 0..8, got {dlc}")
    g, fixed = (54, 67) if extended else (34, 47)
    return fixed + 8 * dlc + (g + 8 * dlc - 1) // 4


def _bits(value: int, n: int) -> list[int]:
    return [(value >> (n - 1 - k)) & 1 for k in range(n)]


def crc15(bits: Sequence[int]) -> int:
    """CAN CRC-15 (polynomial 0x4599) of a bit sequence."""
    crc = 0
    for b in bits:
        nxt = b ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= CRC15_POLY
    return crc


def stuff_count(bits: Sequence[int]) -> int:
    """Number of stuff bits a transmitter inserts into ``bits``."""
    count, run, last = 0, 0, None
    for b in bits:
        if b == last:
            run += 1
        else:
            last, run = b, 1
        if run == 5:
            count += 1
            last, run = 1 - b, 1      # the stuff bit starts a new run
    return count


def frame_bitstream(msg: can.Message) -> list[int]:
    """Unstuffed bits from SOF to the end of the CRC field of a data frame."""
    dlc = msg.dlc
    data_bits = [b for byte in bytes(msg.data[:dlc]) for b in _bits(byte, 8)]
    if msg.is_extended_id:
        ident = msg.arbitration_id
        head = [0] + _bits(ident >> 18, 11) + [1, 1] + _bits(ident & 0x3FFFF, 18) + [0, 0, 0]
    else:
        head = [0] + _bits(msg.arbitration_id, 11) + [0, 0, 0]
    bits = head + _bits(dlc, 4) + data_bits
    return bits + _bits(crc15(bits), 15)


def frame_bits(msg: can.Message, worst_case: bool = False) -> int:
    """Bus time of one frame in bit times, including the 3-bit intermission.

    Args:
        msg: the frame (classic CAN, data frame).
        worst_case: use the worst-case stuffing bound instead of the exact count.
    """
    if msg.is_fd:
        raise ValueError("CAN FD frames are not modelled (classic CAN only)")
    if worst_case:
        return worst_case_bits(msg.dlc, msg.is_extended_id)
    stream = frame_bitstream(msg)
    return len(stream) + stuff_count(stream) + 1 + 2 + 7 + 3


def bus_load(frames_per_second: Iterable[tuple[can.Message, float]], bitrate: float,
             worst_case: bool = True) -> float:
    """Fraction of the bus capacity used by ``(frame, rate_hz)`` pairs."""
    return sum(frame_bits(m, worst_case) * r for m, r in frames_per_second) / float(bitrate)


@dataclass(frozen=True)
class FrameTiming:
    """When one frame was released, started and finished on the bus (s), and its latency."""

    label: str
    arbitration_id: int
    release: float
    start: float
    finish: float
    deadline: float

    @property
    def latency(self) -> float:
        """Release to end of transmission (s)."""
        return self.finish - self.release

    @property
    def late(self) -> bool:
        return self.finish > self.deadline + 1e-12


def arbitrate(frames: Sequence[tuple[float, can.Message, str, float]], bitrate: float,
              worst_case: bool = True) -> list[FrameTiming]:
    """Replay bus arbitration for frames ``(release_s, msg, label, deadline_s)``.

    Returns one :class:`FrameTiming` per frame in transmission order; every frame is
    transmitted (overload shows up as growing latency and ``late`` frames).
    """
    pending = sorted(range(len(frames)), key=lambda k: frames[k][0])
    ready: list[int] = []
    out: list[FrameTiming] = []
    t, nxt = 0.0, 0
    while nxt < len(pending) or ready:
        if not ready:
            t = max(t, frames[pending[nxt]][0])
        while nxt < len(pending) and frames[pending[nxt]][0] <= t + 1e-15:
            ready.append(pending[nxt])
            nxt += 1
        k = min(ready, key=lambda j: (frames[j][1].arbitration_id, frames[j][0], j))
        ready.remove(k)
        release, msg, label, deadline = frames[k]
        finish = t + frame_bits(msg, worst_case) / float(bitrate)
        out.append(FrameTiming(label, msg.arbitration_id, release, t, finish, deadline))
        t = finish
    return out
