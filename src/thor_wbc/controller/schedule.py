"""Which task references the controller ticks a state sample with, in lockstep.

The behaviour and the controller both take the state sample ``t_k``. The controller ticks it
with the references the behaviour answered for the sample before (``t_{k-1}``; the first
sample with its own answer), so the behaviour's step runs beside the controller's tick instead
of before it, and which references a tick uses still does not depend on process timing. References are
trajectories sampled at ``t_k`` (``thor_wbc.references``), so the lag is only that a decision
the behaviour takes at ``t_{k-1}`` (a contact switch, safe mode) reaches the QP one control
period later, as it does in real time when the controller takes the newest references.
"""
from __future__ import annotations

from thor_wbc.references import TaskReferences


class ReferenceSchedule:
    """References by revision and the behaviour's answers by sensor stamp; releases each
    revision, in order, once a tick needs it."""

    def __init__(self) -> None:
        self._refs: dict[int, TaskReferences] = {}   # received, not yet released
        self._answered: dict[int, int] = {}          # sensor stamp [ns] → revision the behaviour answered with
        self._last: TaskReferences | None = None     # the newest revision released

    @property
    def applied(self) -> int:
        """The newest revision released (-1: none yet)."""
        return -1 if self._last is None else self._last.revision

    def add_references(self, refs: TaskReferences) -> None:
        if refs.revision > self.applied:
            self._refs[refs.revision] = refs

    def answer(self, stamp: int, revision: int) -> None:
        """``/behavior/status`` answered sample ``stamp`` with ``revision`` in force."""
        self._answered[stamp] = revision

    def governing(self, stamp: int, last_tick: int) -> int | None:
        """Revision the tick of ``stamp`` uses: the answer to ``last_tick`` (the previous tick),
        or to ``stamp`` itself for the first tick; None until that answer is in.

        A behaviour that answered a later sample but not ``last_tick`` never saw that sample (it
        joined a newly started estimator's stream one sample late) and never will answer it (its
        answers come in stamp order): its first answer after ``last_tick`` governs instead.
        """
        revision = self._answered.get(last_tick if last_tick >= 0 else stamp)
        if revision is None and last_tick >= 0:
            later = [s for s in self._answered if last_tick < s <= stamp]
            if later:
                return self._answered[min(later)]
        return revision

    def missed(self, last_tick: int) -> bool:
        """True if the behaviour skipped ``last_tick`` (see :meth:`governing`)."""
        return last_tick >= 0 and last_tick not in self._answered and any(s > last_tick for s in self._answered)

    def ready(self, revision: int) -> TaskReferences | None:
        """The references of ``revision`` once they are in (None until then)."""
        return self._last if revision <= self.applied else self._refs.get(revision)

    def release(self, revision: int) -> list[TaskReferences]:
        """Every revision up to ``revision`` not released before, oldest first, to hand to the
        core in order (a revision the behaviour replaced before answering is applied too)."""
        out = [self._refs.pop(r) for r in sorted(self._refs) if r <= revision]
        if out:
            self._last = out[-1]
        return out

    def forget_before(self, stamp: int) -> None:
        """Drop the answers to samples before ``stamp`` (the last tick's answer is kept)."""
        for s in [s for s in self._answered if s < stamp]:
            del self._answered[s]
