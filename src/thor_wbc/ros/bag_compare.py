"""Compare two bags message by message: per topic and field, the largest and RMS difference and
the first stamp where they differ beyond a tolerance (``scripts/compare_bags.py``,
``scripts/replay_bag.py --through``).

Messages of a topic are matched by their stamp (``header.stamp``, else ``/clock``'s ``clock``,
else their order). A sample republished with the same stamp and the same content (the lockstep
start-up repeats) counts once; what is left must match one to one. Fields that hold wall-clock
figures (:data:`WALL_CLOCK_FIELDS`) and topics of the ROS tooling (:data:`IGNORED_TOPICS`) are
left out and listed in the report.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path

import numpy as np

from thor_wbc.ros.bag import read_bag
from thor_wbc.ros.typestore import decode, stack_typestore

IGNORED_TOPICS = ("/rosout", "/parameter_events", "/sim/run_until")
"""Not compared: log lines and parameter events carry wall-clock stamps; the gate is the operator's."""
WALL_CLOCK_FIELDS = {
    "thor_msgs/msg/ControllerDiagnostics": ("solve_time",),
    "diagnostic_msgs/msg/DiagnosticArray": ("status.values.commands", "status.values.stale_commands"),
}
"""Per type, fields (dotted prefixes, list indices left out) that measure the machine, not the
robot: solve times, and the drive diagnostics' counts of command messages received (the lockstep
start-up repeats a sample until the first command, as often as wall time allows)."""


@dataclass
class FieldDiff:
    """One field of one topic over the matched messages."""

    name: str
    max_abs: float = 0.0
    rms: float = 0.0
    first_stamp: float | None = None     # first key [s] where |a - b| > tol (or unequal text)
    differing: int = 0                   # matched messages where it differs
    series: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None   # keys [s], a, b (numeric fields)


@dataclass
class TopicDiff:
    topic: str
    type: str
    matched: int = 0
    only_a: int = 0
    only_b: int = 0
    repeats_a: int = 0                   # identical republications collapsed
    repeats_b: int = 0
    first_unmatched: float | None = None
    fields: list[FieldDiff] = field(default_factory=list)

    @property
    def identical(self) -> bool:
        return not self.only_a and not self.only_b and not any(f.differing for f in self.fields)

    @property
    def first_stamp(self) -> float | None:
        stamps = [s for s in (self.first_unmatched, *(f.first_stamp for f in self.fields)) if s is not None]
        return min(stamps) if stamps else None


@dataclass
class BagDiff:
    topics: list[TopicDiff]
    only_in_a: list[str]
    only_in_b: list[str]
    ignored: list[str]
    tolerance: float

    @property
    def identical(self) -> bool:
        return not self.only_in_a and not self.only_in_b and all(t.identical for t in self.topics)

    @property
    def first_stamp(self) -> float | None:
        stamps = [t.first_stamp for t in self.topics if t.first_stamp is not None]
        return min(stamps) if stamps else None


def flatten(msg, prefix: str = "", out: dict | None = None) -> dict:
    """A rosbags message as ``{dotted field: value}``: numbers as float arrays, text as str."""
    out = {} if out is None else out
    for f in fields(msg):
        value, name = getattr(msg, f.name), f"{prefix}{f.name}"
        if f.name == "__msgtype__":
            continue
        if is_dataclass(value):
            flatten(value, f"{name}.", out)
        elif isinstance(value, np.ndarray):
            out[name] = value.astype(np.float64, copy=False).ravel() if value.dtype.kind in "biuf" else value
        elif isinstance(value, (list, tuple)):
            if value and is_dataclass(value[0]) and hasattr(value[0], "key") and hasattr(value[0], "value"):
                for item in value:                      # diagnostic_msgs/KeyValue: by key
                    out[f"{name}.{item.key}"] = str(item.value)
            elif value and is_dataclass(value[0]):
                for i, item in enumerate(value):
                    flatten(item, f"{name}[{i}].", out)
                out[f"{name}.len"] = np.array([float(len(value))])
            else:
                out[name] = "\x1f".join(map(str, value))
        elif isinstance(value, (bool, int, float, np.number)):
            out[name] = np.array([float(value)])
        else:
            out[name] = str(value)
    return out


_INDEX = re.compile(r"\[\d+\]")


def _stamp_ns(m, index: int) -> int:
    for path in (("header", "stamp"), ("clock",)):
        obj = m
        for part in path:
            obj = getattr(obj, part, None)
        if obj is not None and hasattr(obj, "sec"):
            return int(obj.sec) * 1_000_000_000 + int(obj.nanosec)
    return index


def _keyed(messages, msg_type: str, skip: tuple[str, ...]) -> tuple[dict, int]:
    """``{(stamp, occurrence): flat}`` with identical repeats of a stamp collapsed, and their count."""
    store = stack_typestore()
    out: dict[tuple[int, int], dict] = {}
    last: dict[int, list[dict]] = {}
    repeats = 0
    for i, m in enumerate(messages):
        decoded = decode(m.data, msg_type, store)
        flat = {k: v for k, v in flatten(decoded).items() if not _INDEX.sub("", k).startswith(skip)}
        stamp = _stamp_ns(decoded, i)
        seen = last.setdefault(stamp, [])
        if any(_same(flat, other) for other in seen):
            repeats += 1
            continue
        out[(stamp, len(seen))] = flat
        seen.append(flat)
    return out, repeats


def _same(a: dict, b: dict) -> bool:
    if a.keys() != b.keys():
        return False
    for k, va in a.items():
        vb = b[k]
        if isinstance(va, str) or isinstance(vb, str):
            if va != vb:
                return False
        elif va.shape != vb.shape or not np.array_equal(va, vb, equal_nan=True):
            return False
    return True


def _float_array(v) -> bool:
    return isinstance(v, np.ndarray) and v.dtype.kind == "f"


def _equal(va, vb) -> bool:
    if isinstance(va, np.ndarray) and isinstance(vb, np.ndarray):
        return va.shape == vb.shape and bool(np.array_equal(va, vb))
    return type(va) is type(vb) and va == vb


def compare_topic(topic: str, msg_type: str, msgs_a, msgs_b, tol: float) -> TopicDiff:
    skip = WALL_CLOCK_FIELDS.get(msg_type, ())
    a, ra = _keyed(msgs_a, msg_type, skip)
    b, rb = _keyed(msgs_b, msg_type, skip)
    d = TopicDiff(topic, msg_type, repeats_a=ra, repeats_b=rb)
    common = sorted(a.keys() & b.keys())
    unmatched = sorted((a.keys() ^ b.keys()))
    d.matched, d.only_a, d.only_b = len(common), len(a.keys() - b.keys()), len(b.keys() - a.keys())
    if unmatched:
        d.first_unmatched = unmatched[0][0] * 1e-9
    names = sorted({k for key in common for k in (*a[key], *b[key])})
    for name in names:
        fd = FieldDiff(name)
        keys, va_list, vb_list, sq, n = [], [], [], 0.0, 0
        for key in common:
            va, vb = a[key].get(name), b[key].get(name)
            t = key[0] * 1e-9
            if not (_float_array(va) and _float_array(vb) and va.shape == vb.shape):
                if not _equal(va, vb):                  # text, missing, or arrays of another length
                    fd.differing += 1
                    fd.first_stamp = t if fd.first_stamp is None else fd.first_stamp
                    fd.max_abs = math.inf
                continue
            both_nan = np.isnan(va) & np.isnan(vb)
            diff = np.where(both_nan, 0.0, np.abs(va - vb))
            diff = np.where(np.isnan(diff), np.inf, diff)
            worst = float(diff.max()) if diff.size else 0.0
            if worst > tol:
                fd.differing += 1
                fd.first_stamp = t if fd.first_stamp is None else fd.first_stamp
            fd.max_abs = max(fd.max_abs, worst)
            if diff.size:
                sq += float(np.sum(np.where(np.isfinite(diff), diff, 0.0) ** 2))
                n += diff.size
                if va.size == 1:
                    keys.append(t)
                    va_list.append(va[0])
                    vb_list.append(vb[0])
        fd.rms = math.sqrt(sq / n) if n else 0.0
        if keys:
            fd.series = (np.array(keys), np.array(va_list), np.array(vb_list))
        d.fields.append(fd)
    return d


def compare_bags(path_a: Path, path_b: Path, tol: float = 0.0, topics: list[str] | None = None) -> BagDiff:
    """Compare bag ``path_a`` with bag ``path_b`` (only ``topics``, if given)."""
    ca, cb = read_bag(path_a, topics), read_bag(path_b, topics)
    ignored = sorted(t for t in {*ca.types, *cb.types} if t in IGNORED_TOPICS)
    ta = {t for t in ca.types if t not in IGNORED_TOPICS}
    tb = {t for t in cb.types if t not in IGNORED_TOPICS}
    by_a: dict[str, list] = {t: [] for t in ta}
    by_b: dict[str, list] = {t: [] for t in tb}
    for m in ca.messages:
        if m.topic in by_a:
            by_a[m.topic].append(m)
    for m in cb.messages:
        if m.topic in by_b:
            by_b[m.topic].append(m)
    # a topic with no message in either bag compares equal; one recorded in one bag only is a difference
    only_a = sorted(t for t in ta - tb if by_a[t])
    only_b = sorted(t for t in tb - ta if by_b[t])
    diffs = [compare_topic(t, ca.types[t], by_a[t], by_b[t], tol) for t in sorted(ta & tb)]
    return BagDiff(diffs, only_a, only_b, ignored, tol)


def worst_fields(diff: BagDiff, n: int = 6) -> list[tuple[str, FieldDiff]]:
    """The ``n`` differing fields with the largest difference, as ``(topic, field)``."""
    out = [(t.topic, f) for t in diff.topics for f in t.fields if f.differing]
    out.sort(key=lambda tf: (-tf[1].max_abs, tf[1].first_stamp or 0.0))
    return out[:n]


def report_lines(diff: BagDiff, fields_per_topic: int = 5) -> list[str]:
    """A readable report: one row per topic, then the differing fields of each differing topic."""
    lines = [f"{'topic':<30} {'matched':>8} {'only A':>7} {'only B':>7} {'repeats':>8}  "
             f"{'first diff [s]':>14}  worst field (max |A-B|, RMS)"]
    for t in diff.topics:
        first = "-" if t.first_stamp is None else f"{t.first_stamp:.4f}"
        worst = max((f for f in t.fields if f.differing), key=lambda f: f.max_abs, default=None)
        what = "identical" if t.identical else (
            f"{worst.name} ({worst.max_abs:.3g}, {worst.rms:.3g})" if worst else "unmatched messages")
        lines.append(f"{t.topic:<30} {t.matched:>8} {t.only_a:>7} {t.only_b:>7} "
                     f"{t.repeats_a:>3}/{t.repeats_b:<4}  {first:>14}  {what}")
    for t in diff.topics:
        bad = sorted((f for f in t.fields if f.differing), key=lambda f: -f.max_abs)
        if bad:
            lines.append(f"{t.topic}: {len(bad)} fields differ in up to {max(f.differing for f in bad)} "
                         f"of {t.matched} messages")
            for f in bad[:fields_per_topic]:
                lines.append(f"    {f.name:<40} max {f.max_abs:.4g}  RMS {f.rms:.4g}  first at t={f.first_stamp:.4f} s "
                             f"({f.differing} messages)")
    for label, names in (("only in A", diff.only_in_a), ("only in B", diff.only_in_b),
                         ("not compared (ROS tooling, operator gate)", diff.ignored)):
        if names:
            lines.append(f"{label}: {', '.join(names)}")
    skipped = [f"{k}: {', '.join(v)}" for k, v in WALL_CLOCK_FIELDS.items()]
    lines.append(f"wall-clock fields not compared: {'; '.join(skipped)}")
    first = diff.first_stamp
    lines.append("IDENTICAL" + (f" (tolerance {diff.tolerance:g})" if diff.tolerance else "") if diff.identical
                 else f"DIFFERENT: first difference at t={first:.4f} s" if first is not None else "DIFFERENT")
    return lines


def summary(diff: BagDiff) -> dict:
    """The figures as one JSON-ready object (stable keys)."""
    return {
        "identical": diff.identical, "tolerance": diff.tolerance, "first_difference_s": diff.first_stamp,
        "only_in_a": diff.only_in_a, "only_in_b": diff.only_in_b,
        "topics": {t.topic: {"identical": t.identical, "matched": t.matched, "only_a": t.only_a,
                             "only_b": t.only_b, "first_difference_s": t.first_stamp,
                             "fields": {f.name: {"max_abs": f.max_abs, "rms": f.rms, "first_s": f.first_stamp,
                                                 "differing": f.differing} for f in t.fields if f.differing}}
                   for t in diff.topics},
    }
