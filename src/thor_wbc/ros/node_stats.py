"""The structured record of a node's loop statistics, written once at shutdown.

A node writes its figures (:meth:`thor_wbc.ros.queues.LoopStats.record`: samples answered,
skipped and decimated, wall time per callback section) as one JSON line to
``<dir>/<node>.stats.json`` when the environment variable :data:`STATS_DIR_ENV` names a
directory ``<dir>``; :class:`~thor_wbc.ros.runner.StackRunner` names its log directory, so
every node it starts leaves its record next to its log. Tools (``scripts/bench.py loop``)
read the record with :func:`read_stats_record` instead of parsing the human log line, which
stays as it is. No ROS here: reading a record needs no rclpy.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

STATS_DIR_ENV = "THOR_NODE_STATS_DIR"
"""Environment variable: the directory a node writes its stats record into at shutdown (unset: none)."""

SUFFIX = ".stats.json"


def stats_record_path(directory: Path | str, node: str) -> Path:
    """Where the record of ``node`` lies in ``directory``: ``<directory>/<node>.stats.json``."""
    return Path(directory) / f"{node}{SUFFIX}"


def stats_dir_from_env() -> Path | None:
    """The directory :data:`STATS_DIR_ENV` names, or None when it is unset or empty."""
    value = os.environ.get(STATS_DIR_ENV, "")
    return Path(value) if value else None


def write_stats_record(directory: Path | str, record: dict[str, Any]) -> Path:
    """Write ``record`` (with its ``node`` name) as one JSON line; returns the file.

    Written to a temporary file and renamed, so a reader never sees half a record. The
    directory is created if missing.

    Raises:
        KeyError: the record has no ``node``.
        OSError: the directory cannot be created or written.
    """
    path = stats_record_path(directory, record["node"])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(record, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path


def read_stats_record(directory: Path | str, node: str) -> dict[str, Any] | None:
    """The record ``node`` wrote into ``directory``; None if it wrote none (it died, or keeps no stats).

    Raises:
        ValueError: the file is there but is not one JSON object.
    """
    path = stats_record_path(directory, node)
    try:
        text = path.read_text()
    except FileNotFoundError:
        return None
    record = json.loads(text)
    if not isinstance(record, dict):
        raise ValueError(f"{path}: not a stats record (a JSON object): {text[:80]!r}")
    return record


def section_mean_us(record: dict[str, Any] | None, section: str) -> float | None:
    """Mean wall time per call [us] of ``section`` in ``record``; None if the record or section is missing."""
    if record is None:
        return None
    found = record.get("sections", {}).get(section)
    return None if found is None else float(found["mean_us"])
