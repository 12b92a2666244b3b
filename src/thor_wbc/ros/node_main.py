"""Common ``main()`` for the stack's nodes: init, spin, clean exit on SIGINT/SIGTERM.

Each node module ends with::

    def main() -> None:
        run_node(MyNode)

and is started as ``python -m <module> --ros-args ...`` by ``scripts/run_stack.py``.
"""
from __future__ import annotations

import signal
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING

from thor_wbc.ros.env import apply_local_ros_defaults

if TYPE_CHECKING:
    import rclpy.node


def run_node(factory: Callable[[], "rclpy.node.Node"], args: list[str] | None = None,
             executor: Callable[["rclpy.node.Node"], object] | None = None) -> None:
    """Create the node from ``factory`` and spin it until shutdown.

    rclpy's own signal handlers turn SIGINT and SIGTERM into a shutdown of the context,
    which wakes the executor even when no callback is due (a sim-time node whose clock
    source died). The node is then destroyed and the process exits 0. Python's own
    KeyboardInterrupt is turned off: raised a moment after the shutdown, or by a second
    SIGINT, it would cut the node's destruction short (no summary, exit by SIGINT). Exceptions
    propagate (non-zero exit, traceback in the node's log) so the runner reports them.
    Callbacks are dispatched by :class:`thor_wbc.ros.executor.LeanExecutor` (rclpy's
    executor costs ~150-200 us of Python per callback; see ``scripts/bench.py loop``), or by
    ``executor(node)`` (a node with action servers or blocking callbacks: rclpy's
    ``MultiThreadedExecutor``).
    """
    apply_local_ros_defaults()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    from thor_wbc.ros.executor import LeanExecutor

    signal.signal(signal.SIGINT, _ignore)     # rclpy's handler, installed by init, chains to it
    rclpy.init(args=sys.argv if args is None else args)
    node = None
    try:
        node = factory()
        rclpy.spin(node, executor(node) if executor is not None else LeanExecutor(context=node.context))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if node is None or node.context.ok():
            raise
        # a callback that was running when the signal shut the context down failed to publish
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def _ignore(signum: int, frame: object) -> None:
    """SIGINT's Python handler: nothing to do, rclpy's C handler has shut the context down."""
