"""Stand behaviour state machine (Sec. 4.1-4.2): weight shift, 8 → 4 contacts, touchdown, rejections."""
from __future__ import annotations

import numpy as np
import pytest

from thor_wbc.behavior import BehaviorConfig, BehaviorConfigError, BehaviorInput, Supervisor, foot_pose
from thor_wbc.references import DCM_HOLD
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.estimation import CONTACT_NAMES
from thor_wbc.robot import PHASE_DOUBLE_SUPPORT, PHASE_LEFT_SUPPORT
from thor_wbc.params import load_params
from thor_wbc.robot import CONTACT_SITES

DT = 0.002


@pytest.fixture(scope="module")
def corners() -> np.ndarray:
    dyn = RobotDynamics.from_mjcf()
    dyn.update(dyn.q_nominal, np.zeros(dyn.nv))
    return np.array([dyn.position(c) for c in CONTACT_NAMES])


@pytest.fixture(scope="module")
def config() -> BehaviorConfig:
    return BehaviorConfig.from_params()


class Robot:
    """A perfect-tracking stand-in: the DCM follows its reference, the swing foot touches down
    when its reference reaches the ground."""

    def __init__(self, corners: np.ndarray, behavior: Supervisor) -> None:
        self.t = 10.0
        self.corners = corners.copy()
        self.beh = behavior
        self.dcm = np.r_[corners[:, :2].mean(axis=0), 0.9]
        self.force = np.array([290.0, 290.0])
        self.valid = True
        self.track = True

    def input(self) -> BehaviorInput:
        return BehaviorInput(self.t, self.valid, self.dcm.copy(), 0.0, self.force.copy(), self.corners,
                             np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(30))

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / DT))):
            self.t += DT
            refs = self.beh.step(self.input())
            if self.track:
                self.dcm = refs.dcm.sample(self.t)[0]
            if refs.swing_side:
                z = refs.swing_position.sample(self.t)[0][2]
                self.force[0 if refs.swing_side == "left" else 1] = 300.0 if z <= 0.0 else -5.0


def started(corners, config) -> Robot:
    beh = Supervisor(config)
    robot = Robot(corners, beh)
    beh.start(robot.input())
    robot.run(config.weight_shift_duration)
    return robot


def test_starts_in_double_support_with_the_dcm_over_the_support_centre(corners, config):
    robot = started(corners, config)
    refs, st = robot.beh.refs, robot.beh.status
    assert st.state == "double_support" and st.ok and st.behavior == "stand"
    assert refs.contacts == CONTACT_NAMES and refs.phase == PHASE_DOUBLE_SUPPORT and refs.dcm_mode == DCM_HOLD
    centre = 0.5 * (foot_pose(corners, "left")[0] + foot_pose(corners, "right")[0])
    np.testing.assert_allclose(refs.dcm.final[:2], centre[:2], atol=1e-12)
    assert refs.dcm.final[2] == pytest.approx(0.9) and not refs.swing_side and not refs.safe


def test_weight_shift_lift_hold_lower_touchdown_and_back(corners, config):
    robot = started(corners, config)
    beh = robot.beh
    rev = beh.refs.revision
    result = beh.request("stand_left")
    assert result.accepted and beh.state == "shifting_to_left" and beh.refs.revision == rev + 1
    assert beh.refs.contacts == CONTACT_NAMES                                  # contacts stay until settled
    left_centre = foot_pose(corners, "left")[0]
    np.testing.assert_allclose(beh.refs.dcm.final[:2], left_centre[:2], atol=1e-12)
    robot.run(config.weight_shift_duration + config.settle_duration + 0.01)
    assert beh.state == "lifting_right"
    assert beh.refs.contacts == CONTACT_SITES["left"] and beh.refs.phase == PHASE_LEFT_SUPPORT   # 8 -> 4
    assert beh.refs.swing_side == "right"
    ground = foot_pose(corners, "right")[0]
    np.testing.assert_allclose(beh.refs.swing_position.final, ground + [0, 0, config.hover_height], atol=1e-12)
    robot.run(config.lift_duration)
    assert beh.state == "single_support_left"
    assert beh.request("stand_left").accepted                                   # already there: no change
    assert not beh.request("stand_right").accepted and beh.state == "single_support_left"
    assert beh.request("stand_double").accepted and beh.state == "lowering_right"
    np.testing.assert_allclose(beh.refs.swing_position.final, ground - [0, 0, config.touchdown_depth], atol=1e-12)
    robot.run(config.lower_duration + 0.01)
    assert beh.state == "shifting_to_center", beh.status.message             # touchdown from the F/T force
    assert beh.refs.contacts == CONTACT_NAMES and not beh.refs.swing_side
    robot.run(config.weight_shift_duration + 0.01)
    assert beh.state == "double_support" and beh.status.ok


def test_touchdown_is_not_detected_before_the_foot_is_lowered(corners, config):
    robot = started(corners, config)
    beh = robot.beh
    beh.request("stand_right")
    robot.run(config.weight_shift_duration + config.settle_duration + config.lift_duration + 0.02)
    assert beh.state == "single_support_right"
    beh.request("stand_double")
    robot.force[0] = 500.0                                                      # spurious load early on
    robot.run(0.5 * config.touchdown_min_fraction * config.lower_duration)
    assert beh.state == "lowering_left"


def test_no_touchdown_goes_safe(corners, config):
    robot = started(corners, config)
    beh = robot.beh
    beh.request("stand_left")
    robot.run(config.weight_shift_duration + config.settle_duration + config.lift_duration + 0.02)
    beh.request("stand_double")
    for _ in range(int((config.lower_duration + config.touchdown_timeout + 0.1) / DT)):   # the ground is gone
        robot.t += DT
        beh.step(robot.input())
    assert beh.state == "safe" and not beh.status.ok and beh.refs.safe
    assert "no touchdown" in beh.status.message
    assert not beh.request("stand_double").accepted


@pytest.mark.parametrize("name", ["walking", "stand_middle", "", "STAND_LEFT"])
def test_unknown_requests_are_rejected_and_change_nothing(corners, config, name):
    robot = started(corners, config)
    before = robot.beh.refs
    result = robot.beh.request(name)
    assert not result.accepted and "unknown" in result.reason
    assert robot.beh.refs is before and robot.beh.state == "double_support"


@pytest.mark.parametrize("name", ["walk", "stop"])
def test_walk_and_stop_without_a_plan_are_rejected_with_the_reason_and_change_nothing(corners, config, name):
    robot = started(corners, config)
    before = robot.beh.refs
    result = robot.beh.request(name)
    assert not result.accepted and ("no footstep plan" in result.reason if name == "walk" else "not taken" in result.reason)
    assert robot.beh.refs is before and robot.beh.state == "double_support"


def test_requests_during_a_transition_are_rejected(corners, config):
    robot = started(corners, config)
    beh = robot.beh
    assert beh.request("stand_left").accepted
    robot.run(0.1)
    before = beh.refs
    for name in ("stand_right", "stand_double", "stand_left"):
        result = beh.request(name)
        assert not result.accepted and "in progress" in result.reason
    assert beh.refs is before and "rejected" in beh.status.message


def test_support_switch_is_rejected_while_the_dcm_error_is_large(corners, config):
    robot = started(corners, config)
    robot.dcm = robot.dcm + np.array([config.max_dcm_error + 0.01, 0.0, 0.0])   # e.g. just pushed
    robot.track = False
    robot.run(DT)
    before = robot.beh.refs
    result = robot.beh.request("stand_left")
    assert not result.accepted and "DCM error" in result.reason
    assert robot.beh.refs is before and robot.beh.state == "double_support"


def test_unsettled_dcm_aborts_the_shift(corners, config):
    robot = started(corners, config)
    beh = robot.beh
    beh.request("stand_left")
    robot.track = False                                                         # the DCM does not follow
    robot.run(config.weight_shift_duration + config.settle_duration + config.settle_timeout + 0.01)
    assert beh.state == "shifting_to_center" and "aborted" in beh.status.message
    assert beh.refs.contacts == CONTACT_NAMES


def test_safe_request_and_invalid_estimates(corners, config):
    robot = started(corners, config)
    assert robot.beh.request("safe").accepted and robot.beh.refs.safe and robot.beh.state == "safe"
    robot = started(corners, config)
    robot.valid = False
    robot.run((config.invalid_estimate_ticks - 1) * DT)
    assert robot.beh.state == "double_support"
    robot.run(DT)
    assert robot.beh.state == "safe" and "invalid" in robot.beh.status.message


def test_stand_double_leaves_safe_mode_only_once_the_robot_stands_again(corners, config):
    robot = started(corners, config)
    beh = robot.beh
    assert beh.request("safe").accepted
    rev = beh.refs.revision
    robot.track = False                  # in safe damping the DCM does not follow its reference
    robot.run(0.1)
    for name in ("stand_left", "stand_right", "walk"):
        assert not beh.request(name).accepted and beh.state == "safe"
    # fallen: no weight on the soles, then tilted, then the DCM off the soles; each says why
    robot.force[:] = [3.0, 250.0]
    robot.run(DT)
    r = beh.request("stand_double")
    assert not r.accepted and "3 N" in r.reason and "/sim/reset" in r.reason and beh.state == "safe"
    robot.force[:] = 290.0
    tilted = np.array([np.sin(0.15), 0.0, 0.0, np.cos(0.15)])      # 0.3 rad of roll
    robot.input = lambda base=robot.input: BehaviorInput(**{**vars(base()), "pelvis_quat": tilted})
    robot.run(DT)
    r = beh.request("stand_double")
    assert not r.accepted and "tilted 0.30 rad" in r.reason
    del robot.input
    robot.dcm = robot.dcm + [0.3, 0.0, 0.0]
    robot.run(DT)
    r = beh.request("stand_double")
    assert not r.accepted and "outside the support polygon" in r.reason
    assert beh.refs.revision == rev and beh.refs.safe, "a rejected request changes nothing"
    # standing again (after /sim/reset and /state_estimator/reset): back in double support
    robot.dcm = np.r_[corners[:, :2].mean(axis=0) + [0.01, -0.005], 0.88]
    robot.run(DT)
    r = beh.request("stand_double")
    assert r.accepted, r.reason
    robot.track = True
    refs = beh.refs
    assert beh.state == "double_support" and beh.status.ok and not refs.safe
    assert refs.revision == rev + 1 and refs.contacts == CONTACT_NAMES and not refs.swing_side
    np.testing.assert_allclose(refs.dcm.sample(robot.t)[0][:2], robot.dcm[:2], atol=1e-12)   # from where it is
    robot.run(config.weight_shift_duration)
    assert beh.request("stand_left").accepted, "the state machine runs again"


def test_config_is_validated():
    p = load_params("behavior")
    p["touchdown_force"] = -1.0
    with pytest.raises(BehaviorConfigError, match="touchdown_force"):
        BehaviorConfig.from_params(p)
    p = load_params("behavior")
    del p["lift_duration"]
    with pytest.raises(BehaviorConfigError, match="lift_duration"):
        BehaviorConfig.from_params(p)
