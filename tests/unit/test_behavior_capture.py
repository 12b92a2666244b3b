"""Capture steps: geometry (thor_wbc.behavior.capture), the state machine and the free-DCM mode of
the controller (the closed-loop push is in tests/sim/test_capture_closed_loop.py)."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from thor_wbc.behavior import BehaviorConfig, BehaviorInput, Supervisor, foot_pose
from thor_wbc.behavior.capture import (CaptureConfig, nearest_support_point, predicted_dcm, stance_vrp,
                                       step_target, support_distance)
from thor_wbc.controller.controller import WholeBodyController
from thor_wbc.references import DCM_FREE, DCM_HOLD, TaskReferences
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.estimation import CONTACT_NAMES
from thor_wbc.params import load_params
from thor_wbc.robot import CONTACT_SITES
from thor_wbc.trajectories import MinJerkTrajectory

from test_behavior_stand import started
from test_controller_core import references, standing_estimate

SQUARE = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
CAPTURE = CaptureConfig(in_single_support=True, in_double_support=True, trigger_margin_double=0.06, trigger_margin_single=0.02, swing_duration=0.35, step_height=0.06, lift_fraction=0.3, com_drop=0.06,
                        reach=0.45, min_width=0.18, vrp_margin_along=0.04, vrp_margin_across=0.03,
                        touchdown_fraction=0.9, replan_window=0.04, landing_offset=0.05, max_steps=6)
DT = 0.002


def test_support_distance_is_negative_inside_zero_on_the_edge_and_the_distance_outside():
    assert support_distance(SQUARE, [0.0, 0.0]) == pytest.approx(-0.1)
    assert support_distance(SQUARE, [0.1, 0.05]) == pytest.approx(0.0, abs=1e-12)
    assert support_distance(SQUARE, [0.25, 0.0]) == pytest.approx(0.15)


def test_nearest_support_point_lies_on_the_edge_moved_inwards_by_the_margin():
    np.testing.assert_allclose(nearest_support_point(SQUARE, [0.0, 0.02], 0.03), [0.0, 0.02])   # deep inside
    np.testing.assert_allclose(nearest_support_point(SQUARE, [0.3, 0.0], 0.0), [0.1, 0.0], atol=1e-12)
    p = nearest_support_point(SQUARE, [0.3, 0.0], 0.03)
    assert p[0] == pytest.approx(0.07) and p[1] == pytest.approx(0.0, abs=1e-12)


def test_predicted_dcm_diverges_exponentially_from_the_vrp():
    xi = predicted_dcm(np.array([0.1, 0.0, 0.9]), np.array([0.05, 0.0, 0.0]), 3.0, 0.4)
    assert xi[0] == pytest.approx(0.05 + 0.05 * math.exp(1.2)) and xi[1] == 0.0 and xi[2] == 0.9


def test_stance_vrp_is_the_sole_point_nearest_the_dcm_inside_the_margins():
    centre = np.array([0.0, 0.1, 0.0])
    r = stance_vrp(np.array([0.5, -0.3, 0.9]), centre, 0.0, 0.125, 0.0625, CAPTURE)
    np.testing.assert_allclose(r, [0.125 - 0.04, 0.1 - (0.0625 - 0.03), 0.0])


def test_step_target_keeps_to_the_reach_and_never_crosses_the_stance_foot():
    stance = np.array([0.0, 0.1, 0.0])
    far = step_target(np.array([1.0, -0.1, 0.9]), stance, 0.0, "right", CAPTURE)
    assert np.linalg.norm(far[:2] - stance[:2]) == pytest.approx(CAPTURE.reach) and far[2] == 0.0
    crossing = step_target(np.array([0.0, 0.3, 0.9]), stance, 0.0, "right", CAPTURE)   # beyond the stance foot
    assert crossing[1] == pytest.approx(0.1 - CAPTURE.min_width)
    rotated = step_target(np.array([0.0, 0.3, 0.9]), stance, math.pi / 2, "right", CAPTURE)
    assert rotated[0] == pytest.approx(CAPTURE.min_width)          # "right" of a foot facing +y is +x


# ---------------------------------------------------------------------------------- state machine
@pytest.fixture(scope="module")
def corners() -> np.ndarray:
    dyn = RobotDynamics.from_mjcf()
    dyn.update(dyn.q_nominal, np.zeros(dyn.nv))
    return np.array([dyn.position(c) for c in CONTACT_NAMES])


def _input(t: float, dcm, force, corners) -> BehaviorInput:
    return BehaviorInput(t, True, np.asarray(dcm, dtype=float), 0.0, np.asarray(force, dtype=float), corners,
                         np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(30))


def _behavior(**capture) -> Supervisor:
    params = copy.deepcopy(load_params("behavior"))
    params["capture"].update(capture)
    return Supervisor(BehaviorConfig.from_params(params))


def test_a_dcm_outside_the_support_starts_a_capture_step_that_ends_in_double_support(corners):
    beh = _behavior(in_double_support=True)
    t = 10.0
    centre = corners[:, :2].mean(axis=0)
    beh.start(_input(t, np.r_[centre, 0.9], [290.0, 290.0], corners))
    # a push forward: DCM 0.03 m beyond the trigger margin ahead of the toes
    toe = corners[:, 0].max()
    dcm = np.array([toe + beh.config.capture.trigger_margin_double + 0.03, centre[1], 0.9])
    refs = beh.step(_input(t + DT, dcm, [290.0, 290.0], corners))
    assert beh.state.startswith("capture_step_") and beh.capture_steps == 1, beh.status.message
    swing = refs.swing_side
    stance = "left" if swing == "right" else "right"
    assert refs.contacts == CONTACT_SITES[stance] and refs.dcm_mode == DCM_FREE
    target = refs.swing_position.final + np.array([0.0, 0.0, beh.config.touchdown_depth])
    start, _ = foot_pose(corners, swing)
    stance_centre, _ = foot_pose(corners, stance)
    assert target[0] > toe + 0.1 and np.linalg.norm(target[:2] - stance_centre[:2]) <= beh.config.capture.reach + 1e-9
    # the VRP reference sits on the stance sole, at the lowered DCM height
    assert abs(refs.dcm.final[1] - stance_centre[1]) < 0.0625 and abs(refs.dcm.final[0] - stance_centre[0]) < 0.125
    assert refs.dcm.final[2] == pytest.approx(0.9 - beh.config.capture.com_drop)
    # no touchdown accepted before touchdown_fraction of the swing, even with force on the sole
    cap = beh.config.capture
    beh.step(_input(t + 2 * DT, dcm, [580.0, 580.0], corners))
    assert beh.state == f"capture_step_{swing}"
    # the re-plan after the lift, then touchdown on the target: contacts back, DCM moves to the new centre
    landed = corners.copy()
    idx = [CONTACT_NAMES.index(c) for c in CONTACT_SITES[swing]]
    landed[idx] += target - start
    unloaded = [-5.0, 580.0] if swing == "left" else [580.0, -5.0]
    n = int(round(cap.swing_duration / DT))
    for k in range(2, n + 1):
        beh.step(_input(t + (k + 1) * DT, dcm + [0.1 * k / n, 0.0, 0.0], unloaded, corners))
    assert beh.state == f"capture_step_{swing}" and beh.refs.revision >= 3       # re-planned after the lift
    beh.step(_input(t + (n + 2) * DT, np.r_[landed[:, :2].mean(axis=0), 0.9], [300.0, 280.0], landed))
    assert beh.state == "shifting_to_center" and beh.refs.dcm_mode == DCM_HOLD
    assert beh.refs.contacts == CONTACT_NAMES and beh.refs.swing_side == ""
    np.testing.assert_allclose(beh.refs.dcm.final[:2], landed[:, :2].mean(axis=0), atol=1e-9)


def _swing_and_land(beh: Supervisor, t: float, dcm, corners) -> tuple[float, np.ndarray]:
    """Fly the capture step in progress with the DCM at ``dcm``; land the swing sole on its final
    target. Returns the time and the sole corners after touchdown."""
    swing, cap = beh.refs.swing_side, beh.config.capture
    unloaded = [-5.0, 580.0] if swing == "left" else [580.0, -5.0]
    n = int(round(cap.swing_duration / DT))
    for _ in range(n):
        t += DT
        beh.step(_input(t, dcm, unloaded, corners))
    target = beh.refs.swing_position.final + np.array([0.0, 0.0, beh.config.touchdown_depth])
    start, _ = foot_pose(corners, swing)
    landed = corners.copy()
    landed[[CONTACT_NAMES.index(c) for c in CONTACT_SITES[swing]]] += target - start
    t += DT
    beh.step(_input(t, dcm, [300.0, 280.0], landed))
    return t, landed


def test_a_run_of_capture_steps_that_never_catches_the_dcm_ends_in_safe_mode(corners):
    """The DCM always 0.1 m ahead of the support: after ``max_steps`` steps the behaviour gives up
    (safe mode, with the reason) instead of stepping on while the robot falls."""
    beh = _behavior(in_double_support=True, max_steps=2)
    t, feet = 10.0, corners
    beh.start(_input(t, np.r_[corners[:, :2].mean(axis=0), 0.9], [290.0, 290.0], feet))
    for step in (1, 2):
        dcm = np.array([feet[:, 0].max() + 0.1, feet[:, 1].mean(), 0.9])
        t += DT
        beh.step(_input(t, dcm, [290.0, 290.0], feet))
        assert beh.state.startswith("capture_step_") and beh.capture_steps == step, beh.status
        t, feet = _swing_and_land(beh, t, dcm, feet)
        assert beh.state == "shifting_to_center", beh.status
    dcm = np.array([feet[:, 0].max() + 0.1, feet[:, 1].mean(), 0.9])
    t += DT
    beh.step(_input(t, dcm, [290.0, 290.0], feet))
    assert beh.state == "safe" and beh.refs.safe and beh.capture_steps == 2, beh.status
    assert "2 capture steps in a row" in beh.status.message and not beh.status.ok


def test_standing_settled_between_pushes_starts_a_new_run_of_capture_steps(corners):
    beh = _behavior(in_double_support=True, max_steps=1)
    t, feet = 10.0, corners
    beh.start(_input(t, np.r_[corners[:, :2].mean(axis=0), 0.9], [290.0, 290.0], feet))
    for push in (1, 2):
        dcm = np.array([feet[:, 0].max() + 0.1, feet[:, 1].mean(), 0.9])
        t += DT
        beh.step(_input(t, dcm, [290.0, 290.0], feet))
        assert beh.state.startswith("capture_step_") and beh.capture_steps == push, beh.status
        t, feet = _swing_and_land(beh, t, dcm, feet)
        while beh.state == "shifting_to_center" and t < 30.0:     # the DCM follows its reference
            t += DT
            beh.step(_input(t, beh.refs.dcm.sample(t)[0], [290.0, 290.0], feet))
        assert beh.state == "double_support", beh.status


def test_no_capture_step_inside_the_margin_when_disabled_or_when_no_step_would_help(corners):
    centre = corners[:, :2].mean(axis=0)
    toe, right_edge = corners[:, 0].max(), corners[:, 1].min()
    margin = BehaviorConfig.from_params().capture.trigger_margin_double
    cases = ((True, [toe + margin - 0.01, centre[1]], False),          # within the trigger margin
             (False, [toe + margin + 0.03, centre[1]], False),         # disabled
             (True, [toe + margin + 0.03, centre[1]], True),
             # sideways from double support: standing on the far foot would only speed the DCM up
             (True, [centre[0], right_edge - margin - 0.03], False))
    for enabled, dcm_xy, stepped in cases:
        beh = _behavior(in_double_support=enabled)
        beh.start(_input(10.0, np.r_[centre, 0.9], [290.0, 290.0], corners))
        beh.step(_input(10.002, np.r_[dcm_xy, 0.9], [290.0, 290.0], corners))
        assert beh.state.startswith("capture_step_") == stepped, (enabled, dcm_xy, beh.state)


def test_without_a_useful_step_the_stand_state_machine_goes_on(corners):
    """Lowering the right foot with the DCM beyond the stance (left) sole's outer edge: a step
    would have to cross, so none is taken, and the touchdown is still detected."""
    config = BehaviorConfig.from_params()
    robot = started(corners, config)
    assert robot.beh.request("stand_left").accepted
    robot.run(config.weight_shift_duration + config.settle_duration + config.lift_duration + 0.1)
    assert robot.beh.state == "single_support_left"
    assert robot.beh.request("stand_double").accepted and robot.beh.state == "lowering_right"
    robot.track = False
    robot.dcm = np.array([robot.dcm[0], corners[:, 1].max() + 0.05, 0.9])
    robot.run(config.lower_duration + 0.1)
    assert robot.beh.state == "shifting_to_center" and robot.beh.capture_steps == 0, robot.beh.status


# ---------------------------------------------------------------------------------- controller
def test_free_dcm_mode_commands_the_vrp_reference_whatever_the_dcm(dyn=None):
    dyn = RobotDynamics.from_mjcf()
    ctrl = WholeBodyController.from_params(dyn)
    est = standing_estimate(dyn, dcm_offset=(0.05, -0.03, 0.0))
    vrp = np.array([est.com[0] + 0.02, est.com[1] + 0.01, est.com[2]])
    base = references(dyn, est)
    ctrl.set_references(TaskReferences(**{**base.__dict__, "dcm_mode": DCM_FREE,
                                          "dcm": MinJerkTrajectory.hold(vrp)}))
    _, diag = ctrl.tick(est)
    assert diag.qp_ok
    np.testing.assert_allclose(diag.vrp_command[:2], vrp[:2], atol=1e-9)     # Eq. (19) with ξ_r = ξ
    np.testing.assert_allclose(diag.dcm_reference[:2], est.dcm[:2])
