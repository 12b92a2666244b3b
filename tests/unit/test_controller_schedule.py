"""The lockstep reference schedule: sample k is ticked with the references answered for k-1."""
from __future__ import annotations

from types import SimpleNamespace

from thor_wbc.controller.schedule import ReferenceSchedule


def _refs(revision: int):
    return SimpleNamespace(revision=revision)


def test_the_first_tick_waits_for_its_own_answer_and_later_ticks_for_the_previous_samples():
    s = ReferenceSchedule()
    assert s.governing(10, last_tick=-1) is None            # nothing answered yet
    s.add_references(_refs(0))
    s.answer(10, 0)
    assert s.governing(10, last_tick=-1) == 0 and s.ready(0).revision == 0
    assert [r.revision for r in s.release(0)] == [0]
    # sample 12: governed by the answer to 10, even though the behaviour already answered 12
    s.add_references(_refs(1))
    s.answer(12, 1)
    assert s.governing(12, last_tick=10) == 0 and s.ready(0).revision == 0
    assert s.release(0) == []                               # nothing new to hand to the core
    assert s.governing(14, last_tick=12) == 1 and s.ready(1).revision == 1


def test_a_tick_waits_until_the_answered_revision_itself_is_in():
    s = ReferenceSchedule()
    s.add_references(_refs(0))
    s.answer(10, 0)
    s.release(0)
    s.answer(12, 2)                                         # the status came before references 1 and 2
    assert s.governing(14, last_tick=12) == 2 and s.ready(2) is None
    s.add_references(_refs(1))
    assert s.ready(2) is None
    s.add_references(_refs(2))
    assert [r.revision for r in s.release(2)] == [1, 2]     # every revision in order, none skipped
    assert s.applied == 2 and s.ready(2).revision == 2


def test_old_answers_are_forgotten_but_the_last_ticks_is_kept():
    s = ReferenceSchedule()
    for stamp in (10, 12, 14):
        s.answer(stamp, 0)
    s.forget_before(14)
    assert s.governing(16, last_tick=14) == 0
    assert 12 not in s._answered and 14 in s._answered


def test_a_sample_the_behaviour_never_saw_is_governed_by_its_next_answer():
    """A new estimator's first answer went out before the behaviour had matched it: the
    behaviour answers 10 and 14 but never 12, and the controller, having ticked 12, must not
    wait for an answer that will not come."""
    s = ReferenceSchedule()
    s.answer(10, 0)
    assert s.governing(14, last_tick=12) is None and not s.missed(12)   # the answer to 12 may still come
    s.answer(14, 1)
    assert s.missed(12) and s.governing(14, last_tick=12) == 1
    assert s.governing(16, last_tick=12) == 1
