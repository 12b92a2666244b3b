"""Declare a node's parameters from the repository's params file and read them back nested.

Nodes follow the nav2 convention: every parameter is declared (with its default) before
use. The defaults are the values of ``params/<node>.yaml``, so a node started without a
params file behaves like the documented configuration; values given with
``--params-file`` or ``-p`` override them. Cores receive the resulting nested dict.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from thor_wbc.params import PARAMS_DIR, load_params


def _flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    tree: dict[str, Any] = {}
    for name, value in flat.items():
        *parents, leaf = name.split(".")
        node = tree
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return tree


def declare_node_params(node: Node, section: str | None = None, files: Sequence[str | Path] | None = None,
                        descriptions: dict[str, str] | None = None) -> dict[str, Any]:
    """Declare every parameter of the node's params files on ``node``; return the values nested.

    Args:
        node: the node (its name is the default section).
        section: params section, defaults to the node's name.
        files: params files whose ``section`` is merged in order (later wins); defaults to
            ``params/<section>.yaml``.
        descriptions: dotted name → description; when given, every parameter must have one
            (an undocumented parameter raises ``KeyError``).
    """
    section = section or node.get_name()
    sources = [Path(f) for f in files] if files else [PARAMS_DIR / f"{section}.yaml"]
    defaults: dict[str, Any] = {}
    for file in sources:
        defaults.update(_flatten(load_params(section, file)))
    source = ", ".join(f"params/{f.name}" for f in sources)
    if descriptions is not None:
        undocumented = sorted(set(defaults) - set(descriptions))
        if undocumented:
            raise KeyError(f"{source} has undocumented parameters {undocumented}")
    values = {}
    for name, default in defaults.items():
        if isinstance(default, list) and not default:
            values[name] = []  # an empty list has no rcl type: not declared, passed on as is
            continue
        value = default.copy() if isinstance(default, list) else default
        text = descriptions[name] if descriptions is not None else f"see {source}"
        node.declare_parameter(name, value, ParameterDescriptor(description=text))
        got = node.get_parameter(name).value
        values[name] = list(got) if isinstance(got, (list, tuple)) or hasattr(got, "tolist") else got
    return _nest(values)
