"""Bad input at every entry point of docs/interfaces.md (issue 23).

* A registry names, for every service, action and external command topic of the contract, the
  tests that feed it bad input (NaN, infinities, out-of-range values, wrong frames, wrong lengths,
  unknown names) and check it is refused with a reason and nothing moves; a new entry point
  without a case fails :func:`test_every_entry_point_has_a_bad_input_case`.
* Property-based tests (hypothesis) drive the validators behind them with arbitrary values: each
  either accepts a value that is finite and in range, or refuses it with a reason, never raises
  anything else.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from thor_wbc.operator import GoalError, check_target
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros.interfaces import NODES
from sim_bridge.actuation import CommandDecoder, CommandError

TESTS = Path(__file__).resolve().parents[1]

# entry point → the tests (file::function) that feed it bad input; "no fields" for a Trigger
BAD_INPUT_CASES: dict[str, tuple[str, ...]] = {
    "/sim/push": ("sim/test_sim_core.py::test_invalid_pushes_are_rejected_with_a_reason",),
    "/sim/set_terrain": ("sim/test_sim_core.py::test_invalid_terrains_are_rejected",
                         "sim/test_sim_terrain.py::test_invalid_terrain_settings_are_rejected"),
    "/sim/reset": ("no fields",),
    "/sim/run_until": ("ros/test_sim_node.py::test_lockstep_gated_runs_only_up_to_run_until",),
    "/state_estimator/reset": ("no fields",),
    "/goal_pose": ("ros/test_planning_node.py::test_planner_node_plans_a_goal_and_rejects_bad_ones",
                   "unit/test_bad_input_properties.py::test_any_goal_is_checked_or_refused_with_a_reason"),
    "/planner/replan": ("no fields",),
    "/planner/plan_goal": ("ros/test_planning_node.py::test_planner_node_plans_a_goal_and_rejects_bad_ones",),
    "/operator/hand_target/left": (
        "unit/test_behavior_hands.py::test_bad_hand_targets_are_refused_with_the_reason_and_change_nothing",),
    "/operator/hand_target/right": (
        "unit/test_behavior_hands.py::test_bad_hand_targets_are_refused_with_the_reason_and_change_nothing",),
    "/behavior/set": ("unit/test_bad_input_properties.py::test_unknown_behaviour_requests_are_refused",),
    "/walk_to": ("ros/test_operator.py::test_walk_to_rejects_bad_goals_walks_cancels_and_preempts",
                 "unit/test_operator_core.py::test_bad_targets_say_why"),
    "/follow_waypoints": ("ros/test_operator.py::test_the_cli_rejects_a_bad_waypoints_file",
                          "unit/test_operator_core.py::test_bad_targets_say_why"),
    "/joint_command": ("sim/test_sim_core.py::test_malformed_commands_are_rejected",
                       "unit/test_bad_input_properties.py::test_any_joint_command_is_decoded_or_refused_with_a_reason"),
}


def entry_points() -> set[str]:
    """Every service and action of the contract, and every topic a node takes that no node of the
    stack publishes (an operator's or a driver's), plus the drives' command topic."""
    published = {t.name for n in NODES.values() for t in n.publishes}
    out = {"/joint_command"}
    for n in NODES.values():
        out |= {s.name for s in (*n.services, *n.actions)}
        out |= {t.name for t in n.subscribes if t.name not in published}
    return out


def test_every_entry_point_has_a_bad_input_case():
    missing = sorted(entry_points() - set(BAD_INPUT_CASES))
    assert not missing, f"entry points without a bad-input test (add one to BAD_INPUT_CASES): {missing}"
    stale = sorted(set(BAD_INPUT_CASES) - entry_points())
    assert not stale, f"BAD_INPUT_CASES names entry points the contract no longer has: {stale}"
    for entry, cases in BAD_INPUT_CASES.items():
        for case in cases:
            if case == "no fields":
                continue
            path, name = case.split("::")
            text = (TESTS / path).read_text()
            assert re.search(rf"^def {name}\(", text, re.M), f"{entry}: {case} does not exist"


finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=300, deadline=None)
@given(frame=st.sampled_from(["world", "", "map", "pelvis", "World"]), x=finite_or_not, y=finite_or_not,
       q=st.tuples(finite_or_not, finite_or_not, finite_or_not, finite_or_not),
       step_duration=finite_or_not, stride=finite_or_not)
def test_any_goal_is_checked_or_refused_with_a_reason(frame, x, y, q, step_duration, stride):
    try:
        check_target(frame, x, y, q, step_duration, stride)
    except GoalError as exc:
        assert str(exc)
        return
    assert frame in ("world", "") and all(math.isfinite(v) for v in (x, y, *q, step_duration, stride))
    assert abs(math.sqrt(sum(v * v for v in q)) - 1.0) < 1e-3 and step_duration >= 0 and stride >= 0


N = len(JOINT_NAMES)
arrays = st.one_of(st.just([]), st.lists(finite_or_not, min_size=N, max_size=N),
                   st.lists(finite_or_not, min_size=0, max_size=N + 3))


@settings(max_examples=300, deadline=None)
@given(mode=st.integers(-1, 5), names=st.one_of(st.just(list(JOINT_NAMES)), st.permutations(list(JOINT_NAMES)),
                                                 st.lists(st.sampled_from([*JOINT_NAMES, "tail"]), max_size=N + 2)),
       effort=arrays, velocity=arrays, position=arrays, stiffness=arrays, damping=arrays)
def test_any_joint_command_is_decoded_or_refused_with_a_reason(mode, names, effort, velocity, position, stiffness,
                                                               damping):
    decoder = CommandDecoder(tuple(JOINT_NAMES))
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            cmd = decoder.decode(mode, names, effort, velocity, position, stiffness, damping, 0)
    except CommandError as exc:
        assert str(exc)
        return
    assert sorted(names) == sorted(JOINT_NAMES) and mode in (0, 1, 2)
    for field in (cmd.effort, cmd.velocity, cmd.position, cmd.stiffness, cmd.damping):
        assert field.shape == (N,) and np.all(np.isfinite(field))
    assert np.all(cmd.stiffness >= 0) and np.all(cmd.damping >= 0)


def test_unknown_behaviour_requests_are_refused():
    from test_behavior_hands import _standing

    from thor_wbc.behavior.supervisor import REQUESTS
    from thor_wbc.dynamics.model import RobotDynamics

    beh, _ = _standing(RobotDynamics.from_mjcf())
    before = beh.refs
    for name in ("", "walk_fast", "STAND_DOUBLE", "stand_double ", "x" * 10000, "\x00"):
        assert name not in REQUESTS
        r = beh.request(name)
        assert not r.accepted and "unknown behaviour" in r.reason and beh.refs is before, (name, r)
