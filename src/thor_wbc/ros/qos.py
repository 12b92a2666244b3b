"""QoS profiles named in the interface table (:mod:`thor_wbc.ros.interfaces`)."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

_PROFILES = {
    "stream": QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE),
    "latched": QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    "status": QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE),
}


def qos(name: str) -> QoSProfile:
    """Return the QoS profile called ``name`` in the interface table."""
    try:
        return _PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown QoS profile '{name}' (have {sorted(_PROFILES)})") from None
