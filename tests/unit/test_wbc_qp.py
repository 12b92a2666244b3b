"""Whole-body QP (Sec. 3, Eqs. 10-18) on the THOR model: known answers and constraint checks."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

from benchmarks.wbc import apply_targets, left_stance_posture, moving_trajectory
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.params import load_params
from thor_wbc.robot import CONTACT_SITES
from thor_wbc.wbc import WbcStatus
from thor_wbc.wbc.defaults import build_qp

G = 9.81
DOUBLE = CONTACT_SITES["left"] + CONTACT_SITES["right"]
SINGLE = CONTACT_SITES["left"]


@pytest.fixture(scope="module")
def dyn() -> RobotDynamics:
    return RobotDynamics.from_mjcf()


@pytest.fixture(scope="module")
def mu() -> float:
    return float(load_params("wbc_controller")["qp"]["contact"]["friction_coefficient"])


def rnea_with_contacts(dyn: RobotDynamics, q, v, qdd, frames, forces) -> np.ndarray:
    """Independent Eq. (1): pinocchio RNEA with the contact forces as external joint forces."""
    model = dyn.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    for frame, f in zip(frames, forces):
        fid = dyn.frame_id(frame)
        jid = model.frames[fid].parentJoint
        p = data.oMf[fid].translation
        world = pin.Force(f, np.cross(p, f))          # force at p, expressed at the world origin
        fext[jid] += data.oMi[jid].actInv(world)      # in the joint's local frame
    return pin.rnea(model, data, q, v, qdd, fext)


def support_hull(dyn, frames) -> ConvexHull:
    return ConvexHull(np.array([dyn.position(f)[:2] for f in frames]))


def check_static_solution(dyn, qp, q, frames, mu):
    v = np.zeros(dyn.nv)
    res = qp.solve(q, v)
    assert res.status is WbcStatus.OK
    # Eq. (13) with the solution's momentum rate: Σf = l̇ + m g, and here l̇ ≈ 0 (static, target 0)
    hdot = dyn.A @ res.qdd + dyn.Adot_v
    total = res.forces.sum(axis=0)
    np.testing.assert_allclose(total, hdot[:3] + [0, 0, dyn.mass * G], atol=1e-3)
    # CoP strictly inside the support polygon
    fz = res.forces[:, 2]
    cop = (fz[:, None] * np.array([dyn.position(f)[:2] for f in frames])).sum(0) / fz.sum()
    hull = support_hull(dyn, frames)
    assert np.all(hull.equations[:, :2] @ cop + hull.equations[:, 2] < 0.0)
    # friction pyramid and unilaterality
    assert np.all(fz >= -1e-6)
    assert np.all(np.abs(res.forces[:, 0]) + np.abs(res.forces[:, 1]) <= mu * fz + 1e-6)
    # Eq. (18) lower rows == independent RNEA with those forces; upper rows vanish
    tau_full = rnea_with_contacts(dyn, q, v, res.qdd, frames, res.forces)
    lim = qp.config.accuracy  # base rows of Eq. (1) vanish to the accepted Eq. (13) residual
    np.testing.assert_allclose(tau_full[:3], 0.0, atol=lim.centroidal_force)
    np.testing.assert_allclose(tau_full[3:6], 0.0, atol=lim.centroidal_moment * 10)
    np.testing.assert_allclose(res.tau, tau_full[6:], atol=1e-6)
    return res


def test_static_double_support_supports_weight(dyn, mu):
    qp = build_qp(dyn, backend="osqp")
    qp.set_contacts(DOUBLE)
    res = check_static_solution(dyn, qp, dyn.q_nominal.copy(), DOUBLE, mu)
    assert res.forces[:, 2].sum() == pytest.approx(dyn.mass * G, abs=0.05)
    assert np.max(np.abs(res.qdd)) < 1e-3


def test_static_single_support(dyn, mu):
    q = left_stance_posture(dyn)
    for backend in ("osqp", "daqp"):
        qp = build_qp(dyn, backend=backend)
        qp.set_contacts(SINGLE)
        res = check_static_solution(dyn, qp, q, SINGLE, mu)
        assert res.forces[:, 2].sum() == pytest.approx(dyn.mass * G, rel=1e-3)


def impossible_demands(qp, dyn):
    """Huge momentum demand + arm joints driven into their limits; returns (q, v)."""
    qp.task("momentum_rate").set_target([3000.0, 2000.0, 20000.0, 800.0, 800.0, 300.0])
    q, v = dyn.q_nominal.copy(), np.zeros(dyn.nv)
    arm = qp.task("arms").joint_indices
    q[7 + arm] = np.clip(q[7 + arm], dyn.q_lower[arm] + 0.02, dyn.q_upper[arm] - 0.02)
    v[6 + arm] = np.where(dyn.q_upper[arm] - q[7 + arm] < 0.05, 3.0, -3.0)  # heading for the limit
    qp.task("arms").set_target(np.full(arm.size, 500.0) * np.sign(v[6 + arm]))
    return q, v


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
def test_constraints_hold_under_impossible_demands(dyn, mu, backend):
    """Eqs. (11), (14), (15) hold at the solution although the tasks ask for the impossible."""
    qp = build_qp(dyn, backend=backend)
    qp.set_contacts(DOUBLE)
    q, v = impossible_demands(qp, dyn)
    res = qp.solve(q, v)
    f, T = res.forces, qp.config.horizon
    assert np.all(f[:, 2] >= -1e-4)
    assert np.all(np.abs(f[:, 0]) + np.abs(f[:, 1]) <= mu * f[:, 2] + 1e-4)
    assert np.all(np.abs(res.tau) <= dyn.tau_max + 1e-3)
    assert np.max(np.abs(res.tau) / dyn.tau_max) > 0.999, "torque limits should be active"
    pred = q[7:] + T * v[6:] + 0.5 * T * T * res.qdd[6:]
    assert np.all(pred >= dyn.q_lower - 1e-6) and np.all(pred <= dyn.q_upper + 1e-6)
    assert np.min(np.minimum(pred - dyn.q_lower, dyn.q_upper - pred)) < 1e-6, "a joint limit should be active"
    tau_full = rnea_with_contacts(dyn, q, v, res.qdd, DOUBLE, f)
    np.testing.assert_allclose(res.tau, tau_full[6:], atol=1e-5)
    np.testing.assert_allclose(tau_full[:6], 0.0, atol=1e-5)


def test_raising_a_weight_moves_solution_toward_its_task(dyn):
    errors = []
    for weight in (6.0, 600.0):
        qp = build_qp(dyn, backend="daqp")
        qp.set_contacts(DOUBLE)
        arms = qp.task("arms")
        arms.weights = weight
        arms.set_target(np.full(arms.nrows, 8.0))
        res = qp.solve(dyn.q_nominal.copy(), np.zeros(dyn.nv))
        errors.append(np.linalg.norm(res.qdd[6 + arms.joint_indices] - 8.0))
    assert errors[1] < 0.5 * errors[0]


def test_osqp_matches_exact_solver_along_trajectory_with_contact_switches(dyn):
    """50 ticks of arm/waist motion: double -> left single support (swing task on) -> double."""
    dyn_exact = RobotDynamics.from_mjcf()
    swing = "swing[r_sole_center]"
    qp, exact = (build_qp(d, backend=b, swing_feet=("r_sole_center",))
                 for d, b in ((dyn, "osqp"), (dyn_exact, "daqp")))
    swing_weights = qp.task(swing).weights
    phases = [DOUBLE] * 20 + [SINGLE] * 15 + [DOUBLE] * 15
    traj_d = moving_trajectory(dyn, 50)
    traj_s = moving_trajectory(dyn, 50, q_base=left_stance_posture(dyn))
    worst_f = worst_t = 0.0
    fallbacks = 0
    for contacts, tick_d, tick_s in zip(phases, traj_d, traj_s):
        tick = tick_s if contacts is SINGLE else tick_d
        for solver in (qp, exact):
            if tuple(c.frame for c in solver.contacts) != contacts:
                solver.set_contacts(contacts)
                solver.task(swing).weights = swing_weights if contacts is SINGLE else 0.0
            apply_targets(solver, tick)
        res, ref = qp.solve(tick.q, tick.v), exact.solve(tick.q, tick.v)
        assert res.contact_frames == ref.contact_frames == contacts
        fallbacks += res.fallback_used
        worst_f = max(worst_f, np.max(np.abs(res.forces - ref.forces)))
        worst_t = max(worst_t, np.max(np.abs(res.tau - ref.tau)))
    assert worst_f <= 1.0
    assert worst_t <= 0.5
    assert fallbacks <= 2, "OSQP itself should solve (almost) every tick"


def test_inaccurate_answer_is_never_ok(dyn):
    """Without fallback, an OSQP answer that fails the accuracy check raises (status not OK)."""
    from thor_wbc.wbc import WbcConfig, WbcSolveError, WholeBodyQP
    from thor_wbc.wbc.defaults import default_tasks
    import dataclasses
    params = load_params("wbc_controller")
    cfg = WbcConfig.from_params(params)
    loose = dataclasses.replace(cfg, osqp={**cfg.osqp, "eps_abs": 1e-2, "eps_rel": 1e-2,
                                           "polishing": False})
    qp = WholeBodyQP(dyn, loose, default_tasks(dyn, params), backend="osqp", fallback="")
    qp.set_contacts(DOUBLE)
    q, v = impossible_demands(qp, dyn)
    with pytest.raises(WbcSolveError) as info:
        qp.solve(q, v)
    assert info.value.result.status is not WbcStatus.OK
    res = qp.solve(q, v, raise_on_failure=False)
    assert res.status is not WbcStatus.OK and res.message
    # with the exact fallback the same tick is solved and flagged as such
    qp_fb = WholeBodyQP(dyn, loose, default_tasks(dyn, params), backend="osqp", fallback="daqp")
    qp_fb.set_contacts(DOUBLE)
    impossible_demands(qp_fb, dyn)
    res = qp_fb.solve(q, v)
    assert res.ok and res.fallback_used and res.backend == "daqp"


def test_contact_sets_of_8_4_2_switch_between_ticks(dyn):
    """Double, single and toe support in turn; each set keeps its own (re-used) solver."""
    qp = build_qp(dyn, backend="osqp")
    toe = CONTACT_SITES["left"][:2]
    q, v = left_stance_posture(dyn), np.zeros(dyn.nv)
    results = []
    for contacts in (DOUBLE, SINGLE, toe, DOUBLE, toe):
        qp.set_contacts(contacts)
        res = qp.solve(q, v)
        results.append(res)
        assert res.ok and res.forces.shape == (len(contacts), 3) and res.rho.shape == (4 * len(contacts),)
        assert res.contact_frames == contacts
        tau_full = rnea_with_contacts(dyn, q, v, res.qdd, contacts, res.forces)
        np.testing.assert_allclose(res.tau, tau_full[6:], atol=1e-6)
        assert res.accuracy.centroidal_force <= qp.config.accuracy.centroidal_force
    # a set seen before re-uses its layout (same preallocated result, solver set up once)
    assert results[4] is results[2] and results[3] is results[0] and results[1] is not results[0]
