"""Parts of the whole-body QP: friction basis (Eq. 11), sparsity, backends, input errors, params."""
from __future__ import annotations

import numpy as np
import pytest

from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.params import load_params
from thor_wbc.robot import CONTACT_SITES
from thor_wbc.wbc import (FrameAccelerationTask, JointAccelerationTask, MomentumRateTask, WbcConfig,
                          WbcInputError, friction_basis)
from thor_wbc.wbc.backends import BackendStatus, DaqpBackend, OsqpBackend, QPProblem
from thor_wbc.wbc.defaults import build_qp
from thor_wbc.wbc.sparsity import frame_dof_pattern, inertia_pattern


@pytest.fixture(scope="module")
def dyn() -> RobotDynamics:
    return RobotDynamics.from_mjcf()


@pytest.mark.parametrize("normal", [(0, 0, 1), (0.3, -0.2, 1.0), (1, 0, 0)])
def test_friction_basis_spans_the_inscribed_pyramid(normal):
    mu = 0.6
    beta = friction_basis(mu, np.array(normal, float))
    n = np.array(normal, float) / np.linalg.norm(normal)
    np.testing.assert_allclose(np.linalg.norm(beta, axis=0), 1.0)
    np.testing.assert_allclose(beta.T @ n, 1.0 / np.sqrt(1 + mu * mu))   # on the cone's edge
    tangential = beta - np.outer(n, beta.T @ n)
    np.testing.assert_allclose(tangential[:, 0] + tangential[:, 1], 0.0, atol=1e-12)
    assert abs(tangential[:, 0] @ tangential[:, 2]) < 1e-12             # two orthogonal pairs


@pytest.mark.parametrize("mu", [0.0, -1.0, np.nan])
def test_friction_basis_rejects_bad_mu(mu):
    with pytest.raises(WbcInputError):
        friction_basis(mu, np.array([0, 0, 1.0]))


def test_structural_patterns_cover_every_nonzero(dyn):
    """OSQP is set up once with these patterns: a value outside them would be dropped."""
    rng = np.random.default_rng(0)
    H_pat = inertia_pattern(dyn.model)
    assert H_pat.mean() < 0.7  # really sparse
    for _ in range(3):
        q = np.array(dyn.q_nominal)
        q[7:] += rng.uniform(-0.5, 0.5, dyn.n)
        dyn.update(q, rng.normal(size=dyn.nv))
        assert not np.any((np.abs(dyn.H) > 0) & ~H_pat)
        for frame in CONTACT_SITES["left"] + ("pelvis", "r_hand"):
            J = dyn.frame_jacobian(frame)
            assert not np.any((np.abs(J) > 0).any(axis=0) & ~frame_dof_pattern(dyn.model, dyn.frame_id(frame)))


def test_a_task_of_weight_zero_adds_zero_rows_and_still_reports_its_error(dyn):
    """A swing-foot task is kept in the QP with weight 0 while its foot is in contact."""
    rng = np.random.default_rng(1)
    q = np.array(dyn.q_nominal)
    q[7:] += rng.uniform(-0.3, 0.3, dyn.n)
    dyn.update(q, rng.normal(size=dyn.nv))
    task = FrameAccelerationTask("r_sole_center", np.ones(6))
    task.set_target(np.arange(6.0))
    J, r = np.full((6, dyn.nv), np.nan), np.full(6, np.nan)
    task.fill(dyn, None, J, r)
    np.testing.assert_array_equal(J, dyn.frame_jacobian("r_sole_center"))
    expected_error = task.error(dyn, None, np.zeros(dyn.nv))
    task.weights = 0.0
    assert not task.active
    task.fill(dyn, None, J, r)
    assert not J.any() and not r.any()
    np.testing.assert_array_equal(task.error(dyn, None, np.zeros(dyn.nv)), expected_error)
    assert not task.active and not task.weights.any(), "error() restores the weights"
    task.weights = [0, 0, 2.0, 0, 0, 0]
    task.fill(dyn, None, J, r)
    np.testing.assert_allclose(J[2], np.sqrt(2.0) * dyn.frame_jacobian("r_sole_center")[2])
    assert not J[[0, 1, 3, 4, 5]].any()


def _tiny_problem() -> QPProblem:
    """min ½‖x - (1, 2)‖²  s.t.  x0 + x1 = 1,  x1 ≤ 0.2  ->  x = (0.8, 0.2)."""
    prob = QPProblem.zeros(2, 2, n_eq=1)
    prob.P[:] = np.eye(2)
    prob.q[:] = [-1.0, -2.0]
    prob.G[:] = [[1.0, 1.0], [0.0, 1.0]]
    prob.l[:] = [1.0, -1e30]
    prob.u[:] = [1.0, 0.2]
    prob.P_pattern[:] = np.eye(2, dtype=bool)
    prob.G_pattern[:] = prob.G != 0
    return prob


@pytest.mark.parametrize("backend", [OsqpBackend({"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True}),
                                     DaqpBackend({})])
def test_backends_solve_a_known_qp(backend):
    prob = _tiny_problem()
    backend.setup(prob)
    sol = backend.solve(prob)
    assert sol.status is BackendStatus.SOLVED
    np.testing.assert_allclose(sol.x, [0.8, 0.2], atol=1e-6)
    # Lagrangian convention P x + q + Gᵀ y = 0 shared by both backends
    np.testing.assert_allclose(prob.P @ sol.x + prob.q + prob.G.T @ sol.y, 0.0, atol=1e-6)
    prob.u[1] = 0.5      # in-place update, same pattern
    prob.l[0] = prob.u[0] = 2.0
    sol = backend.solve(prob)
    np.testing.assert_allclose(sol.x, [1.5, 0.5], atol=1e-6)


def test_infeasible_problem_is_reported(dyn):
    prob = _tiny_problem()
    prob.l[1], prob.u[1] = 5.0, 6.0      # 5 <= x0 + x1 <= 6 clashes with x0 + x1 = 1
    prob.G[1] = [1.0, 1.0]
    prob.G_pattern[1] = True
    for backend in (OsqpBackend({"eps_abs": 1e-6, "eps_rel": 1e-6}), DaqpBackend({})):
        backend.setup(prob)
        assert backend.solve(prob).status is BackendStatus.INFEASIBLE


def test_bad_inputs_raise(dyn):
    qp = build_qp(dyn)
    q, v = np.array(dyn.q_nominal), np.zeros(dyn.nv)
    with pytest.raises(WbcInputError):
        qp.solve(q, v)                                   # no contact set yet
    with pytest.raises(WbcInputError):
        qp.set_contacts(["no_such_site"])
    with pytest.raises(WbcInputError):
        qp.set_contacts(["l_toe_outer", "l_toe_outer"])
    qp.set_contacts(CONTACT_SITES["left"])
    bad = q.copy()
    bad[10] = np.nan
    with pytest.raises(WbcInputError):
        qp.solve(bad, v)
    with pytest.raises(WbcInputError):
        qp.solve(q[:-1], v)
    bad = q.copy()
    bad[3:7] = (0.0, 0.0, 0.0, 2.0)
    with pytest.raises(WbcInputError, match="quaternion"):
        qp.solve(bad, v)
    with pytest.raises(WbcInputError):
        qp.task("momentum_rate").set_target([0, 0, np.inf, 0, 0, 0])
    with pytest.raises(WbcInputError):
        qp.task("arms").weights = -1.0
    with pytest.raises(WbcInputError):
        qp.task("legs")
    with pytest.raises(WbcInputError):
        qp.add_task(MomentumRateTask(np.ones(6)))        # duplicate name
    with pytest.raises(WbcInputError):
        JointAccelerationTask([0, 30], 1.0, dyn.nv)       # index out of range


def test_config_reads_table2_weights():
    params = load_params("wbc_controller")
    cfg = WbcConfig.from_params(params)
    w = params["qp"]["weights"]
    assert w["linear_momentum"] == [10.0] * 3 and w["angular_momentum"] == [1.0] * 3
    assert (w["arms"], w["waist"], cfg.contact_weight) == (6.0, 100.0, 1e4)
    assert cfg.horizon == pytest.approx(0.15)
    with pytest.raises(WbcInputError):
        WbcConfig.from_params({"gravity": 9.81, "qp": {}})
