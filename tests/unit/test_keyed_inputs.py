"""The lockstep rule for side inputs: the value produced for the sample answered before, or a wait."""
from __future__ import annotations

from thor_wbc.ros.keyed_inputs import KeyedInputs


def test_an_input_is_ready_only_with_the_value_filed_under_the_asked_stamp():
    now = [0.0]
    reports = []
    k = KeyedInputs(("/u",), timeout=1.0, report=reports.append, clock=lambda: now[0])
    k.put("/u", 4, "u4")                      # a newer one arrived first: not the one asked for
    assert k.get("/u", 2) == (False, None)
    k.put("/u", 2, "u2")
    assert k.get("/u", 2) == (True, "u2")
    assert k.waits == 1 and not reports


def test_an_input_that_never_comes_is_given_up_once_with_a_report_and_then_taken_as_it_arrives():
    now = [0.0]
    reports = []
    k = KeyedInputs(("/u",), timeout=1.0, report=reports.append, clock=lambda: now[0])
    k.put("/u", 1, "old")
    assert k.get("/u", 2) == (False, None)
    now[0] = 1.5
    assert k.get("/u", 2) == (True, "old")
    assert len(reports) == 1 and "/u" in reports[0] and "not reproducible" in reports[0]
    k.put("/u", 7, "newest")
    assert k.get("/u", 3) == (True, "newest") and len(reports) == 1


def test_forget_before_drops_only_older_stamps_of_the_named_inputs():
    k = KeyedInputs(("/a", "/b"), timeout=1.0, report=print)
    for s in (1, 2, 3):
        k.put("/a", s, s)
        k.put("/b", s, s)
    k.forget_before(3, ("/a",))
    assert k.get("/a", 2)[0] is False and k.get("/b", 2) == (True, 2) and k.get("/a", 3) == (True, 3)


def test_an_input_nobody_publishes_is_not_waited_for():
    k = KeyedInputs(("/u",), timeout=1.0, report=print)
    assert k.get("/u", 2, published=lambda: False) == (True, None)
    assert "/u" not in k.given_up
