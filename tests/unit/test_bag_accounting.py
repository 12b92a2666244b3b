"""The recorder's loss accounting: proven loss, and topics whose loss cannot be proven are named."""
from __future__ import annotations

from thor_wbc.ros.bag import TopicCount, loss_report, loss_summary, unprovable


def _count(received: int, first: int | None, last: int | None, publishers: int = 1, matched: bool = True):
    return TopicCount(type="std_msgs/msg/String", received=received, first_seq=first, last_seq=last,
                      publishers=publishers, matched=matched)


def test_a_gap_in_the_sequence_numbers_is_proven_loss():
    counts = {"/a": _count(8, 1, 10), "/b": _count(5, 3, 7)}
    assert loss_report(counts)[1] == 2
    assert loss_summary(counts) == "2 LOST"


def test_topics_that_cannot_show_loss_are_named_not_called_lossless():
    counts = {"/a": _count(10, 1, 10), "/two": _count(20, 1, 12, publishers=2), "/quiet": _count(0, None, None),
              "/nobody": _count(0, None, None, matched=False)}
    assert unprovable(counts["/two"]) == "2 publishers"
    assert unprovable(counts["/quiet"]) == "no message"
    assert unprovable(counts["/nobody"]) is None            # never had a publisher: nothing to lose
    text = loss_summary(counts)
    assert text.startswith("no loss on the 2 topics that show it; loss not provable on 2:"), text
    assert "/two (2 publishers)" in text and "/quiet (no message)" in text and "/nobody" not in text
    assert "(no publisher)" in loss_report(counts)[0]
    assert loss_summary({"/a": _count(10, 1, 10)}) == "no loss"
