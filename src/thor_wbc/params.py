"""Read the stack's ROS 2 parameter files without ROS.

Every gain, weight, limit and timing lives in ``params/*.yaml`` in the ROS 2 format
(``<node_name>: {ros__parameters: {...}}``, with ``/**`` for values shared by all
nodes). Nodes receive the same files through ``--params-file``; ROS-free cores, tests
and benchmarks read them with :func:`load_params`, so both see identical numbers.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]
PARAMS_DIR = REPO_ROOT / "params"


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads ``1.0e4`` / ``2e-5`` as floats, as rcl's parser does.

    PyYAML follows YAML 1.1, where a float needs a dot and a signed exponent; rcl reads
    these as doubles. Without this, a node (``--params-file``) would see a double where a
    ROS-free core sees a string.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
                |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


class ParamsError(ValueError):
    """A parameter file or section is missing or malformed."""


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def load_params(node_name: str, path: str | Path | None = None) -> dict[str, Any]:
    """Return the ``ros__parameters`` of ``node_name`` (merged over ``/**``).

    Args:
        node_name: section name in the file, e.g. ``"wbc_controller"``.
        path: YAML file; defaults to ``params/<node_name>.yaml`` in the repository.

    Raises:
        ParamsError: the file does not exist or has no section for the node.
    """
    file = Path(path) if path is not None else PARAMS_DIR / f"{node_name}.yaml"
    if not file.is_file():
        raise ParamsError(f"parameter file not found: {file}")
    doc = yaml.load(file.read_text(), Loader=_Loader) or {}
    shared = (doc.get("/**") or {}).get("ros__parameters", {})
    section = doc.get(node_name) or doc.get(f"/{node_name}")
    if section is None and not shared:
        raise ParamsError(f"{file}: no section '{node_name}' (have: {sorted(doc)})")
    own = (section or {}).get("ros__parameters", {})
    return _merge(shared, own)
