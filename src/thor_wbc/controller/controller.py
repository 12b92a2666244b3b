"""The whole-body controller tick (Sec. 4.1, 3, 5.1.1): estimate + references → joint command.

One :meth:`WholeBodyController.tick`:

1. DCM PI law, Eq. (19), and momentum rate, Eq. (20) (:class:`~thor_wbc.dynamics.dcm.DCMTracker`):
   l̇_d = m(ω² − ω̇)(x − r_vrp), k̇_d = 0 → ``momentum_rate`` task (weights 10 / 1, Table 2);
2. pelvis orientation PID, Eq. (22) angular part → ``pelvis`` task (linear rows weight 0);
3. upper-body joint PD, Eq. (21) → ``waist``, ``arms``, ``neck`` tasks; a hand with a Cartesian
   target (Sec. 6.4) also gets its ``hand[<frame>]`` task (:class:`~thor_wbc.controller.hands.HandTracker`);
4. swing foot PID, Eq. (22), when a foot is lifted → ``swing[<frame>]`` task (weight 1000
   while its reference moves or presses it down, ``swing_foot_hover_*`` while it is held at rest in
   the air), the other swing task weighted 0; contact points get the automatic no-slip task (1e4).
   A foot in toe-off (Sec. 4.2: only its toe points are contacts, it pivots about them) gets the
   angular rows of its swing task only once it pitches beyond ``toe_pitch_limit``: then they hold
   it at that pitch ("the swing foot tracking controller is configured to prevent the foot from
   rotating further");
5. the QP, Eqs. (12)-(18) → q̈_a, τ_a (:class:`~thor_wbc.wbc.WholeBodyQP`; the fallback backend
   re-solves a tick whose answer fails the accuracy check);
6. output filters, Sec. 5.1.1: notch Eq. (23) on τ_a → τ*_a, leaky integrator Eq. (24) on
   q̈_a → q̇*_a.

Fallback policy (a tick whose QP is not OK after the fallback backend's re-solve, whose
estimate is invalid or whose DCM reference is not controllable): repeat the last good command for at most
``fallback.hold_ticks`` ticks, then send safe damping (``MODE_DAMPING``) until a tick solves
again (the filters restart from the new solution). Every such tick is counted and reported.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from thor_wbc.controller.config import ControllerConfig, ControllerConfigError
from thor_wbc.controller.hands import HandTracker
from thor_wbc.controller.laws import OrientationPID, PositionPID
from thor_wbc.controller.outputs import (MODE_DAMPING, MODE_IMPEDANCE, STATUS_FAILED, STATUS_INACCURATE,
                                         STATUS_INFEASIBLE, STATUS_OK, ControllerDiagnostics, JointCommand)
from thor_wbc.references import DCM_FOLLOW_PLAN, DCM_FREE, SIDES, UPPER_BODY_JOINTS, TaskReferences
from thor_wbc.drives.filters import LeakyIntegrator, NotchFilter
from thor_wbc.dynamics.dcm import DCMFrequencyError, DCMInputError, DCMTracker, DCMTrackerGains
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.params import load_params
from thor_wbc.robot import CONTACT_SITES, JOINT_NAMES, MODEL_PATH, SEA_JOINTS, SOLE_SITES
from thor_wbc.trajectories import quat_to_matrix, yaw_rotation
from thor_wbc.wbc import WbcConfig, WbcInputError, WbcStatus, WholeBodyQP
from thor_wbc.wbc.defaults import JOINT_GROUPS, default_tasks, joint_indices

_STATUS = {WbcStatus.OK: STATUS_OK, WbcStatus.INACCURATE: STATUS_INACCURATE,
           WbcStatus.INFEASIBLE: STATUS_INFEASIBLE, WbcStatus.MAX_ITER: STATUS_FAILED,
           WbcStatus.FAILED: STATUS_FAILED}


KEPT_PLANS = 8
"""DCM plans the controller keeps (the references may still name an older one)."""


class ControllerError(RuntimeError):
    """The controller was used out of order (e.g. ticked before any reference was set)."""


VIRTUAL_SUFFIX = "_virtual"
"""Name suffix of the virtual contact points (sole corners moved inwards)."""


def controller_dynamics(inset_x: float, inset_y: float, path: str | Path = MODEL_PATH) -> RobotDynamics:
    """The controller's robot model with virtual contact points ``<corner>_virtual``.

    Each of the 8 sole corners gets a frame moved towards its sole centre by ``inset_x`` along
    the foot and ``inset_y`` across it [m]: the QP's friction pyramids sit there, so the
    admissible CoP keeps a margin from the real foot edges (the paper's "virtual toe and heel
    contacts", Sec. 6.1) and the foot does not tip about an edge under model/estimation error.
    """
    if not (0.0 <= inset_x < 0.1 and 0.0 <= inset_y < 0.05):
        raise ControllerConfigError(f"contact inset must be in [0, 0.1) x [0, 0.05) m, got {inset_x}, {inset_y}")
    model = pin.buildModelFromMJCF(str(path))
    for side in SIDES:
        centre = model.frames[model.getFrameId(SOLE_SITES[side])].placement.translation
        for name in CONTACT_SITES[side]:
            corner = model.frames[model.getFrameId(name)]
            p = np.array(corner.placement.translation)
            p[0] -= inset_x * np.sign(p[0] - centre[0])
            p[1] -= inset_y * np.sign(p[1] - centre[1])
            model.addFrame(pin.Frame(name + VIRTUAL_SUFFIX, corner.parentJoint, corner.parentFrame,
                                     pin.SE3(corner.placement.rotation, p), pin.FrameType.OP_FRAME))
    return RobotDynamics(model)


class WholeBodyController:
    """Stand/balance controller around the whole-body QP (ROS-free core of the controller node).

    Args:
        dynamics: the controller's own robot model (updated by the QP at every tick); when it has
            virtual contact frames (:func:`controller_dynamics`) the QP contacts are placed there.
        config: :class:`ControllerConfig`.
        qp_params: the ``wbc_controller`` parameters (QP weights and solver settings).
        backend: QP backend override ("osqp" / "daqp").
    """

    def __init__(self, dynamics: RobotDynamics, config: ControllerConfig, qp_params: dict,
                 backend: str | None = None) -> None:
        self.dyn, self.config = dynamics, config
        dyn, n = dynamics, dynamics.n
        if tuple(dyn.joint_names) != JOINT_NAMES:
            raise ControllerError("the model's joints differ from thor_wbc.robot.JOINT_NAMES")
        frames = config.swing_frames
        self.qp = WholeBodyQP(dyn, WbcConfig.from_params(qp_params),
                              default_tasks(dyn, qp_params, swing_feet=(frames["left"], frames["right"]),
                                            pelvis=config.pelvis_frame,
                                            hands=(config.hand_frames["left"], config.hand_frames["right"])),
                              backend=backend)
        w = qp_params["qp"]["weights"]
        self._virtual = {c: (c + VIRTUAL_SUFFIX if dyn.model.existFrame(c + VIRTUAL_SUFFIX) else c)
                         for side in SIDES for c in CONTACT_SITES[side]}
        self._swing_weights = np.r_[w["swing_foot_linear"], w["swing_foot_angular"]].astype(float)
        self._hover_weights = np.r_[w["swing_foot_hover_linear"], w["swing_foot_hover_angular"]].astype(float)
        self._swing_hovering = False
        self._swing_task = {side: self.qp.task(f"swing[{frames[side]}]") for side in SIDES}
        for task in self._swing_task.values():
            task.weights = 0.0
        self.hands = HandTracker(dyn, self.qp, config, np.r_[w["hand_linear"], w["hand_angular"]])
        self._momentum = self.qp.task("momentum_rate")
        self._pelvis_task = self.qp.task("pelvis")
        # Eq. (21) tasks: which of the 18 upper-body joints feed which task, with their gains
        upper = [JOINT_NAMES.index(j) for j in UPPER_BODY_JOINTS]
        self._joint_tasks = []
        self._kp_upper, self._kd_upper = np.zeros(len(upper)), np.zeros(len(upper))
        for group, fragments in JOINT_GROUPS.items():
            idx = joint_indices(JOINT_NAMES, fragments)
            sel = np.array([upper.index(i) for i in idx])
            self._kp_upper[sel], self._kd_upper[sel] = config.joint_kp[group], config.joint_kd[group]
            self._joint_tasks.append((self.qp.task(group), sel))
        self._upper = np.array(upper)
        self.tracker = DCMTracker(DCMTrackerGains.from_params(config.dcm), dyn.mass)
        self.gravity = float(qp_params["gravity"])
        self.pelvis_pid = OrientationPID(config.pelvis, config.dt)
        self.swing_lin = PositionPID(config.swing_linear, config.dt)
        self.swing_ang = OrientationPID(config.swing_angular, config.dt)
        self._fk = dyn.model.createData()
        self._swing_fid = {side: dyn.frame_id(frames[side]) for side in SIDES}
        # output filters, Sec. 5.1.1
        sea = np.array([j in SEA_JOINTS for j in JOINT_NAMES])
        self.notch = NotchFilter(config.notch_hz, config.notch_q, config.dt, n)
        self.leaky = LeakyIntegrator(np.where(sea, config.leak_lower, config.leak_upper), config.dt, n)
        self.command = JointCommand()
        self._last_good = JointCommand()
        self.diagnostics = ControllerDiagnostics()
        self._refs: TaskReferences | None = None
        self._plans: dict[int, object] = {}
        self._filters_fresh = True
        self._have_good = False
        self.failures = 0
        self._pelvis_target = np.zeros(6)
        self._swing_target = np.zeros(6)
        self._toe_weights = np.r_[0.0, 0.0, 0.0, w["swing_foot_angular"]].astype(float)
        self._toe_held = False

    @classmethod
    def from_params(cls, dynamics: RobotDynamics | None = None, path: str | Path | None = None,
                    backend: str | None = None) -> "WholeBodyController":
        """Controller with the parameters of ``params/wbc_controller.yaml`` (or ``path``)."""
        params = load_params("wbc_controller", path)
        config = ControllerConfig.from_params(params)
        if dynamics is None:
            dynamics = controller_dynamics(config.contact_inset[0], config.contact_inset[1])
        return cls(dynamics, config, params, backend)

    # ------------------------------------------------------------------ inputs
    @property
    def references(self) -> TaskReferences | None:
        return self._refs

    def set_references(self, refs: TaskReferences) -> None:
        """New task references (only on change): contacts, swing task and integrators follow.

        The first references and the first ones after safe references (``safe`` true → false)
        start the controller afresh: the DCM and orientation integrators, the output filters and
        the fallback's last good command are reset.
        """
        old = self._refs
        # a start, or leaving safe damping (the behaviour stands again after a reset): nothing
        # integrated or held before carries over
        fresh = old is None or (old.safe and not refs.safe)
        if old is None or old.contacts != refs.contacts:
            self.qp.set_contacts([self._virtual[c] for c in refs.contacts])
        if fresh or old.swing_side != refs.swing_side or old.toe_off_side != refs.toe_off_side:
            for side, task in self._swing_task.items():
                task.weights = self._swing_weights if side == refs.swing_side else 0.0
            self._swing_hovering = self._toe_held = False
            self.swing_lin.reset()
            self.swing_ang.reset()
        self.hands.set_references(refs, fresh)
        if fresh:
            self.tracker.reset()
            self.pelvis_pid.reset()
            self._have_good = False
            self._filters_fresh = True
            self.failures = 0
        self._refs = refs

    def set_dcm_plan(self, trajectory, plan_id: int) -> None:
        """The planner's :class:`~thor_wbc.planning.DCMTrajectory` number ``plan_id``: sampled in
        ``follow_plan`` mode while the references name it (the last :data:`KEPT_PLANS` are kept)."""
        self._plans[int(plan_id)] = trajectory
        while len(self._plans) > KEPT_PLANS:
            del self._plans[min(self._plans)]

    def has_plan(self, plan_id: int) -> bool:
        """The DCM plan ``plan_id`` has been received."""
        return plan_id in self._plans

    # ------------------------------------------------------------------ the tick
    def tick(self, est, t: float | None = None) -> tuple[JointCommand, ControllerDiagnostics]:
        """One control period.

        Args:
            est: :class:`~thor_wbc.estimation.StateEstimate` of the current sample.
            t: time at which references are sampled [s] (default: the estimate's stamp).

        Returns:
            The command and diagnostics (internal objects, overwritten by the next tick).

        Raises:
            ControllerError: no references set yet.
        """
        refs = self._refs
        if refs is None:
            raise ControllerError("set_references() must be called before tick()")
        t = est.stamp_ns * 1e-9 if t is None else float(t)
        diag = self.diagnostics
        diag.sensor_stamp_ns = self.command.sensor_stamp_ns = est.stamp_ns
        np.copyto(diag.dcm, est.dcm)
        if refs.safe:
            self._damping()
            self._filters_fresh = True
            diag.status, diag.status_text, diag.action, diag.qp_ok = STATUS_OK, "safe requested", "safe", False
            return self.command, diag
        if not est.valid:
            return self._fail(STATUS_FAILED, f"estimate invalid: {est.reason}")
        try:
            self._set_targets(est, refs, t)
        except (DCMFrequencyError, DCMInputError, WbcInputError) as exc:
            return self._fail(STATUS_FAILED, f"task targets: {exc}")
        try:
            res = self.qp.solve(est.q, est.v, raise_on_failure=False)
        except WbcInputError as exc:
            return self._fail(STATUS_FAILED, f"QP input: {exc}")
        diag.solve_time = res.timing.total_ns * 1e-9
        diag.iterations = res.iterations
        acc = res.accuracy
        diag.equality_residual = max(acc.centroidal_force, acc.centroidal_moment)
        if not res.ok:
            return self._fail(_STATUS[res.status], res.message)
        self._success(est, res)
        if res.fallback_used:
            diag.fallback_count += 1
            diag.status, diag.status_text = STATUS_INACCURATE, res.message
        else:
            diag.status, diag.status_text = STATUS_OK, "ok"
        return self.command, diag

    def _set_targets(self, est, refs: TaskReferences, t: float) -> None:
        diag = self.diagnostics
        # 1. DCM law, Eqs. (19)-(20)
        if refs.dcm_mode == DCM_FOLLOW_PLAN:
            plan = self._plans.get(refs.plan_id)
            if plan is None:
                raise DCMInputError(f"dcm_mode follow_plan but DCM plan {refs.plan_id} not received "
                                    f"(have {sorted(self._plans)})")
            s = plan.sample(t)
            xi_r, xi_r_dot, omega, omega_dot = s.xi, s.xi_dot, s.omega, s.omega_dot
        else:
            xi_r, xi_r_dot, _ = refs.dcm.sample(t)
            height = xi_r[2] - est.support_height
            if not height > 0.0:
                raise DCMFrequencyError(f"DCM reference {height:.3f} m above the support: omega undefined")
            omega, omega_dot = math.sqrt(self.gravity / height), 0.0
            if refs.dcm_mode == DCM_FREE:       # xi_r = xi, Eq. (6) about the VRP reference r_r = refs.dcm
                xi_r_dot[:2] = omega * (est.dcm[:2] - xi_r[:2])
                xi_r[:2] = est.dcm[:2]
        cmd = self.tracker.update(est.dcm, est.com, xi_r, xi_r_dot, omega, omega_dot)
        self._momentum.set_target(cmd.h_dot)
        np.copyto(diag.dcm_reference, xi_r)
        np.copyto(diag.vrp_command, cmd.r_vrp)
        np.copyto(diag.momentum_rate_desired, cmd.h_dot[:3])
        # 2. pelvis orientation, Eq. (22) angular part (linear rows have weight 0)
        R_r, w_r, dw_r = refs.pelvis_orientation.sample(t)
        R = quat_to_matrix(est.pelvis_quat)
        self._pelvis_target[3:] = self.pelvis_pid.update(R_r, w_r, dw_r, R, est.pelvis_angular_velocity)
        self._pelvis_task.set_target(self._pelvis_target)
        # 3. upper-body joints, Eq. (21)
        q_r, qd_r, qdd_r = refs.upper_body.sample(t)
        up = self._upper
        qdd_d = qdd_r + self._kp_upper * (q_r - est.joint_position[up]) + self._kd_upper * (qd_r - est.joint_velocity[up])
        for task, sel in self._joint_tasks:
            task.set_target(qdd_d[sel])
        # the frames of the Cartesian tasks below: one forward kinematics pass for all of them
        if refs.hands or refs.toe_off_side or refs.swing_side:
            pin.forwardKinematics(self.dyn.model, self._fk, est.q, est.v)
        self.hands.update(est, refs, t, self._fk)   # hands with a Cartesian target, Eq. (22)
        # 4. swing foot, Eq. (22); a foot in toe-off only once it pitches beyond its limit
        if refs.toe_off_side:
            self._limit_toe_pitch(refs)
        if refs.swing_side:
            model, data = self.dyn.model, self._fk
            fid = self._swing_fid[refs.swing_side]
            pin.updateFramePlacement(model, data, fid)
            frame = data.oMf[fid]
            twist = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            p_r, v_r, a_r = refs.swing_position.sample(t)
            Rs_r, ws_r, dws_r = refs.swing_orientation.sample(t)
            self._swing_target[:3] = self.swing_lin.update(p_r, v_r, a_r, frame.translation, twist.linear)
            self._swing_target[3:] = self.swing_ang.update(Rs_r, ws_r, dws_r, frame.rotation, twist.angular)
            task = self._swing_task[refs.swing_side]
            task.set_target(self._swing_target)
            # a foot held at rest in the air (single-support balance) is a soft task across, so the
            # QP may swing the free leg out against a push; a moving one (a lift, a step) or one held
            # below the ground (pressed down until touchdown) keeps Table 2's weight
            hovering = (t >= max(refs.swing_position.end_time, refs.swing_orientation.end_time)
                        and refs.swing_position.points[-1, 2] > est.support_height)
            if hovering != self._swing_hovering:
                task.weights = self._hover_weights if hovering else self._swing_weights
                self._swing_hovering = hovering

    def _limit_toe_pitch(self, refs: TaskReferences) -> None:
        """Toe-off: hold the pivoting foot at ``toe_pitch_limit`` once it pitches beyond it
        (``self._fk`` holds this tick's forward kinematics)."""
        model, data = self.dyn.model, self._fk
        fid = self._swing_fid[refs.toe_off_side]
        pin.updateFramePlacement(model, data, fid)
        R = data.oMf[fid].rotation
        pitch = math.asin(max(-1.0, min(1.0, -float(R[2, 0]))))         # toe down: heel lifted
        held = pitch > refs.toe_pitch_limit
        task = self._swing_task[refs.toe_off_side]
        if held != self._toe_held:
            task.weights = self._toe_weights if held else 0.0
            self.swing_ang.reset()
            self._toe_held = held
        if held:
            yaw = math.atan2(R[1, 0], R[0, 0])
            c, s = math.cos(refs.toe_pitch_limit), math.sin(refs.toe_pitch_limit)
            R_lim = yaw_rotation(yaw) @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
            w = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).angular
            self._swing_target[:3] = 0.0
            self._swing_target[3:] = self.swing_ang.update(R_lim, np.zeros(3), np.zeros(3), R, w)
            task.set_target(self._swing_target)

    def _success(self, est, res) -> None:
        cmd, diag = self.command, self.diagnostics
        qdd_j = res.qdd[6:]
        if self._filters_fresh:
            self.notch.reset(res.tau)
            self.leaky.reset(est.joint_velocity)
            self._filters_fresh = False
        np.copyto(cmd.effort, self.notch.step(res.tau))
        np.copyto(cmd.velocity, self.leaky.step(qdd_j, est.joint_velocity))
        np.copyto(cmd.position, est.joint_position)
        np.copyto(cmd.stiffness, self.config.stiffness)
        np.copyto(cmd.damping, self.config.damping)
        cmd.mode = MODE_IMPEDANCE
        self._last_good.copy_from(cmd)
        self._have_good = True
        self.failures = 0
        diag.action, diag.qp_ok = "qp", True
        np.copyto(diag.qdd_admissible, res.qdd)
        np.copyto(diag.tau_admissible, res.tau)
        if diag.contact_names != self._refs.contacts:
            diag.contact_names = self._refs.contacts
            diag.contact_forces = np.zeros((len(res.contact_frames), 3))
        np.copyto(diag.contact_forces, res.forces)
        fz = res.forces[:, 2]
        total = float(fz.sum())
        if total > 1e-6:
            diag.cop_admissible[:] = fz @ res.contact_positions / total
        else:
            diag.cop_admissible[:] = np.nan

    def _damping(self) -> None:
        cmd = self.command
        cmd.mode = MODE_DAMPING
        for name in ("effort", "velocity", "position", "stiffness", "damping"):
            getattr(cmd, name)[:] = 0.0

    def _fail(self, status: int, why: str) -> tuple[JointCommand, ControllerDiagnostics]:
        diag = self.diagnostics
        self.failures += 1
        diag.fallback_count += 1
        diag.status, diag.qp_ok = status, False
        stamp = self.command.sensor_stamp_ns
        if self._have_good and self.failures <= self.config.hold_ticks:
            self.command.copy_from(self._last_good)
            self.command.sensor_stamp_ns = stamp
            diag.action = "hold"
            diag.status_text = f"{why}; holding the last good command ({self.failures}/{self.config.hold_ticks})"
        else:
            self._damping()
            self._filters_fresh = True
            diag.action = "damping"
            diag.status_text = f"{why}; safe damping after {self.failures} failed ticks"
        diag.qdd_admissible[:] = 0.0
        return self.command, diag

    def __repr__(self) -> str:
        refs = self._refs
        return (f"WholeBodyController(contacts={len(refs.contacts) if refs else 0}, "
                f"swing={refs.swing_side if refs else ''!r}, failures={self.failures}, "
                f"fallbacks={self.diagnostics.fallback_count})")
