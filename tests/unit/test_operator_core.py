"""The operator core without ROS: goal checks and following a walk through behaviour statuses."""
from __future__ import annotations

import math

import pytest

from thor_wbc.operator import GoalError, Outcome, Status, WalkTracker, check_standing, check_target

STAND = Status(0.0, "stand", "double_support", True, "started in double support")


@pytest.mark.parametrize("frame, x, q, why", [("map", 1.0, (0, 0, 0, 1), "not 'world'"),
                                             ("world", math.nan, (0, 0, 0, 1), "non-finite"),
                                             ("world", 1.0, (0, 0, 0, 0), "unit quaternion"),
                                             ("", 1.0, (0, 0, 0.5, 0.5), "unit quaternion")])
def test_bad_targets_say_why(frame, x, q, why):
    with pytest.raises(GoalError, match=why):
        check_target(frame, x, 0.0, q)


def test_a_good_target_and_standing_pass():
    check_target("world", 1.0, 0.3, (0.0, 0.0, math.sin(0.4), math.cos(0.4)), 1.2, 0.15)
    check_standing(STAND)


@pytest.mark.parametrize("status, why", [(None, "stack running"),
                                         (Status(0, "stand", "safe", False, "fell"), "safe mode"),
                                         (Status(0, "stand", "single_support_left", True), "not standing"),
                                         (Status(0, "walk", "swing_left", True), "not standing")])
def test_not_standing_is_refused(status, why):
    with pytest.raises(GoalError, match=why):
        check_standing(status)


def _walk(tracker: WalkTracker, steps: int = 3, t: float = 0.0) -> float:
    for k in range(1, steps + 1):
        for state in ("double_support", "swing_left" if k % 2 else "swing_right"):
            t += 0.5
            tracker.update(Status(t, "walk", state, True, "", 0.0, k, steps, 0.3 * (steps - k + 1), 0.0, 7))
    t += 0.5
    tracker.update(Status(t, "walk", "final_transfer", True, "", 0.0, steps, steps, 0.01, 0.01, 7))
    return t


def test_a_walk_that_ends_near_its_target_is_reached_with_feedback():
    tr = WalkTracker(7, 3, 1.0, 3.5)
    tr.update(STAND)
    t = _walk(tr)
    assert tr.feedback.state == "walk/final_transfer" and tr.result is None
    tr.update(Status(t + 0.1, "stand", "double_support", True, "walk done: 3 steps, ...; standing"))
    r = tr.result
    assert r.outcome is Outcome.REACHED and r.reached and r.steps == 3 and r.distance_error == pytest.approx(0.01)


def test_eta_counts_down_over_the_steps():
    tr = WalkTracker(7, 3, 1.0, 3.5)
    etas = []
    for k in (1, 2, 3):
        tr.update(Status(float(k), "walk", "double_support", True, "", 0.0, k, 3, 1.0, 0.0, 7))
        etas.append(tr.feedback.eta)
    assert etas == sorted(etas, reverse=True) and etas[0] == pytest.approx(3.5)


@pytest.mark.parametrize("end, outcome", [(Status(9, "stand", "safe", False, "fell"), Outcome.FAILED),
                                          (Status(9, "stand", "double_support", True,
                                                  "replan refused (x): walk stopped; standing"), Outcome.FAILED),
                                          (Status(9, "stand", "double_support", True, "walk done: far"), None)])
def test_how_a_walk_ends(end, outcome):
    tr = WalkTracker(7, 3, 1.0, 3.5, distance_tolerance=0.005)
    _walk(tr)
    tr.update(end)
    assert tr.result.outcome is (outcome or Outcome.MISSED)


def test_a_stop_asked_for_counts_as_its_reason():
    tr = WalkTracker(7, 3, 1.0, 3.5)
    t = _walk(tr, steps=1)
    tr.stop(Outcome.CANCELED)
    tr.update(Status(t + 1, "stand", "double_support", True, "walk done: 2 steps; standing"))
    assert tr.result.outcome is Outcome.CANCELED


def test_a_plan_the_behaviour_refuses_or_never_walks():
    tr = WalkTracker(7, 3, 1.0, 3.5)
    tr.update(Status(0.0, "stand", "safe", False, "safe requested"))
    assert tr.result.outcome is Outcome.REJECTED and "safe mode" in tr.result.reason
    tr = WalkTracker(7, 3, 1.0, 3.5)
    tr.update(Status(0.0, "stand", "double_support", True, "rejected walk to (1, 0, 0) (plan 7): DCM error"))
    assert tr.result.outcome is Outcome.REJECTED
    tr = WalkTracker(7, 3, 1.0, 3.5, start_timeout=2.0)
    tr.update(STAND)
    tr.update(Status(2.5, "stand", "double_support", True, "plan 7 received"))
    assert tr.result.outcome is Outcome.FAILED and "did not start" in tr.result.reason
