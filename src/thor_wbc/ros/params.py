"""Declare a node's parameters from the repository's params files and read them back nested.

Nodes follow the nav2 convention: every parameter is declared (with its default) before
use. The defaults are the values of ``params/<node>.yaml``, so a node started without a
params file behaves like the documented configuration; values given with
``--params-file`` or ``-p`` override them. Each parameter is declared with the description,
unit and range of its :class:`~thor_wbc.params.ParamDoc` (``ros2 param describe`` shows them;
ROS refuses a number outside its range), and a parameter without one stops the node before
anything is declared. Cores receive the resulting nested dict.
"""
from __future__ import annotations

import math
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from thor_wbc.params import NodeParams, ParamDoc

INT64 = (-2 ** 63, 2 ** 63 - 1)


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    tree: dict[str, Any] = {}
    for name, value in flat.items():
        *parents, leaf = name.split(".")
        node = tree
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return tree


def descriptor(d: ParamDoc, value: Any) -> ParameterDescriptor:
    """The ROS descriptor of a parameter documented by ``d`` whose default is ``value``.

    A number's bounds become its ``floating_point_range`` / ``integer_range`` (inclusive: an
    open bound is declared closed, the core refuses the bound itself); a list's bounds and an
    enum's choices are stated in ``additional_constraints`` (ROS checks neither).
    """
    out = ParameterDescriptor(description=d.description())
    lo, hi = d.lower, d.upper
    bounded = lo is not None or hi is not None
    if d.choices:
        out.additional_constraints = "one of: " + ", ".join(d.choices)
    elif bounded and isinstance(value, list):
        out.additional_constraints = f"each element {d.range_text()}"
    elif bounded and isinstance(value, float):
        out.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if lo is None else float(lo), to_value=math.inf if hi is None else float(hi),
            step=0.0)]
    elif bounded and isinstance(value, int) and not isinstance(value, bool):
        out.integer_range = [IntegerRange(from_value=INT64[0] if lo is None else math.ceil(lo),
                                          to_value=INT64[1] if hi is None else math.floor(hi), step=0)]
    return out


def declare_node_params(node: Node, params: NodeParams) -> dict[str, Any]:
    """Declare every parameter of ``params``' files on ``node``; return the values nested.

    Raises:
        ParamDocError: a parameter of the files has no description and unit.
        rclpy.exceptions.InvalidParameterValueException: a value outside its declared range.
    """
    defaults = params.defaults()
    params.check(defaults)
    values = {}
    for name, default in defaults.items():
        if isinstance(default, list) and not default:
            values[name] = []  # an empty list has no rcl type: not declared, passed on as is
            continue
        value = default.copy() if isinstance(default, list) else default
        node.declare_parameter(name, value, descriptor(params.lookup(name), default))
        got = node.get_parameter(name).value
        values[name] = list(got) if isinstance(got, (list, tuple)) or hasattr(got, "tolist") else got
    return _nest(values)


def declare_option(node: Node, params: NodeParams, name: str) -> Any:
    """Declare the node option ``name`` of ``params.options`` (default and doc in code); return its value.

    An empty-list default is declared as a float array (rcl cannot infer the type of ``[]``).

    Raises:
        KeyError: ``name`` is not one of the node's documented options.
    """
    if name not in params.options:
        raise KeyError(f"{params.section}: option {name!r} has no default and doc in its PARAMS.options")
    default, d = params.options[name]
    value = Parameter.Type.DOUBLE_ARRAY if isinstance(default, list) and not default else default
    got = node.declare_parameter(name, value, descriptor(d, default)).value
    return list(got or []) if isinstance(default, list) else got
