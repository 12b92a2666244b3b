"""Walk behaviour (Sec. 4.2, Fig. 4) with a perfect-tracking stand-in robot: heel strike from the
sole F/T (early and late), replanning at every touchdown, toe-off, step adjustment, stop, rejection."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from thor_wbc.behavior import BehaviorConfig, BehaviorInput, Supervisor
from thor_wbc.references import DCM_FOLLOW_PLAN
from thor_wbc.estimation import CONTACT_NAMES
from thor_wbc.params import load_params
from thor_wbc.planning import DCMPlanner, FootstepPlanner, Pose2D
from thor_wbc.planning.session import MeasuredState, PlannerSession
from thor_wbc.robot import CONTACT_SITES, JOINT_NAMES

DT = 0.002
# sole corners relative to the sole centre (toe_outer, toe_inner, heel_outer, heel_inner), left foot
CORNERS = np.array([[0.125, 0.0625, 0.0], [0.125, -0.0625, 0.0], [-0.125, 0.0625, 0.0], [-0.125, -0.0625, 0.0]])


def _config(**walk) -> BehaviorConfig:
    p = copy.deepcopy(load_params("behavior"))
    p["walk"].update(walk)
    return BehaviorConfig.from_params(p)


class Biped:
    """Feet where the behaviour puts them, the DCM on its reference, the swing sole loaded once its
    reference reaches ``ground`` (a block: higher ground), or never (``ground`` None)."""

    def __init__(self, config: BehaviorConfig) -> None:
        self.t = 5.0
        self.feet = {"left": np.array([0.0, 0.1, 0.0]), "right": np.array([0.0, -0.1, 0.0])}
        self.sup = Supervisor(config)
        self.session = PlannerSession(FootstepPlanner(), DCMPlanner())
        self.dcm = np.array([0.0, 0.0, 0.9])
        self.force = np.array([290.0, 290.0])
        self.ground: float | None = 0.0
        self.q = np.zeros(len(JOINT_NAMES))
        self.q[[JOINT_NAMES.index(j) for j in ("l_knee_pitch", "r_knee_pitch")]] = 0.4
        self.dcm_offset = np.zeros(3)
        self.requests = []
        self.sup.start(self.input())

    def corners(self) -> np.ndarray:
        out = np.zeros((8, 3))
        for side, base in (("left", 0), ("right", 4)):
            c = CORNERS.copy()
            if side == "right":
                c[:, 1] *= -1.0
            out[base:base + 4] = self.feet[side] + c
        return out

    def input(self) -> BehaviorInput:
        return BehaviorInput(self.t, True, self.dcm + self.dcm_offset, 0.0, self.force.copy(), self.corners(),
                             np.array([0.0, 0.0, 0.0, 1.0]), self.q.copy(), com=self.dcm.copy())

    def walk_to(self, x: float, y: float, yaw: float = 0.0):
        from thor_wbc.planning import FootPose
        state = MeasuredState(FootPose(*self.feet["left"][:2], 0.0), FootPose(*self.feet["right"][:2], 0.0),
                              self.dcm.copy(), self.dcm.copy())
        plan = self.session.plan_goal(Pose2D(x, y, yaw), state, self.t)
        self.sup.on_plan(plan)
        return plan

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / DT))):
            self.t += DT
            self.sup.step(self.input())
            for req in self.sup.take_replan_requests():
                self.requests.append(req)
                self.sup.on_plan(self.session.handle(req))
            refs = self.sup.refs
            if refs.dcm_mode == DCM_FOLLOW_PLAN:
                self.dcm = self.session.plan(refs.plan_id).dcm.sample(self.t).xi
            if refs.swing_side:
                p = refs.swing_position.sample(self.t)[0]
                side = refs.swing_side
                down = self.ground is not None and p[2] <= self.ground
                self.feet[side] = np.array([p[0], p[1], min(max(p[2], self.ground or -1.0), 1.0)])
                self.force[0 if side == "left" else 1] = 300.0 if down else -5.0

    def run_until(self, state: str, timeout: float) -> bool:
        for _ in range(int(round(timeout / DT))):
            if self.sup.state == state:
                return True
            self.run(DT)
        return self.sup.state == state


def test_a_goal_is_walked_step_by_step_with_heel_strike_and_a_replan_at_every_touchdown():
    robot = Biped(_config(toe_off=False))
    robot.run(0.5)
    plan = robot.walk_to(0.7, 0.0)
    n = len(plan.footsteps.steps)
    robot.run(0.01)
    assert robot.sup.active.name == "walk" and robot.requests[0].next_step == 0      # replanned from the state now
    refs = robot.sup.refs
    assert refs.dcm_mode == DCM_FOLLOW_PLAN and refs.plan_id > plan.plan_id
    states = []
    for _ in range(int(plan.footsteps.duration / 0.05) + 200):
        robot.run(0.05)
        states.append(robot.sup.state)
        if robot.sup.active.name == "stand":
            break
    walk = robot.sup.walk
    assert robot.sup.state == "double_support" and robot.sup.active.name == "stand" and robot.sup.status.ok
    assert len(walk.landings) == n and "walk done" in robot.sup.status.message
    assert [r.next_step for r in robot.requests] == [0] + [1] * n                 # one replan per heel strike
    for target, landed in walk.landings:
        assert abs(target.x - landed.x) < 1e-3 and abs(target.y - landed.y) < 1e-3
    assert {"swing_left", "swing_right", "double_support", "final_transfer"} <= set(states)
    centre = 0.5 * (robot.feet["left"] + robot.feet["right"])
    assert centre[0] == pytest.approx(0.7, abs=1e-3) and centre[1] == pytest.approx(0.0, abs=1e-3)
    assert f"walk done: {n} steps, stance centre 0.0 cm" in robot.sup.status.message
    robot.run(1.0)
    second = robot.walk_to(0.7, 0.3)                                       # a second walk counts its own steps
    for _ in range(int(second.footsteps.duration / 0.05) + 200):
        robot.run(0.05)
        if robot.sup.active.name == "stand" and robot.sup.walks == 2:
            break
    assert robot.sup.walks == 2 and f"walk done: {len(walk.landings)} steps" in robot.sup.status.message
    assert len(walk.landings) == len(second.footsteps.steps), "the second walk's landings only"


def test_touchdown_comes_from_the_sole_load_early_on_a_block_and_late_below_the_plan():
    robot = Biped(_config(toe_off=False))
    robot.run(0.5)
    plan = robot.walk_to(0.7, 0.0)
    step = plan.footsteps.steps[0]
    assert robot.run_until(f"swing_{step.side}", 5.0)
    lift = robot.t
    robot.ground = 0.03                                   # a 3 cm block under the swing foot's path
    assert robot.run_until("double_support", 5.0)
    early = robot.t - lift
    assert early < step.single_support_duration - 0.1, "heel strike from the load, not a timer"
    assert robot.sup.walk.landings[-1][1].z == pytest.approx(0.03, abs=1e-6)
    robot.ground = -0.03                                  # the next foothold is 3 cm lower than planned
    nxt = robot.sup.walk.plan.footsteps.steps[0]
    assert robot.run_until(f"swing_{nxt.side}", 5.0)
    lift = robot.t
    assert robot.run_until("double_support", 5.0)
    assert robot.t - lift > nxt.single_support_duration, "the swing foot was lowered further until it landed"
    robot.ground = None                                   # no ground at all: safe mode, with the reason
    nxt = robot.sup.walk.plan.footsteps.steps[0]
    assert robot.run_until(f"swing_{nxt.side}", 5.0)
    assert robot.run_until("safe", nxt.single_support_duration + 3.0)
    assert "no touchdown" in robot.sup.status.message and robot.sup.refs.safe


def test_stop_squares_the_feet_up_at_the_next_landing():
    robot = Biped(_config(toe_off=False))
    robot.run(0.5)
    plan = robot.walk_to(1.4, 0.0)
    step = plan.footsteps.steps[0]
    assert robot.run_until(f"swing_{step.side}", 5.0)
    assert robot.sup.request("stop").accepted
    robot.run(10.0)
    assert robot.sup.active.name == "stand" and robot.sup.state == "double_support"
    assert len(robot.sup.walk.landings) == 2                                      # the step in the air + square-up
    assert abs(robot.feet["left"][0] - robot.feet["right"][0]) < 1e-3


def _in_second_swing():
    """A walk to (1.05, 0) without toe-off, 0.3 s into the second step's swing: (robot, that step)."""
    robot = Biped(_config(toe_off=False))
    robot.run(0.5)
    step = robot.walk_to(1.05, 0.0).footsteps.steps[1]
    assert robot.run_until(f"swing_{step.side}", 10.0)
    robot.run(0.3)
    return robot, step


def test_a_push_in_single_support_moves_the_landing_point_and_the_walk_still_ends_at_the_goal():
    robot, step = _in_second_swing()
    robot.dcm_offset = np.array([0.0, -0.05, 0.0])                             # pushed sideways
    robot.run(0.02)
    walk = robot.sup.walk
    assert walk.adjustments == 1 and "landing point moved" in robot.sup.status.message
    robot.dcm_offset[:] = 0.0
    for _ in range(400):
        robot.run(0.1)
        if robot.sup.active.name == "stand":
            break
    target, landed = walk.landings[1]
    assert target.y < step.y - 0.02, "the landing point moved towards the push"
    centre = 0.5 * (robot.feet["left"] + robot.feet["right"])
    assert centre[0] == pytest.approx(1.05, abs=1e-3) and centre[1] == pytest.approx(0.0, abs=1e-3)


def test_toe_off_when_the_trailing_knee_reaches_its_soft_limit():
    robot = Biped(_config(toe_off=True))
    robot.run(0.5)
    plan = robot.walk_to(0.7, 0.0)
    second = plan.footsteps.steps[1]
    assert robot.run_until("double_support", 1.0)
    first = plan.footsteps.steps[0]
    assert robot.run_until(f"swing_{first.side}", 5.0) and robot.run_until("double_support", 5.0)
    robot.q[JOINT_NAMES.index(f"{second.side[0]}_knee_pitch")] = 0.02              # trailing knee straight
    robot.run(0.01)
    assert robot.sup.state == "double_support", "no toe-off while the trailing heel carries the weight"
    robot.run(0.5 * second.double_support_duration)                          # toe_off_min_fraction 0.5
    refs = robot.sup.refs
    assert robot.sup.state == f"toe_off_{second.side}" and refs.toe_off_side == second.side
    assert {c for c in refs.contacts if c in CONTACT_SITES[second.side]} == \
        {c for c in CONTACT_SITES[second.side] if "_toe_" in c}
    assert robot.run_until(f"swing_{second.side}", 5.0) and not robot.sup.refs.toe_off_side


def test_a_goal_while_not_standing_still_is_rejected_with_the_reason_and_nothing_moves():
    robot = Biped(_config())
    robot.run(2.0)
    assert robot.sup.request("stand_left").accepted
    robot.run(0.2)
    before = robot.sup.refs
    robot.walk_to(0.5, 0.0)
    robot.run(DT)
    assert robot.sup.active.name == "stand" and "rejected walk" in robot.sup.status.message
    assert "not standing still" in robot.sup.status.message
    assert robot.sup.refs.contacts == before.contacts and robot.sup.refs.dcm_mode == before.dcm_mode
    assert not robot.requests
    assert not robot.sup.request("walk").accepted                                  # the plan was dropped


def test_walk_requests_without_auto_walk_and_an_unknown_stop():
    robot = Biped(_config(walk_on_plan=False))
    robot.run(0.5)
    robot.walk_to(0.5, 0.0)
    robot.run(0.1)
    assert robot.sup.active.name == "stand", "walk_on_plan false: the plan waits for the walk request"
    assert robot.sup.request("walk").accepted
    robot.run(0.01)
    assert robot.sup.active.name == "walk" and CONTACT_NAMES == robot.sup.refs.contacts


def test_a_dcm_error_the_stance_sole_can_take_back_moves_no_landing_point():
    """Only the error beyond the CoP's reach on the stance sole (adjust_cop_*) grows to touchdown:
    6 cm ahead (reach 8 cm) moves nothing, 6 cm sideways (2 cm past the 4 cm lateral reach) does."""
    robot, _ = _in_second_swing()
    robot.dcm_offset = np.array([0.06, 0.0, 0.0])                               # ahead, within the sole
    robot.run(0.2)
    assert robot.sup.walk.adjustments == 0, robot.sup.status.message
    robot.dcm_offset = np.array([0.0, -0.06, 0.0])                              # 2 cm past the lateral reach
    robot.run(0.02)
    assert robot.sup.walk.adjustments == 1 and "landing point moved" in robot.sup.status.message


def test_a_foothold_on_the_stance_soles_plane_extended():
    """Slopes go on as under the stance foot: height and tilt of the landing from the stance sole."""
    import math

    from thor_wbc.behavior.geometry import on_stance_plane
    from thor_wbc.robot import CONTACT_NAMES
    from thor_wbc.trajectories import quat_to_matrix

    slope = math.radians(5.0)                                   # rising along +x
    corners = np.array([[0.125 if "toe" in n else -0.125, 0.03 if "inner" in n else 0.09, 0.0] for n in CONTACT_NAMES])
    corners[4:, 1] *= -1.0
    corners[:, 2] = corners[:, 0] * math.tan(slope)
    z, quat = on_stance_plane(corners, "right", 0.3, 0.1, 0.0, max_tilt=0.2)
    assert z == pytest.approx(0.3 * math.tan(slope), abs=1e-9)
    R = quat_to_matrix(quat)
    assert R[:, 2] @ np.array([-math.sin(slope), 0.0, math.cos(slope)]) == pytest.approx(1.0, abs=1e-9)
    assert math.atan2(R[1, 0], R[0, 0]) == pytest.approx(0.0, abs=1e-9), "heading unchanged"
    z, quat = on_stance_plane(corners, "right", 0.3, 0.1, 0.0, max_tilt=math.radians(2.0))
    assert math.acos(quat_to_matrix(quat)[2, 2]) == pytest.approx(math.radians(2.0), abs=1e-9), "tilt limited"
