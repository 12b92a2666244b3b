"""In-process python-can bus for simulation, without python-can's per-frame deep copy.

python-can's ``interface="virtual"`` deep-copies every frame for every receiver (about
20 µs per frame), which dominates a simulator exchanging ~40 frames per control period.
:class:`SimBus` is a :class:`can.BusABC` with the same semantics for a lockstep simulator:
every bus opened on a channel receives the frames the others send on it, in order; frames
are handed over by reference (the sender must not modify a frame after sending it — the
host and the drive endpoint build a new :class:`can.Message` per frame), so receive
timestamps are not set. :class:`~thor_wbc.canbus.host.CanHost` and
:class:`~thor_wbc.canbus.drive_endpoint.DriveEndpoint` work unchanged on any python-can bus.
"""
from __future__ import annotations

import collections
import logging
import threading
from typing import Any

import can

_CHANNELS: dict[str, list["SimBus"]] = {}
_LOG = logging.getLogger("can.bus")   # where BusABC.recv logs every received frame
_LOCK = threading.Lock()


class SimBus(can.BusABC):
    """One connection to an in-process channel.

    Args:
        channel: channel name; buses opened with the same name see each other's frames.
        receive_own_messages: also deliver this bus's own frames to itself.
    """

    def __init__(self, channel: str, receive_own_messages: bool = False, **kwargs: Any) -> None:
        super().__init__(channel=channel, **kwargs)
        self.channel_id = str(channel)
        self.channel_info = f"in-process simulation channel {self.channel_id}"
        self.receive_own_messages = bool(receive_own_messages)
        self._rx: collections.deque[can.Message] = collections.deque()
        self._ready = threading.Condition()
        with _LOCK:
            self._peers = _CHANNELS.setdefault(self.channel_id, [])
            self._peers.append(self)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Deliver ``msg`` (by reference) to every other bus on the channel."""
        if self._is_shutdown:
            raise can.CanOperationError("cannot send on a bus that was shut down")
        for bus in self._peers:
            if bus is not self or self.receive_own_messages:
                bus._rx.append(msg)
                if bus._waiting:
                    with bus._ready:
                        bus._ready.notify_all()

    _waiting = 0

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """:meth:`can.BusABC.recv`; a queued frame on an unfiltered bus is handed over directly.

        BusABC's loop (clock reads, the filter test, a level-9 log call per frame) costs as much
        as the rest of a frame's trip here; it still runs when filters are set, when that log
        level is enabled, or when there is nothing queued (waiting, timeouts).
        """
        rx = self._rx
        if rx and self._filters is None and not _LOG.isEnabledFor(self.RECV_LOGGING_LEVEL):
            return rx.popleft()
        return super().recv(timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        rx = self._rx
        if rx:
            return rx.popleft(), False
        if timeout is not None and timeout <= 0.0:
            return None, False
        with self._ready:
            self._waiting += 1
            try:
                self._ready.wait_for(lambda: bool(rx), timeout)
            finally:
                self._waiting -= 1
        return (rx.popleft() if rx else None), False

    def shutdown(self) -> None:
        if self._is_shutdown:
            return
        super().shutdown()
        with _LOCK:
            if self in self._peers:
                self._peers.remove(self)
            if not self._peers:
                _CHANNELS.pop(self.channel_id, None)


def open_sim_buses(n: int, prefix: str, **kwargs: Any) -> list[can.BusABC]:
    """``n`` :class:`SimBus` connections on channels ``{prefix}{k}``."""
    return [SimBus(f"{prefix}{k}", **kwargs) for k in range(n)]
