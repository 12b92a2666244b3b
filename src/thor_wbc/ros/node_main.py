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


def run_node(factory: Callable[[], "rclpy.node.Node"], args: list[str] | None = None) -> None:
    """Create the node from ``factory`` and spin it until shutdown.

    SIGTERM is handled like Ctrl-C, so the runner's shutdown is orderly: the node is
    destroyed and the process exits 0. Exceptions propagate (non-zero exit, traceback in
    the node's log) so the runner reports the failure.
    """
    apply_local_ros_defaults()
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=sys.argv if args is None else args)
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = None
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
