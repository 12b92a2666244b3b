"""ROS 2 environment defaults: traffic stays on this machine's loopback.

Fast DDS multicasts discovery onto the network by default. Every entry point of the
stack calls :func:`apply_local_ros_defaults` before ``rclpy`` is imported, so nothing
leaves the machine unless a user explicitly sets ``ROS_AUTOMATIC_DISCOVERY_RANGE``. It
also points Fast DDS at ``params/fastdds_profile.xml`` (reliable writers repair lost
samples within 0.1 s instead of 3 s) unless the user has a profile file of their own.
"""
from __future__ import annotations

import os

from thor_wbc.params import PARAMS_DIR

DEFAULT_DOMAIN_ID = 42
FASTDDS_PROFILE = PARAMS_DIR / "fastdds_profile.xml"
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def apply_local_ros_defaults(domain_id: int | None = None) -> dict[str, str]:
    """Set localhost-only discovery, a domain id, the rmw and its profile, unless already set.

    Args:
        domain_id: ROS_DOMAIN_ID to use when the environment has none.

    Returns:
        The ROS variables now in force.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(DEFAULT_DOMAIN_ID if domain_id is None else domain_id))
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if not any(os.environ.get(v) for v in PROFILE_VARS) and FASTDDS_PROFILE.exists():
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_PROFILE)
    keys = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "RMW_IMPLEMENTATION", *PROFILE_VARS)
    return {k: os.environ[k] for k in keys if k in os.environ}
