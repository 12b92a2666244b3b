"""A rosbags type store with ROS 2 Jazzy's standard types and the stack's ``thor_msgs``.

Bags written with it embed every schema (MCAP), so ``mcap-ros2-support`` and the rosbags
reader decode our custom types without a ROS installation.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from thor_wbc.params import REPO_ROOT

MSG_DIR = REPO_ROOT / "msgs" / "msg"
PACKAGE = "thor_msgs"


@lru_cache(maxsize=1)
def stack_typestore(msg_dir: Path = MSG_DIR) -> Typestore:
    """Jazzy's types plus every ``msgs/msg/*.msg`` registered as ``thor_msgs/msg/<Name>``."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for file in sorted(msg_dir.glob("*.msg")):
        types.update(get_types_from_msg(file.read_text(), f"{PACKAGE}/msg/{file.stem}"))
    store.register(types)
    return store


MAX_TRAILING = 64


def decode(data: bytes, type_name: str, store: Typestore | None = None):
    """Deserialise one CDR message recorded from the ROS graph.

    rosbags insists that the data end exactly where the message does, while rclpy/Fast CDR
    hands over trailing bytes past the end of a message that ends in empty sequences (e.g. a
    ``JointState`` without efforts: 8 bytes; a ``JointCommand`` with four empty arrays: 13).
    Up to :data:`MAX_TRAILING` such bytes are tolerated: only the one cut at the true end of
    the message parses without a size mismatch, so the parse itself finds it.
    """
    from rosbags.serde import SerdeError

    store = store or stack_typestore()
    try:
        return store.deserialize_cdr(data, type_name)
    except SerdeError:
        for cut in range(1, MAX_TRAILING + 1):
            if len(data) - cut < 4:
                break
            try:
                return store.deserialize_cdr(data[:-cut], type_name)
            except SerdeError:
                continue
        raise
