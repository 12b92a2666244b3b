"""Footstep planner: footholds, limits, square-up, timing, rejected goals."""
import dataclasses
import math

import numpy as np
import pytest

from thor_wbc.planning import (CircleRegion, FootstepParams, FootstepPlanError, FootstepPlanner,
                               RectangleRegion)

P = FootstepParams.load()
LEFT, RIGHT = (0.0, 0.5 * P.step_width, 0.0), (0.0, -0.5 * P.step_width, 0.0)


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def _check_limits(plan, params=P):
    feet = {"left": plan.left_start, "right": plan.right_start}
    sides = []
    for s in plan.steps:
        st = feet["right" if s.side == "left" else "left"]
        c, sn = math.cos(st.yaw), math.sin(st.yaw)
        dx, dy = c * (s.x - st.x) + sn * (s.y - st.y), -sn * (s.x - st.x) + c * (s.y - st.y)
        lateral = dy if s.side == "left" else -dy
        tol = 1e-6
        assert params.min_step_width - tol <= lateral <= params.max_step_width + tol
        assert -params.max_step_length_back - tol <= dx <= params.max_step_length + tol
        assert abs(_wrap(s.yaw - st.yaw)) <= params.max_step_yaw + 1e-6
        feet[s.side] = s.pose
        sides.append(s.side)
    assert all(a != b for a, b in zip(sides, sides[1:])), "feet must alternate"


def _check_squared(plan, goal):
    left, right = plan.final_feet()
    x, y, yaw = goal
    assert 0.5 * (left.x + right.x) == pytest.approx(x, abs=1e-9)
    assert 0.5 * (left.y + right.y) == pytest.approx(y, abs=1e-9)
    assert _wrap(left.yaw - yaw) == pytest.approx(0, abs=1e-9)
    assert _wrap(right.yaw - yaw) == pytest.approx(0, abs=1e-9)
    # left foot at +step_width/2 along the goal's y axis
    lat = -math.sin(yaw) * (left.x - right.x) + math.cos(yaw) * (left.y - right.y)
    assert lat == pytest.approx(P.step_width, abs=1e-9)


@pytest.mark.parametrize("goal", [(1.0, 0.0, 0.0), (0.0, 0.3, 0.0), (0.0, -0.3, 0.0), (0.0, 0.0, 1.2),
                                  (0.0, 0.0, -2.5), (0.5, 0.2, 0.6), (2.0, 1.0, -0.5), (-0.3, 0.0, 0.0),
                                  (-2.0, 0.5, 3.0)])
def test_reaches_goal_within_limits(goal):
    plan = FootstepPlanner(P).plan(goal, LEFT, RIGHT)
    _check_limits(plan)
    _check_squared(plan, goal)


def test_straight_walk_uses_max_stride_and_paper_timing():
    plan = FootstepPlanner(P).plan((1.0, 0.0, 0.0), LEFT, RIGHT)
    assert len(plan.steps) == math.ceil(1.0 / P.max_step_length) + 1       # + square-up
    xs = [s.x for s in plan.steps]
    assert np.all(np.diff(xs) >= -1e-12)
    s0 = plan.steps[0]
    assert s0.double_support_duration == pytest.approx(0.375 * 3.5)
    assert s0.single_support_duration == pytest.approx(0.625 * 3.5)
    assert s0.swing_apex_height == pytest.approx(0.09)
    phases = plan.phases()
    assert [p.kind for p in phases[:3]] == ["double", "single", "double"]
    assert phases[-1].stance_side is None and phases[-1].duration == P.final_double_support_duration
    assert plan.duration == pytest.approx(len(plan.steps) * 3.5 + P.final_double_support_duration)


def test_side_and_turn_open_with_the_leading_foot():
    fp = FootstepPlanner(P)
    assert fp.plan((0.0, 0.2, 0.0), LEFT, RIGHT).steps[0].side == "left"
    assert fp.plan((0.0, -0.2, 0.0), LEFT, RIGHT).steps[0].side == "right"
    assert fp.plan((0.0, 0.0, 0.8), LEFT, RIGHT).steps[0].side == "left"
    assert fp.plan((0.0, 0.0, -0.8), LEFT, RIGHT).steps[0].side == "right"


@pytest.mark.parametrize("drift", [-0.005, 0.005])
def test_a_few_mm_of_drift_do_not_pick_the_leading_foot_of_a_straight_walk(drift):
    """A goal straight ahead from a stance estimated a few mm aside still opens with the default foot."""
    left, right = (0.0, LEFT[1] + drift, 0.002), (0.0, RIGHT[1] + drift, 0.002)
    assert FootstepPlanner(P).plan((1.0, 0.0, 0.0), left, right).steps[0].side == P.first_swing_side


def test_far_goal_turns_towards_it_first():
    plan = FootstepPlanner(P).plan((0.0, 2.0, 0.0), LEFT, RIGHT)
    yaws = [s.yaw for s in plan.steps]
    assert max(yaws) == pytest.approx(math.pi / 2, abs=1e-9)          # walks facing the goal
    _check_squared(plan, (0.0, 2.0, 0.0))


def test_no_motion_needed_gives_no_steps_and_squares_up_otherwise():
    fp = FootstepPlanner(P)
    assert fp.plan((0.0, 0.0, 0.0), LEFT, RIGHT).steps == ()
    staggered = fp.plan((0.05, 0.0, 0.0), (0.1, 0.1, 0.0), (0.0, -0.1, 0.0))
    _check_limits(staggered)
    _check_squared(staggered, (0.05, 0.0, 0.0))


def test_terrain_heights_on_footholds():
    plan = FootstepPlanner(P).plan((0.6, 0.0, 0.0), LEFT, RIGHT, terrain=lambda x, y: 0.1 if x > 0.25 else 0.0)
    assert {round(s.z, 6) for s in plan.steps} == {0.0, 0.1}
    assert all(s.z == (0.1 if s.x > 0.25 else 0.0) for s in plan.steps)


@pytest.mark.parametrize("goal, reason", [
    ((float("nan"), 0.0, 0.0), "non_finite"), ((0.0, float("inf"), 0.0), "non_finite"),
    ((0.0, 0.0, float("nan")), "non_finite"), ((5.1, 0.0, 0.0), "too_far"),
    ((1.0, 0.0, 0.0, 0.0), "non_finite"),
])
def test_bad_goals_rejected_with_reason(goal, reason):
    with pytest.raises(FootstepPlanError) as err:
        FootstepPlanner(P).plan(goal, LEFT, RIGHT)
    assert err.value.reason == reason


def test_obstacles():
    fp = FootstepPlanner(P)
    with pytest.raises(FootstepPlanError) as err:
        fp.plan((1.0, 0.0, 0.0), LEFT, RIGHT, obstacles=[CircleRegion(1.0, 0.05, 0.1)])
    assert err.value.reason == "goal_in_obstacle"
    with pytest.raises(FootstepPlanError) as err:
        fp.plan((1.0, 0.0, 0.0), LEFT, RIGHT, obstacles=[RectangleRegion(1.0, 0.0, 0.3, 0.2, 0.05)])
    assert err.value.reason == "goal_in_obstacle"
    with pytest.raises(FootstepPlanError) as err:      # goal clear, a left foothold is not
        fp.plan((1.0, 0.0, 0.0), LEFT, RIGHT, obstacles=[RectangleRegion(0.5, 0.15, 0.0, 0.1, 0.05)])
    assert err.value.reason == "foothold_in_obstacle"
    with pytest.raises(FootstepPlanError) as err:
        fp.plan((1.0, 0.0, 0.0), LEFT, RIGHT, obstacles=[CircleRegion(0.667, -0.2, 0.05)])
    assert err.value.reason == "foothold_in_obstacle"
    # clear of the path: plans
    plan = fp.plan((1.0, 0.0, 0.0), LEFT, RIGHT, obstacles=[CircleRegion(0.5, 0.6, 0.2),
                                                             RectangleRegion(0.5, -0.6, 0.5, 0.3, 0.3)])
    assert len(plan.steps) > 0


def test_bad_start_and_unreachable():
    fp = FootstepPlanner(P)
    for left, right in [((0.0, -0.1, 0.0), (0.0, 0.1, 0.0)),          # crossed
                        ((0.0, 0.5, 0.0), (0.0, -0.5, 0.0)),          # too wide
                        ((0.0, 0.1, float("nan")), RIGHT)]:
        with pytest.raises(FootstepPlanError) as err:
            fp.plan((0.5, 0.0, 0.0), left, right)
        assert err.value.reason == "bad_start"
    few = FootstepPlanner(dataclasses.replace(P, max_steps=5))
    with pytest.raises(FootstepPlanError) as err:
        few.plan((2.0, 0.0, 0.0), LEFT, RIGHT)
    assert err.value.reason == "unreachable"
