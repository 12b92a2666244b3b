"""Validate ROS 2 parameter files with rcl's own parser before any node starts.

rcl accepts less than YAML does (no nested lists, no mixed-type lists); a file it rejects
makes every node that receives it exit at ``rclpy.init``. Checking first turns that into
one clear error naming the file and the line.
"""
from __future__ import annotations

from pathlib import Path


class ParamsFileError(ValueError):
    """rcl cannot parse a parameter file."""


def check_params_file(path: Path) -> None:
    """Raise :class:`ParamsFileError` with rcl's reason when ``path`` is not a valid params file."""
    import rclpy

    context = rclpy.Context()
    try:
        rclpy.init(context=context, args=["--ros-args", "--params-file", str(path)])
    except Exception as exc:  # rclpy raises RCLError (not exported) with rcl's parser message
        reason = str(exc).split("Error:", 1)[-1].split(", at /")[0].strip()
        raise ParamsFileError(f"{path}: rcl cannot parse it: {reason}") from None
    finally:
        rclpy.try_shutdown(context=context)
