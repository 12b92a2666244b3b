"""The warm swap tells the new writer's messages from the old one's by DDS publication sequence number."""
from __future__ import annotations

from thor_wbc.ros.swap_modes import _WriterWatch


def _feed(watch: _WriterWatch, *seqs: int) -> None:
    for seq in seqs:
        watch.on_message(None, {"publication_sequence_number": seq})


def test_the_old_writers_messages_alone_are_not_the_new_one():
    watch = _WriterWatch()
    _feed(watch, *range(100, 200))
    assert watch.new_first is None and watch.old_max == 199


def test_a_message_numbered_below_the_highest_seen_is_the_new_writer_even_past_its_first_ones():
    watch = _WriterWatch()
    _feed(watch, *range(100, 200), 37)      # the probe matched the new writer at its 37th message
    assert watch.new_first is not None


def test_a_missing_sequence_number_is_never_taken_for_the_new_writer():
    watch = _WriterWatch()
    _feed(watch, 500)
    watch.on_message(None, {"publication_sequence_number": None})
    assert watch.new_first is None
