"""Whole-body controller core: one tick (Eqs. 19-24), contacts/swing switching, fallback policy, bad input."""
from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from thor_wbc.controller import (MODE_DAMPING, MODE_IMPEDANCE, STATUS_FAILED, ControllerConfig,
                                 ControllerConfigError, ControllerError, ReferenceError, TaskReferences,
                                 UPPER_BODY_JOINTS, WholeBodyController)
from thor_wbc.references import DCM_HOLD
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.estimation import CONTACT_NAMES, StateEstimate
from thor_wbc.params import load_params
from thor_wbc.robot import CONTACT_SITES, JOINT_NAMES
from thor_wbc.trajectories import MinJerkOrientation, MinJerkTrajectory

G = 9.81


@pytest.fixture(scope="module")
def dyn() -> RobotDynamics:
    return RobotDynamics.from_mjcf()


@pytest.fixture()
def ctrl(dyn) -> WholeBodyController:
    return WholeBodyController.from_params(dyn)


def standing_estimate(dyn: RobotDynamics, dcm_offset=(0.0, 0.0, 0.0)) -> StateEstimate:
    """The nominal standing state at rest, as the estimator would report it."""
    e = StateEstimate()
    q = np.array(dyn.q_nominal)
    dyn.update(q, np.zeros(dyn.nv))
    e.q[:], e.v[:] = q, 0.0
    e.pelvis_position[:], e.pelvis_quat[:] = q[:3], q[3:7]
    e.joint_position[:] = q[7:]
    e.com[:] = dyn.com
    e.dcm[:] = dyn.com + np.asarray(dcm_offset)
    e.omega = float(np.sqrt(G / dyn.com[2]))
    e.support_height = 0.0
    e.contact_positions[:] = [dyn.position(c) for c in CONTACT_NAMES]
    e.contact_active[:] = True
    e.valid, e.stamp_ns = True, 1_000_000_000
    return e


def references(dyn: RobotDynamics, est: StateEstimate, contacts=CONTACT_NAMES, **kw) -> TaskReferences:
    upper = est.joint_position[[JOINT_NAMES.index(j) for j in UPPER_BODY_JOINTS]]
    return TaskReferences(revision=1, contacts=tuple(contacts), dcm_mode=DCM_HOLD,
                          dcm=MinJerkTrajectory.hold(est.com), pelvis_orientation=MinJerkOrientation.hold(est.pelvis_quat),
                          upper_body=MinJerkTrajectory.hold(upper), **kw)


def test_standing_tick_holds_the_weight_and_fills_the_command(ctrl, dyn):
    est = standing_estimate(dyn)
    ctrl.set_references(references(dyn, est))
    cmd, diag = ctrl.tick(est)
    assert diag.qp_ok and diag.action == "qp" and diag.status == 0, diag.status_text
    assert cmd.mode == MODE_IMPEDANCE and cmd.sensor_stamp_ns == est.stamp_ns
    assert diag.contact_forces.shape == (8, 3) and diag.contact_names == CONTACT_NAMES
    assert diag.contact_forces[:, 2].sum() == pytest.approx(dyn.mass * G, rel=1e-3)   # Eq. (13) at rest
    np.testing.assert_allclose(diag.momentum_rate_desired, 0.0, atol=1e-6)          # ξ = ξ_r, x = ξ: l̇_d = 0
    # the admissible CoP lies under the CoM, inside the support polygon
    np.testing.assert_allclose(diag.cop_admissible[:2], est.com[:2], atol=2e-3)
    # first tick: filters start at the solution (notch in steady state, q̇* = q̇)
    np.testing.assert_allclose(cmd.effort, diag.tau_admissible, atol=1e-9)
    np.testing.assert_allclose(cmd.velocity, diag.qdd_admissible[6:] * ctrl.leaky._gain, atol=1e-12)
    np.testing.assert_allclose(cmd.damping, ctrl.config.damping)
    assert np.all(cmd.damping > 0) and not cmd.stiffness.any()
    assert diag.solve_time > 0 and diag.equality_residual < 0.01


def test_dcm_error_commands_a_restoring_momentum_rate(ctrl, dyn):
    est = standing_estimate(dyn, dcm_offset=(-0.02, 0.01, 0.0))       # DCM behind and left of the reference
    ctrl.set_references(references(dyn, est))
    _, diag = ctrl.tick(est)
    assert diag.qp_ok
    ldot = diag.momentum_rate_desired
    assert ldot[0] > 0 and ldot[1] < 0, ldot                               # push it forward and right
    # Eq. (19): the VRP moves behind the DCM so that the DCM diverges towards the reference
    assert diag.vrp_command[0] < est.dcm[0] and diag.vrp_command[1] > est.dcm[1]


def test_single_support_uses_four_contacts_and_the_swing_task(ctrl, dyn):
    est = standing_estimate(dyn)
    left = CONTACT_SITES["left"]
    foot = dyn.position("r_sole_center") + np.array([0.0, 0.0, 0.05])
    refs = references(dyn, est, contacts=left, swing_side="right",
                      swing_position=MinJerkTrajectory.hold(foot),
                      swing_orientation=MinJerkOrientation.hold([0.0, 0.0, 0.0, 1.0]))
    ctrl.set_references(refs)
    _, diag = ctrl.tick(est)
    assert diag.qp_ok and diag.contact_names == left and diag.contact_forces.shape == (4, 3)
    hover = load_params("wbc_controller")["qp"]["weights"]["swing_foot_hover_linear"]
    assert hover[1] < 1000.0      # a foot held at rest is the soft hover task, not Table 2's 1000
    np.testing.assert_array_equal(ctrl.qp.task("swing[r_sole_center]").weights[:3], hover)
    assert ctrl.qp.task("swing[l_sole_center]").weights.max() == 0.0
    swing = ctrl.qp.task("swing[r_sole_center]").target
    dt = ctrl.config.dt                                                     # Eq. (22) + integral, foot at rest
    assert swing[2] == pytest.approx(200.0 * 0.05 + 100.0 * 0.05 * dt, rel=1e-6)
    # back to double support: swing tasks off
    ctrl.set_references(replace(references(dyn, est), revision=2))
    _, diag = ctrl.tick(est)
    assert diag.qp_ok and ctrl.qp.task("swing[r_sole_center]").weights.max() == 0.0


def test_a_moving_swing_foot_has_table_2_weight_and_a_held_one_the_hover_weight(ctrl, dyn):
    est = standing_estimate(dyn)
    t0 = est.stamp_ns * 1e-9
    foot = dyn.position("r_sole_center")
    refs = references(dyn, est, contacts=CONTACT_SITES["left"], swing_side="right",
                      swing_position=MinJerkTrajectory.move(foot, foot + [0.0, 0.0, 0.05], t0, 0.5),
                      swing_orientation=MinJerkOrientation.hold([0.0, 0.0, 0.0, 1.0], t0))
    ctrl.set_references(refs)
    weights = load_params("wbc_controller")["qp"]["weights"]
    table2 = np.r_[weights["swing_foot_linear"], weights["swing_foot_angular"]]
    hover = np.r_[weights["swing_foot_hover_linear"], weights["swing_foot_hover_angular"]]
    task = ctrl.qp.task("swing[r_sole_center]")
    for dt, expected in ((0.0, table2), (0.25, table2), (0.5, hover), (0.7, hover)):
        est.stamp_ns = int(round((t0 + dt) * 1e9))
        _, diag = ctrl.tick(est)
        assert diag.qp_ok
        np.testing.assert_array_equal(task.weights, expected, err_msg=f"{dt} s into a 0.5 s lift")
    # a new lift (new references, the same foot) is tracked firmly again
    t1 = t0 + 0.7
    ctrl.set_references(replace(refs, revision=2, swing_position=MinJerkTrajectory.move(foot, foot, t1, 0.3)))
    _, diag = ctrl.tick(est)
    np.testing.assert_array_equal(task.weights, table2)
    # a foot held below the ground (pressed down until its touchdown is seen) is not hovering
    ctrl.set_references(replace(refs, revision=3, swing_position=MinJerkTrajectory.hold(foot - [0.0, 0.0, 0.01], t1)))
    est.stamp_ns += 100_000_000
    _, diag = ctrl.tick(est)
    np.testing.assert_array_equal(task.weights, table2)


def test_fallback_holds_then_damps_then_recovers(ctrl, dyn):
    est = standing_estimate(dyn)
    ctrl.set_references(references(dyn, est))
    cmd, diag = ctrl.tick(est)
    good = cmd.effort.copy()
    bad = copy.deepcopy(est)
    bad.valid, bad.reason = False, "test"
    hold = ctrl.config.hold_ticks
    for k in range(hold):
        cmd, diag = ctrl.tick(bad)
        assert diag.action == "hold" and diag.status == STATUS_FAILED and not diag.qp_ok
        assert cmd.mode == MODE_IMPEDANCE and np.array_equal(cmd.effort, good)
    cmd, diag = ctrl.tick(bad)
    assert diag.action == "damping" and cmd.mode == MODE_DAMPING and not cmd.effort.any()
    assert "safe damping" in diag.status_text and diag.fallback_count == hold + 1
    cmd, diag = ctrl.tick(est)
    assert diag.qp_ok and cmd.mode == MODE_IMPEDANCE and ctrl.failures == 0
    np.testing.assert_allclose(cmd.effort, diag.tau_admissible, atol=1e-9)   # filters restarted


def test_uncontrollable_dcm_reference_takes_the_fallback(ctrl, dyn):
    est = standing_estimate(dyn)
    refs = references(dyn, est)
    ctrl.set_references(replace(refs, dcm=MinJerkTrajectory.hold([0.0, 0.0, -0.1])))   # below the ground
    _, diag = ctrl.tick(est)
    assert not diag.qp_ok and diag.action == "damping" and "omega" in diag.status_text


def test_safe_references_send_damping(ctrl, dyn):
    est = standing_estimate(dyn)
    ctrl.set_references(references(dyn, est, safe=True))
    cmd, diag = ctrl.tick(est)
    assert cmd.mode == MODE_DAMPING and diag.action == "safe"


def test_leaving_safe_references_starts_afresh(ctrl, dyn):
    """Safe → standing references (the behaviour stands again after a reset): the DCM integral,
    the output filters and the fallback's last good command do not carry over."""
    est = standing_estimate(dyn, dcm_offset=(0.03, 0.0, 0.0))
    refs = references(dyn, est)
    ctrl.set_references(refs)
    for _ in range(50):
        _, diag = ctrl.tick(est)
    assert diag.qp_ok and np.abs(ctrl.tracker.integral).max() > 0.0
    ctrl.set_references(replace(refs, revision=2, safe=True))
    cmd, diag = ctrl.tick(est)
    assert cmd.mode == MODE_DAMPING and np.abs(ctrl.tracker.integral).max() > 0.0, "safe alone resets nothing"
    ctrl.set_references(replace(refs, revision=3))
    assert not ctrl.tracker.integral.any() and not ctrl._have_good
    bad = copy.deepcopy(est)
    bad.valid, bad.reason = False, "test"
    cmd, diag = ctrl.tick(bad)
    assert diag.action == "damping", "no command from before the safe phase is held"
    cmd, diag = ctrl.tick(est)
    assert diag.qp_ok and cmd.mode == MODE_IMPEDANCE
    np.testing.assert_allclose(cmd.effort, diag.tau_admissible, atol=1e-9)   # filters restarted


def test_tick_before_references_is_an_error(ctrl, dyn):
    with pytest.raises(ControllerError):
        ctrl.tick(standing_estimate(dyn))


def test_inconsistent_references_are_rejected(dyn):
    est = standing_estimate(dyn)
    with pytest.raises(ReferenceError):
        references(dyn, est, contacts=("l_toe_outer", "nose"))
    with pytest.raises(ReferenceError):          # swinging foot still in contact
        references(dyn, est, swing_side="left", swing_position=MinJerkTrajectory.hold(np.zeros(3)),
                   swing_orientation=MinJerkOrientation.hold([0.0, 0.0, 0.0, 1.0]))
    with pytest.raises(ReferenceError):
        references(dyn, est, swing_side="middle")
    with pytest.raises(ReferenceError):
        replace(references(dyn, est), upper_body=MinJerkTrajectory.hold(np.zeros(3)))


def test_config_errors_name_the_key():
    p = load_params("wbc_controller")
    del p["pelvis"]["kd"]
    with pytest.raises(ControllerConfigError, match="kd"):
        ControllerConfig.from_params(p)
    p = load_params("wbc_controller")
    p["fallback"]["hold_ticks"] = -1
    with pytest.raises(ControllerConfigError, match="hold_ticks"):
        ControllerConfig.from_params(p)
    p = load_params("wbc_controller")
    del p["command"]["damping"]["knee"]
    with pytest.raises(ControllerConfigError, match="knee"):
        ControllerConfig.from_params(p)


def test_virtual_contacts_are_moved_inside_the_sole(dyn):
    from thor_wbc.controller.controller import VIRTUAL_SUFFIX, controller_dynamics
    virt = controller_dynamics(0.02, 0.01)
    virt.update(virt.q_nominal, np.zeros(virt.nv))
    dyn.update(dyn.q_nominal, np.zeros(dyn.nv))
    for side in ("left", "right"):
        centre = dyn.position(f"{side[0]}_sole_center")
        for c in CONTACT_SITES[side]:
            real, inner = dyn.position(c), virt.position(c + VIRTUAL_SUFFIX)
            np.testing.assert_allclose(np.abs(real - inner)[:2], [0.02, 0.01], atol=1e-9)
            assert np.all(np.abs(inner - centre)[:2] < np.abs(real - centre)[:2])
    ctrl = WholeBodyController(virt, ControllerConfig.from_params(), load_params("wbc_controller"))
    est = standing_estimate(virt)
    ctrl.set_references(references(virt, est))
    assert ctrl.qp.contacts[0].frame == CONTACT_NAMES[0] + VIRTUAL_SUFFIX
    _, diag = ctrl.tick(est)
    assert diag.qp_ok and diag.contact_names == CONTACT_NAMES                 # reported by the real names
