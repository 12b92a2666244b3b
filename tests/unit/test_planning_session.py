"""Planner session (Sec. 4.2): plan ids, and the rest of a walk replanned at a heel strike, in the
air after a moved landing point, or to stop."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from thor_wbc.planning import DCMPlanner, FootPose, FootstepPlanner, Pose2D
from thor_wbc.planning.session import MeasuredState, PlannerSession, PlannerSessionError, ReplanRequest

LEFT, RIGHT = FootPose(0.0, 0.1, 0.0), FootPose(0.0, -0.1, 0.0)


def _state(left=LEFT, right=RIGHT, dcm=(0.0, 0.0, 0.9)) -> MeasuredState:
    return MeasuredState(left, right, np.array(dcm), np.array(dcm))


@pytest.fixture
def session() -> PlannerSession:
    return PlannerSession(FootstepPlanner(), DCMPlanner())


def test_goals_and_replans_get_increasing_plan_ids_and_a_replan_keeps_the_goal(session):
    first = session.plan_goal(Pose2D(0.7, 0.0, 0.0), _state(), 10.0)
    assert (first.plan_id, first.goal_id, first.steps_done, first.request_stamp) == (1, 1, 0, None)
    again = session.handle(ReplanRequest(10.5, first.plan_id, 0, _state()))
    assert (again.plan_id, again.goal_id, again.steps_done, again.request_stamp) == (2, 1, 0, 10.5)
    assert again.footsteps.steps == first.footsteps.steps and again.start_time == 10.5
    np.testing.assert_allclose(again.dcm.xi[0], [0.0, 0.0, 0.9])          # starts at the measured DCM
    other = session.plan_goal(Pose2D(0.3, 0.0, 0.0), _state(), 11.0)
    assert (other.plan_id, other.goal_id) == (3, 2)


def test_a_heel_strike_replan_drops_the_landed_steps_and_starts_from_the_actual_foothold(session):
    plan = session.plan_goal(Pose2D(0.7, 0.0, 0.0), _state(), 0.0)
    step = plan.footsteps.steps[0]
    landed = FootPose(step.x - 0.01, step.y + 0.005, step.yaw)            # 1 cm short
    feet = {"left": LEFT, "right": RIGHT, step.side: landed}
    rest = session.handle(ReplanRequest(3.4, plan.plan_id, 1, _state(feet["left"], feet["right"])))
    assert rest.steps_done == 1 and rest.footsteps.steps == plan.footsteps.steps[1:]
    assert getattr(rest.footsteps, f"{step.side}_start") == landed       # the DCM plan starts from where it landed
    # the CoP continues from where the old plan had it (no VRP jump at the switch)
    np.testing.assert_allclose(rest.dcm.cop[0], plan.dcm.sample(3.4).cop, atol=1e-9)


def test_a_step_in_the_air_is_retimed_and_a_moved_landing_replans_the_rest_to_the_goal(session):
    goal = Pose2D(0.7, 0.0, 0.0)
    plan = session.plan_goal(goal, _state(), 0.0)
    step = plan.footsteps.steps[0]
    moved = FootPose(step.x + 0.08, step.y + 0.05, step.yaw)
    rest = session.handle(ReplanRequest(2.0, plan.plan_id, 0, _state(), swing_time_left=0.6, target=moved))
    first = rest.footsteps.steps[0]
    assert (first.x, first.y) == (moved.x, moved.y) and first.double_support_duration == 0.0
    assert first.single_support_duration == pytest.approx(0.6)
    assert rest.footsteps.steps[1].side != first.side                   # the other foot steps next
    left, right = rest.footsteps.final_feet()
    assert 0.5 * (left.x + right.x) == pytest.approx(goal.x, abs=1e-6)    # still ends at the goal
    assert 0.5 * (left.y + right.y) == pytest.approx(goal.y, abs=1e-6)


def test_stop_leaves_the_step_in_the_air_and_one_square_up_step(session):
    plan = session.plan_goal(Pose2D(1.4, 0.0, 0.0), _state(), 0.0)
    step = plan.footsteps.steps[0]
    stop = session.handle(ReplanRequest(2.0, plan.plan_id, 0, _state(), swing_time_left=0.5, stop=True))
    assert len(stop.footsteps.steps) == 2 and stop.footsteps.steps[0].pose == step.pose
    square = stop.footsteps.steps[1]
    assert square.side != step.side and square.x == pytest.approx(step.x) and abs(square.y - step.y) == pytest.approx(0.2)
    standing = session.handle(ReplanRequest(3.0, plan.plan_id, 0, _state(), stop=True))
    assert standing.footsteps.steps == ()                                 # feet already square: none


def test_a_stop_ends_after_its_square_up_steps_even_when_they_land_off_square(session):
    """Each landing of a stopping walk asks again with ``stop``: the stop plan's steps are kept, not
    squared up again (a foot lands 1-2 cm off, which would otherwise ask for one more step, forever)."""
    plan = session.plan_goal(Pose2D(1.4, 0.0, 0.0), _state(), 0.0)
    step = plan.footsteps.steps[0]
    stop = session.handle(ReplanRequest(2.0, plan.plan_id, 0, _state(), swing_time_left=0.5, stop=True))
    assert stop.stopping and len(stop.footsteps.steps) == 2
    off = FootPose(step.x - 0.016, step.y + 0.01, step.yaw + 0.03)
    feet = {"left": LEFT, "right": RIGHT, step.side: off}
    landed = session.handle(ReplanRequest(2.5, stop.plan_id, 1, _state(feet["left"], feet["right"]), stop=True))
    assert landed.footsteps.steps == stop.footsteps.steps[1:]             # only the square-up step is left
    square = landed.footsteps.steps[0]
    feet[square.side] = FootPose(square.x + 0.016, square.y - 0.01, square.yaw - 0.03)
    done = session.handle(ReplanRequest(4.0, landed.plan_id, 1, _state(feet["left"], feet["right"]), stop=True))
    assert done.footsteps.steps == () and done.stopping                   # done: the final transfer


@pytest.mark.parametrize("change, reason", [({"plan_id": 99}, "unknown_plan"), ({"next_step": 50}, "bad_step"),
                                            ({"stamp": -1.0}, "bad_time"), ({"stamp": float("nan")}, "bad_time")])
def test_bad_requests_are_refused_with_a_reason(session, change, reason):
    plan = session.plan_goal(Pose2D(0.7, 0.0, 0.0), _state(), 0.0)
    request = dataclasses.replace(ReplanRequest(1.0, plan.plan_id, 0, _state()), **change)
    with pytest.raises(PlannerSessionError) as err:
        session.handle(request)
    assert err.value.reason == reason
