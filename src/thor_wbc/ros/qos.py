"""QoS profiles named in the interface table (:mod:`thor_wbc.ros.interfaces`)."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Stream depth: a reliable writer drops samples beyond its history depth even when a reader
# has not acknowledged them, so a reader starved of CPU for longer than depth/rate loses
# messages silently: 250 samples = 0.5 s at the 500 Hz control rate (a test probe starved
# longer than that by other load misses samples; in lockstep the loop nodes cannot fall that
# far behind, the sim waits for their command).
STREAM_DEPTH = 250
PLANS_DEPTH = 4

_PROFILES = {
    "stream": QoSProfile(depth=STREAM_DEPTH, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE),
    "latched": QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    "status": QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE),
    # a walk replans at every heel strike: the references may still name the plan before the newest
    "plans": QoSProfile(depth=PLANS_DEPTH, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
}


def qos(name: str) -> QoSProfile:
    """Return the QoS profile called ``name`` in the interface table."""
    try:
        return _PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown QoS profile '{name}' (have {sorted(_PROFILES)})") from None
