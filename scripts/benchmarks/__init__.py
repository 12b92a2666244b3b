"""Benchmarks behind the single entry point ``scripts/bench.py NAME``.

Each benchmark is a module ``benchmarks.<name>`` exposing::

    DESCRIPTION: str                          # one line for ``bench.py --list``
    def add_arguments(parser) -> None          # optional extra CLI options
    def run(args) -> BenchResult               # does the measurement

and is registered in :data:`BENCHMARKS`. The runner prints the result's table; with
``--json`` its last stdout line is one JSON object of the figures.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

BENCHMARKS: tuple[str, ...] = ("bag", "wbc", "dcm", "drive", "can", "sim", "push", "loop", "walk", "terrain",
                                "faults")


@dataclass
class BenchResult:
    """What a benchmark measured.

    Attributes:
        title: heading printed above the table.
        columns: column names of the table.
        rows: table rows (each as long as ``columns``).
        figures: flat or nested dict of numbers/strings: the ``--json`` output.
        goals: ``{name: (passed, text)}`` goal checks printed under the table.
    """

    title: str
    columns: list[str]
    rows: list[list[Any]]
    figures: dict[str, Any]
    goals: dict[str, tuple[bool, str]] = field(default_factory=dict)

    def table(self) -> str:
        cells = [[_fmt(c) for c in row] for row in self.rows]
        widths = [max(len(str(h)), *(len(r[i]) for r in cells)) if cells else len(str(h))
                  for i, h in enumerate(self.columns)]
        line = "  ".join(str(h).ljust(w) for h, w in zip(self.columns, widths))
        out = [self.title, "=" * len(self.title), line, "-" * len(line)]
        out += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in cells]
        for name, (ok, text) in self.goals.items():
            out.append(f"[{'PASS' if ok else 'MISS'}] {name}: {text}")
        return "\n".join(out)

    def json_line(self) -> str:
        payload = dict(self.figures)
        payload["goals"] = {k: bool(v[0]) for k, v in self.goals.items()}
        return json.dumps(_finite(payload), default=_jsonable, sort_keys=True, allow_nan=False)


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return f"{value:.4g}"
    return str(value)


def _finite(value: Any) -> Any:
    """``value`` with every NaN or infinity (no JSON number) replaced by None (``null``)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if hasattr(value, "tolist"):
        return _finite(value.tolist())
    return value


def _jsonable(value: Any) -> Any:
    return str(value)          # arrays are lists already (_finite)
