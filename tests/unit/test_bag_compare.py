"""Bag comparison: matching by stamp, collapsing identical republications, the first divergent stamp."""
from __future__ import annotations

import numpy as np

from thor_wbc.ros.bag import BagMessage
from thor_wbc.ros.bag_compare import BagDiff, compare_topic, report_lines
from thor_wbc.ros.typestore import stack_typestore

TYPE = "geometry_msgs/msg/PointStamped"


def _msgs(xs, stamps=None, repeat_first=0):
    store = stack_typestore()
    P = store.types[TYPE]
    H = store.types["std_msgs/msg/Header"]
    T = store.types["builtin_interfaces/msg/Time"]
    Pt = store.types["geometry_msgs/msg/Point"]
    stamps = stamps if stamps is not None else range(len(xs))
    out = []
    for k, (s, x) in enumerate(zip(stamps, xs)):
        msg = P(header=H(stamp=T(sec=0, nanosec=2_000_000 * s), frame_id="world"), point=Pt(x=float(x), y=0.0, z=1.0))
        data = bytes(store.serialize_cdr(msg, TYPE))
        out += [BagMessage("/p", TYPE, k, data)] * (1 + (repeat_first if k == 0 else 0))
    return out


def test_identical_streams_compare_equal_and_republished_samples_count_once():
    d = compare_topic("/p", TYPE, _msgs([0, 1, 2], repeat_first=3), _msgs([0, 1, 2]), tol=0.0)
    assert d.identical and d.matched == 3 and d.repeats_a == 3 and d.repeats_b == 0


def test_the_first_divergent_stamp_max_and_rms_are_reported():
    d = compare_topic("/p", TYPE, _msgs([0, 1, 2, 3]), _msgs([0, 1, 2.5, 3.1]), tol=1e-9)
    x = next(f for f in d.fields if f.name == "point.x")
    assert not d.identical and x.differing == 2
    assert x.first_stamp == 0.004 and np.isclose(x.max_abs, 0.5)
    assert np.isclose(x.rms, np.sqrt((0.25 + 0.01) / 4))
    assert d.first_stamp == 0.004
    assert compare_topic("/p", TYPE, _msgs([0, 1, 2, 3]), _msgs([0, 1, 2.5, 3.1]), tol=1.0).identical


def test_missing_samples_and_changed_text_are_differences():
    d = compare_topic("/p", TYPE, _msgs([0, 1, 2]), _msgs([0, 2], stamps=[0, 2]), tol=0.0)
    assert not d.identical and d.only_a == 1 and d.only_b == 0 and d.first_unmatched == 0.002
    lines = report_lines(BagDiff([d], [], [], [], 0.0))
    assert lines[-1] == "DIFFERENT: first difference at t=0.0020 s"
