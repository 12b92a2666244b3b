"""Time-varying DCM planner: closed form, boundary conditions, support, MPC, height changes."""
import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial import ConvexHull

from thor_wbc.dynamics.dcm import DCMFrequencyError
from thor_wbc.planning import (DCMPlanError, DCMPlanner, DCMPlannerParams, FootstepParams,
                               FootstepPlanner, foot_corners)

FP = FootstepParams.load()
DP = DCMPlannerParams.load()
LEFT, RIGHT = (0.0, 0.1, 0.0), (0.0, -0.1, 0.0)
G = DP.gravity


def _planner(**kw):
    return DCMPlanner(dataclasses.replace(DP, **kw))


def _walk(goal=(0.5, 0.1, 0.4), terrain=None, **kw):
    return FootstepPlanner(dataclasses.replace(FP, **kw)).plan(goal, LEFT, RIGHT, terrain=terrain)


def _standing_dcm(plan, z=DP.com_height):
    lf, rf = plan.left_start, plan.right_start
    return np.array([(lf.x + rf.x) / 2, (lf.y + rf.y) / 2, z])


def test_piecewise_constant_cop_matches_closed_form():
    """Constant height, CoP on each stance foot for the whole step: ξ = r + e^{ω(t−T)}(ξ_T − r)."""
    plan = _walk((0.5, 0.0, 0.0), step_duration=1.0, double_support_fraction=0.3,
                 final_double_support_duration=0.4)
    pl = _planner(double_support_cop="step", heel_toe_offset=0.0, horizon=30.0)
    xi0 = _standing_dcm(plan)
    traj = pl.plan(plan, xi0, xi0, t0=2.0)
    w = math.sqrt(G / DP.com_height)
    np.testing.assert_allclose(traj.omega, w, rtol=1e-14)
    np.testing.assert_allclose(traj.omega_dot, 0.0, atol=1e-12)
    # constant-VRP segments: each step (DS+SS) on its stance foot, then the final centre
    ends = [2.0 + sum(s.duration for s in plan.steps[:i + 1]) for i in range(len(plan.steps))]
    lf, rf = plan.final_feet()
    centre = np.array([(lf.x + rf.x) / 2, (lf.y + rf.y) / 2, DP.com_height])
    vrps = []
    feet = {"left": plan.left_start, "right": plan.right_start}
    for s in plan.steps:
        st = feet["right" if s.side == "left" else "left"]
        vrps.append(np.array([st.x, st.y, DP.com_height]))
        feet[s.side] = s.pose
    bounds = np.array([2.0] + ends + [traj.t[-1]])
    vrps.append(centre)
    xi_end = centre
    expect = np.empty_like(traj.xi_nominal)
    for j in range(len(vrps) - 1, -1, -1):
        sel = (traj.t >= bounds[j] - 1e-9) & (traj.t <= bounds[j + 1] + 1e-9)
        expect[sel] = vrps[j] + np.exp(w * (traj.t[sel] - bounds[j + 1]))[:, None] * (xi_end - vrps[j])
        xi_end = vrps[j] + math.exp(w * (bounds[j] - bounds[j + 1])) * (xi_end - vrps[j])
    np.testing.assert_allclose(traj.xi_nominal, expect, atol=1e-9)
    np.testing.assert_allclose(traj.xi[-1], centre, atol=1e-12)              # ends above final support


def _support_hull(traj, plan, k):
    """Corners of the feet on the ground at sample k."""
    t = traj.t[k] - traj.t[0]
    starts = traj.phase_times - traj.t[0]
    i = min(int(np.searchsorted(starts, t + 1e-9, side="right")) - 1, len(traj.phases) - 1)
    ph = traj.phases[i]
    feet = [ph.left, ph.right]
    if ph.kind == "single" and abs(t - starts[i]) > 1e-9 and abs(t - starts[i + 1]) > 1e-9:
        feet = [ph.left if ph.stance_side == "left" else ph.right]
    return np.vstack([foot_corners(f, FP.foot_length, FP.foot_width) for f in feet])


def test_cop_and_vrp_inside_support_polygon():
    plan = _walk((0.6, 0.2, 0.5), step_duration=1.2)
    pl = _planner(heel_toe_offset=0.06, horizon=30.0)
    traj0 = pl.plan(plan, _standing_dcm(plan), _standing_dcm(plan))
    traj = pl.plan(plan, traj0.xi_nominal[0], _standing_dcm(plan))        # on the nominal: no MPC correction
    np.testing.assert_allclose(traj.vrp, traj.vrp_nominal, atol=1e-12)
    np.testing.assert_allclose(traj.vrp[:, :2], traj.cop[:, :2], atol=1e-12)
    for k in range(0, len(traj.t), 3):
        hull = ConvexHull(_support_hull(traj, plan, k))
        eq = hull.equations
        assert np.all(eq[:, :2] @ traj.cop[k, :2] + eq[:, 2] <= 1e-9), f"CoP outside support at {traj.t[k]}"
    lf, rf = plan.final_feet()
    np.testing.assert_allclose(traj.xi[-1, :2], [(lf.x + rf.x) / 2, (lf.y + rf.y) / 2], atol=1e-12)
    np.testing.assert_allclose(traj.com[-1, :2], traj.xi[-1, :2], atol=1e-2)   # CoM settles under it


def test_forward_integration_of_eq6_reproduces_plan():
    plan = _walk((0.5, 0.1, 0.3), step_duration=1.2)
    pl = _planner(heel_toe_offset=0.04, horizon=6.0)
    xi_m = _standing_dcm(plan) + np.array([0.02, -0.015, 0.01])
    traj = pl.plan(plan, xi_m, _standing_dcm(plan))
    a = traj.omega - traj.omega_dot / traj.omega
    f = lambda t, y: np.interp(t, traj.t, a) * (y - np.array([np.interp(t, traj.t, traj.vrp[:, i])  # noqa: E731
                                                               for i in range(3)]))
    # the DCM is unstable forward: integrate in 1 s windows from the plan (amplification e^{ω})
    for t_a in np.arange(0.0, 5.0, 1.0):
        ka, kb = int(round(t_a / DP.dt)), int(round((t_a + 1.0) / DP.dt))
        sol = solve_ivp(f, (traj.t[ka], traj.t[kb]), traj.xi[ka], rtol=1e-11, atol=1e-12,
                        max_step=DP.dt)
        np.testing.assert_allclose(sol.y[:, -1], traj.xi[kb], atol=1e-7)
    np.testing.assert_allclose(traj.xi_dot, a[:, None] * (traj.xi - traj.vrp), atol=1e-14)
    # CoM: Eq. (5) from the measured CoM
    np.testing.assert_allclose(traj.com[0], _standing_dcm(plan))
    sol = solve_ivp(lambda t, x: np.interp(t, traj.t, traj.omega) * (
        np.array([np.interp(t, traj.t, traj.xi[:, i]) for i in range(3)]) - x),
        (traj.t[0], traj.t[-1]), traj.com[0], rtol=1e-10, atol=1e-12, max_step=DP.dt, t_eval=traj.t[::100])
    np.testing.assert_allclose(sol.y.T, traj.com[::100], atol=2e-5)


def test_mpc_starts_at_measured_dcm_and_joins_nominal():
    plan = _walk(step_duration=1.2)
    pl = DCMPlanner(DP)
    n_p = int(round(DP.mpc.preview / DP.dt))
    xi_m = _standing_dcm(plan) + np.array([0.03, -0.02, 0.015])
    traj = pl.plan(plan, xi_m, _standing_dcm(plan), t0=10.0)
    np.testing.assert_array_equal(traj.xi[0], xi_m)
    np.testing.assert_allclose(traj.sample(10.0).xi, xi_m, atol=1e-15)
    np.testing.assert_allclose(traj.xi[n_p:], traj.xi_nominal[n_p:], atol=1e-9)
    np.testing.assert_allclose(traj.vrp[n_p:], traj.vrp_nominal[n_p:], atol=1e-12)
    dev = np.linalg.norm(traj.xi - traj.xi_nominal, axis=1)
    assert np.all(np.diff(dev[: n_p + 1]) <= 1e-12)                    # converges monotonically
    step = np.linalg.norm(np.diff(traj.xi, axis=0), axis=1)
    assert step.max() < 0.01                                            # no jump anywhere
    # replanning from a sample of this plan continues it without a jump
    k = 300
    s = traj.sample(traj.t[k])
    again = pl.plan(plan, s.xi, s.com, t0=traj.t[k])
    np.testing.assert_array_equal(again.xi[0], s.xi)


def test_step_up_and_down_keeps_frequency_conditions():
    terrain = lambda x, y: 0.1 if 0.25 < x < 0.55 else 0.0            # noqa: E731 a 10 cm platform
    plan = _walk((0.9, 0.0, 0.0), terrain=terrain, step_duration=1.5)
    assert {round(s.z, 6) for s in plan.steps} == {0.0, 0.1}
    pl = _planner(horizon=40.0)
    xi0 = _standing_dcm(plan)
    traj = pl.plan(plan, xi0, xi0)
    beta = traj.omega ** 2 - traj.omega_dot
    assert np.all(traj.omega > 0) and np.all(beta > 0)
    assert traj.omega.max() - traj.omega.min() > 0.05                  # ω really varies
    assert traj.com_height.max() == pytest.approx(0.1 + DP.com_height, abs=1e-9)
    # VRP height, Eq. (8): z_vrp = z_ecmp + g/(ω² − ω̇)
    np.testing.assert_allclose(traj.vrp[:, 2], traj.cop[:, 2] + G / beta, atol=1e-6)
    # Riccati ω̇ = ω² − β(t) against a fine integrator, backward in time
    t_mid = traj.t
    # reference: β from the planned (z, z̈, z_cop) samples
    zdd = np.gradient(np.gradient(traj.com_height, DP.dt), DP.dt)
    beta_ref = (zdd + G) / (traj.com_height - traj.cop[:, 2])
    sol = solve_ivp(lambda t, w: w ** 2 - np.interp(t, t_mid, beta_ref), (traj.t[-1], traj.t[0]),
                    [traj.omega[-1]], rtol=1e-10, atol=1e-12, max_step=DP.dt, t_eval=traj.t[::-1])
    np.testing.assert_allclose(sol.y[0][::-1], traj.omega, atol=1e-3)
    # vertical DCM consistent with the CoM height plan, Eq. (4): ξ_z = z + ż/ω
    zd = np.gradient(traj.com_height, DP.dt)
    np.testing.assert_allclose(traj.xi[:, 2], traj.com_height + zd / traj.omega, atol=1e-4)


def test_sample_interpolates_and_holds():
    plan = _walk(step_duration=1.2)
    traj = DCMPlanner(DP).plan(plan, _standing_dcm(plan), _standing_dcm(plan), t0=1.0)
    k = 57
    s = traj.sample(traj.t[k])
    np.testing.assert_allclose(s.xi, traj.xi[k])
    assert s.omega == pytest.approx(traj.omega[k])
    mid = traj.sample(0.5 * (traj.t[k] + traj.t[k + 1]))
    np.testing.assert_allclose(mid.vrp, 0.5 * (traj.vrp[k] + traj.vrp[k + 1]))
    np.testing.assert_allclose(traj.sample(-5.0).xi, traj.xi[0])
    np.testing.assert_allclose(traj.sample(1e6).com, traj.com[-1])
    assert traj.t[-1] - traj.t[0] == pytest.approx(DP.horizon)


def test_bad_inputs_raise():
    plan = _walk()
    pl = DCMPlanner(DP)
    with pytest.raises(DCMPlanError):
        pl.plan(plan, [0.0, np.nan, 0.9], [0.0, 0.0, 0.9])
    with pytest.raises(DCMPlanError):
        pl.plan(plan, [0.0, 0.0, 0.9], [0.0, 0.0])
    with pytest.raises(DCMPlanError):
        DCMPlannerParams.from_params({**{f: getattr(DP, f) for f in ("dt", "horizon", "settle_duration",
                                                                    "gravity", "heel_toe_offset")},
                                      "com_height": -0.1, "double_support_cop": "ramp",
                                      "mpc": dataclasses.asdict(DP.mpc)})
    # a 1 m drop within a 0.1 s double support needs z̈ < −g: no valid ω
    drop = _walk((0.4, 0.0, 0.0), terrain=lambda x, y: -1.0 if x > 0.1 else 0.0,
                 step_duration=0.5, double_support_fraction=0.2)
    with pytest.raises(DCMFrequencyError):
        pl.plan(drop, _standing_dcm(drop), _standing_dcm(drop))


def test_linear_recursion_matches_loop_including_blocks_and_constant_path():
    from thor_wbc.planning.recursion import linear_recursion
    rng = np.random.default_rng(3)
    for phi in (rng.uniform(0.3, 0.99, 1500), np.full(700, 0.97)):    # Σlog φ ≈ −700: two blocks
        c = rng.normal(size=(len(phi), 3))
        x0 = rng.normal(size=3)
        ref = np.empty((len(phi) + 1, 3))
        ref[0] = x0
        for k in range(len(phi)):
            ref[k + 1] = phi[k] * ref[k] + c[k]
        np.testing.assert_allclose(linear_recursion(phi, c, x0), ref, rtol=1e-10, atol=1e-12)


def test_riccati_backward_exact_for_piecewise_constant_beta():
    from thor_wbc.planning.recursion import riccati_backward
    dt = 0.005
    beta = np.concatenate((np.full(600, 11.0), np.linspace(11.0, 9.0, 5), np.full(100, 9.0)))
    t = dt * np.arange(len(beta) + 1)
    w_end = 2.5                                               # off equilibrium: relaxes backward
    omega = riccati_backward(beta, w_end, dt)
    f = lambda s, w: w ** 2 - beta[min(int(s / dt), len(beta) - 1)]      # noqa: E731
    sol = solve_ivp(f, (t[-1], 0.0), [w_end], rtol=1e-12, atol=1e-12, max_step=dt / 4, t_eval=t[::-1])
    np.testing.assert_allclose(omega, sol.y[0][::-1], atol=2e-6)
    assert omega[0] == pytest.approx(math.sqrt(11.0), abs=1e-6)
