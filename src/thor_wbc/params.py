"""Read the stack's ROS 2 parameter files without ROS, and document every parameter in them.

Every gain, weight, limit and timing lives in ``params/*.yaml`` in the ROS 2 format
(``<node_name>: {ros__parameters: {...}}``, with ``/**`` for values shared by all
nodes). Nodes receive the same files through ``--params-file``; ROS-free cores, tests
and benchmarks read them with :func:`load_params`, so both see identical numbers.

Each parameter is documented once, in code, where its value is read: on the config-dataclass
field that holds it (``field(metadata=doc(...))``, collected by :func:`field_docs`), or, for a
value read from the nested dict itself, as a :class:`ParamDoc` in that module's table. A node
gathers them into one :class:`NodeParams`; ``thor_wbc.ros.params.declare_node_params`` declares
each parameter with its description, unit and range and refuses an undocumented one, and
``scripts/gen_parameter_doc.py`` writes docs/parameters.md from the same tables.
"""
from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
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


# ---------------------------------------------------------------- documentation of the parameters

DOC_KEY = "param_doc"
"""Key of a :class:`ParamDoc` in a dataclass field's metadata (see :func:`doc`)."""
YAML_KEY = "param_name"
"""Key of the field's dotted name in the params file, where it differs from the field's name."""


class ParamDocError(ValueError):
    """A parameter has no description or unit, or its documentation is malformed."""


@dataclass(frozen=True)
class ParamDoc:
    """What one parameter means: a description, its unit and the values it accepts.

    Attributes:
        text: what the parameter sets, in the paper's notation where it is a paper quantity.
        unit: SI unit (``m``, ``N s/m``, ``1/s²``), ``-`` for a dimensionless number or a count,
            ``bool``, ``enum: a|b`` for a string with a fixed set of values (``""``: the empty string),
            ``string`` otherwise.
        ge, gt, le, lt: bounds (≥, >, ≤, <) on the value, or on each element of a list.
    """

    text: str
    unit: str
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None

    def __post_init__(self) -> None:
        if not self.text.strip() or not self.unit.strip():
            raise ParamDocError(f"a parameter needs a description and a unit, got {self.text!r} [{self.unit!r}]")
        if (self.ge is not None and self.gt is not None) or (self.le is not None and self.lt is not None):
            raise ParamDocError(f"{self.text!r}: give one lower and one upper bound at most")

    @property
    def choices(self) -> tuple[str, ...]:
        """The accepted strings of an ``enum:`` unit (empty otherwise)."""
        if not self.unit.startswith("enum:"):
            return ()
        return tuple(c.strip().strip('"') for c in self.unit[len("enum:"):].split("|"))

    @property
    def lower(self) -> float | None:
        """The lower bound, closed or open (None: unbounded)."""
        return self.ge if self.ge is not None else self.gt

    @property
    def upper(self) -> float | None:
        """The upper bound, closed or open (None: unbounded)."""
        return self.le if self.le is not None else self.lt

    def range_text(self) -> str:
        """The bounds as ``[0, 1]``, ``(0, 1]``, ``≥ 0``, ``> 0`` or ``""`` (none)."""
        lo, hi = self.lower, self.upper
        if lo is not None and hi is not None:
            return f"{'[' if self.ge is not None else '('}{lo:g}, {hi:g}{']' if self.le is not None else ')'}"
        if lo is not None:
            return f"{'≥' if self.ge is not None else '>'} {lo:g}"
        if hi is not None:
            return f"{'≤' if self.le is not None else '<'} {hi:g}"
        return ""

    def admits(self, value: Any) -> bool:
        """``value`` (each element of a list) is inside the bounds and, for an enum, one of its choices."""
        if isinstance(value, (list, tuple)):
            return all(self.admits(v) for v in value)
        if self.choices:
            return value in self.choices
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return True
        return ((self.ge is None or value >= self.ge) and (self.gt is None or value > self.gt)
                and (self.le is None or value <= self.le) and (self.lt is None or value < self.lt))

    def description(self) -> str:
        """The text with its unit, as a ROS parameter description: ``text [unit]``."""
        return f"{self.text} [{self.unit}]"


def doc(text: str, unit: str, *, name: str | None = None, ge: float | None = None, gt: float | None = None,
        le: float | None = None, lt: float | None = None) -> dict[str, Any]:
    """Metadata documenting a config-dataclass field that holds a parameter.

    ``kp: float = field(metadata=doc("force-loop gain K_p", "A/N", ge=0, name="kp_ApN"))``; ``name``
    is the field's dotted name in its params group when it is not the field's own name.
    """
    return {DOC_KEY: ParamDoc(text, unit, ge, gt, le, lt), YAML_KEY: name}


def field_docs(cls: type, prefix: str = "") -> dict[str, ParamDoc]:
    """``{prefix + name in the params file: doc}`` of the fields of dataclass ``cls`` documented with :func:`doc`."""
    return {prefix + (f.metadata.get(YAML_KEY) or f.name): f.metadata[DOC_KEY]
            for f in fields(cls) if DOC_KEY in f.metadata}


def prefixed(prefix: str, docs: Mapping[str, ParamDoc]) -> dict[str, ParamDoc]:
    """``docs`` with every name under ``prefix`` (e.g. ``"drives."``)."""
    return {prefix + name: d for name, d in docs.items()}


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested parameters as ``{dotted name: value}`` (the names ROS declares)."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


@dataclass(frozen=True)
class NodeParams:
    """A node's parameters: its section of ``params/<file>`` and the documentation of each.

    Attributes:
        section: section name in the files (the node's name).
        files: file names in ``params/`` (or paths), merged in order (later wins).
        docs: dotted name → doc; a ``*`` part matches any one part of a name
            (``torque_limits_Nm.*``: every entry of that lookup table).
        options: the node's own options, not in the params files: name → (default, doc)
            (queue policy, decimation periods, lockstep waits; ``-p name:=value`` sets them).
    """

    section: str
    files: tuple[str, ...]
    docs: Mapping[str, ParamDoc]
    options: Mapping[str, tuple[Any, ParamDoc]] = field(default_factory=dict)

    def key_of(self, name: str) -> str | None:
        """The entry of ``docs`` that documents parameter ``name``: its own, else the first matching pattern."""
        if name in self.docs:
            return name
        parts = name.split(".")
        for key in self.docs:
            pattern = key.split(".")
            if "*" in pattern and len(pattern) == len(parts) and all(p in ("*", n) for p, n in zip(pattern, parts)):
                return key
        return None

    def lookup(self, name: str) -> ParamDoc | None:
        """The doc of parameter ``name`` (None: undocumented)."""
        key = self.key_of(name)
        return None if key is None else self.docs[key]

    def defaults(self, file: str | None = None) -> dict[str, Any]:
        """``{dotted name: value}`` of the params files (of ``file`` only, if given)."""
        out: dict[str, Any] = {}
        for f in (file,) if file else self.files:
            out.update(flatten(load_params(self.section, PARAMS_DIR / f)))
        return out

    def check(self, names: Iterable[str]) -> None:
        """Raise :class:`ParamDocError` naming every parameter of ``names`` without a doc."""
        missing = sorted(n for n in names if self.lookup(n) is None)
        if missing:
            files = ", ".join(f"params/{f}" for f in self.files)
            raise ParamDocError(f"{self.section} ({files}): parameters without a description and unit: "
                                f"{missing}; document each where its value is read (thor_wbc.params.doc)")

    def unused(self) -> list[str]:
        """Entries of ``docs`` that document no parameter of the files (left over from a removed one)."""
        return sorted(set(self.docs) - {self.key_of(name) for name in self.defaults()})
