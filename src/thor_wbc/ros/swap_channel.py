"""The runner's control channel: swap a node of a running stack (``scripts/swap_node.py``).

A UNIX socket ``control.sock`` in the run's log folder (stdlib ``multiprocessing.connection``:
framed Python objects, local only, nothing on the ROS graph). A thread accepts requests and
queues them; the runner's own loop takes them (:meth:`SwapChannel.take`) and answers on the same
connection, so a swap never runs beside the runner's supervision.
"""
from __future__ import annotations

import queue
import threading
from multiprocessing.connection import Client, Listener
from pathlib import Path

SOCKET_NAME = "control.sock"
AUTHKEY = b"thor_wbc-runner"     # not a secret: the socket file's permissions are the access control


class SwapChannelError(RuntimeError):
    """No runner listens there, or it did not answer."""


class SwapChannel:
    """The runner's end: ``take()`` returns ``(request, reply)`` pairs; call ``reply(ok, message)``."""

    def __init__(self, log_dir: Path) -> None:
        self.path = Path(log_dir) / SOCKET_NAME
        self.path.unlink(missing_ok=True)
        self._listener = Listener(str(self.path), family="AF_UNIX", authkey=AUTHKEY)
        self._queue: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._accept, name="swap-channel", daemon=True)
        self._thread.start()

    def _accept(self) -> None:
        while True:
            try:
                conn = self._listener.accept()
            except (OSError, EOFError):
                return                                   # closed
            try:
                request = conn.recv()
            except (OSError, EOFError):
                conn.close()
                continue

            def reply(ok: bool, message: str, conn=conn) -> None:
                try:
                    conn.send({"ok": ok, "message": message})
                finally:
                    conn.close()
            self._queue.put((request, reply))

    def take(self) -> list[tuple[dict, object]]:
        out = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def close(self) -> None:
        """Stop listening; never raises (the socket file may be gone already)."""
        try:
            self._listener.close()            # unlinks the socket file itself
        except OSError:
            pass
        self.path.unlink(missing_ok=True)


def request_swap(log_dir: Path, name: str, argv: list[str] | None, timeout: float = 180.0,
                 mode: str = "gap") -> dict:
    """Ask the runner of ``log_dir`` to swap node ``name`` for ``argv`` (None: its default command)
    the way ``mode`` says (:data:`thor_wbc.ros.swap_modes.SWAP_MODES`); return its answer
    ``{"ok": bool, "message": str}``."""
    path = Path(log_dir) / SOCKET_NAME
    if not path.exists():
        raise SwapChannelError(f"no runner listens at {path} (is scripts/run_stack.py running with that --log-dir?)")
    try:
        conn = Client(str(path), family="AF_UNIX", authkey=AUTHKEY)
    except OSError as exc:
        raise SwapChannelError(f"cannot reach the runner at {path}: {exc}") from None
    try:
        conn.send({"swap": name, "argv": argv, "mode": mode})
        if not conn.poll(timeout):
            raise SwapChannelError(f"the runner did not answer within {timeout:g} s")
        return conn.recv()
    finally:
        conn.close()
