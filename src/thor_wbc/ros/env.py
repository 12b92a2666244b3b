"""ROS 2 environment defaults: traffic stays on this machine's loopback.

Fast DDS multicasts discovery onto the network by default. Every entry point of the
stack calls :func:`apply_local_ros_defaults` before ``rclpy`` is imported, so nothing
leaves the machine unless a user explicitly sets ``ROS_AUTOMATIC_DISCOVERY_RANGE``.
"""
from __future__ import annotations

import os

DEFAULT_DOMAIN_ID = 42


def apply_local_ros_defaults(domain_id: int | None = None) -> dict[str, str]:
    """Set localhost-only discovery, a domain id and the rmw, unless already set.

    Args:
        domain_id: ROS_DOMAIN_ID to use when the environment has none.

    Returns:
        The ROS variables now in force.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(DEFAULT_DOMAIN_ID if domain_id is None else domain_id))
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return {k: os.environ[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "RMW_IMPLEMENTATION")}
