"""Where a reference doc quotes the code (gains, weights, defaults, message fields), the quote is true."""
from __future__ import annotations

import re
from pathlib import Path

from thor_wbc.params import load_params

ROOT = Path(__file__).resolve().parents[2]
PRIMITIVES = {"bool", "byte", "char", "string", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "time", "duration"}


def _section(doc: str, heading: str) -> str:
    """The text of the ``## heading...`` section of ``docs/<doc>`` (up to the next ``## ``)."""
    text = (ROOT / "docs" / doc).read_text()
    start = text.index("\n## " + heading)
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else len(text)]


def _lookup(params: dict, dotted: str):
    value = params
    for part in dotted.split("."):
        assert isinstance(value, dict) and part in value, f"{dotted}: no such key"
        value = value[part]
    return value


def _msg_fields(name: str) -> dict[str, str]:
    """Field name → type of ``msgs/msg/<name>.msg`` (constants skipped; own types as ``thor_msgs/T``)."""
    fields = {}
    for line in (ROOT / "msgs" / "msg" / f"{name}.msg").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line:
            continue
        typ, field = line.split()[:2]
        base = typ.split("[", 1)[0]
        if "/" not in base and base not in PRIMITIVES:
            typ = "thor_msgs/" + typ
        fields[field] = typ
    return fields


def test_the_table_2_values_in_docs_controller_are_those_of_params_wbc_controller():
    params = load_params("wbc_controller")
    table = "\n".join(line for line in _section("controller.md", "Tasks, weights and gains").splitlines()
                      if line.startswith("|"))
    quotes = re.findall(r"`([a-z_][\w.]*)` (-?\d[\d.e+-]*(?:, -?\d[\d.e+-]*)*)", table)
    assert len(quotes) >= 30, f"the gains table was not found or lost its quotes ({len(quotes)})"
    for key, numbers in quotes:
        quoted = [float(v) for v in numbers.split(", ")]
        actual = _lookup(params, key)
        actual = [float(v) for v in actual] if isinstance(actual, list) else [float(actual)]
        assert quoted == actual, f"docs/controller.md quotes {key} = {quoted}, params/wbc_controller.yaml has {actual}"


def test_docs_controller_lists_every_task_references_field_with_its_type():
    rows = re.findall(r"^\| `(\w+)` \| `([\w/\[\]]+)` \|", _section("controller.md", "Task references"), re.M)
    assert dict(rows) == _msg_fields("TaskReferences")
    assert len(rows) == len(dict(rows)), "a field is listed twice"


def test_the_defaults_in_docs_state_estimation_are_those_of_params_state_estimator():
    params = load_params("state_estimator")
    rows = re.findall(r"^\| (`[^|]+`) \| ([^|]+) \|", _section("state_estimation.md", "Parameters"), re.M)
    checked = 0
    for names, default in rows:
        keys = re.findall(r"`([\w.<>/]+)`", names)
        if any("<" in k for k in keys) or default.strip() == "see file":
            continue
        default = default.strip()
        values = [default] if default.startswith("[") or len(keys) == 1 else default.split(", ")
        assert len(values) == len(keys), f"{names}: {default}"
        for key, text in zip(keys, values):
            actual = _lookup(params, key)
            if isinstance(actual, (bool, str)):
                assert text == str(actual).lower() if isinstance(actual, bool) else text == actual, key
            elif isinstance(actual, list):
                assert [float(v) for v in text.strip("[]").split(",")] == [float(v) for v in actual], key
            else:
                assert float(text) == float(actual), f"{key}: docs {text}, params {actual}"
            checked += 1
    assert checked >= 12, f"the parameter table was not found or lost its rows ({checked})"
