"""In-process closed loop for tests and benchmarks (no ROS):

    SimCore (MuJoCo, drives, sensors) → StateEstimator → Supervisor (behaviours) → WholeBodyController → SimCore
                                                            ↕ replan requests / plans
                                                      PlannerSession

at the simulator's control rate. The controller only sees sensor data through the estimator;
the simulator's ground truth is read for evaluation only (:class:`LoopStats`). This is the
same data flow as the ROS graph (sim_bridge → state_estimator → behaviour ↔ planner →
controller), with messages replaced by function calls: a replan request is answered in the
tick it is made, as the lockstep graph does.

A real-time stack that cannot keep up is emulated with ``decimation`` (the chain answers only
every n-th sensor sample) and ``latency_periods`` (a command reaches the simulator that many
periods after its sample); in between the simulator keeps applying the previous command.

:meth:`ClosedLoop.time_stages` records the wall time of every call of each stage (what
``scripts/bench.py loop`` reports as the stages' cost with no ROS in between).
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from sim_bridge.actuation import JointCommandData
from sim_bridge.core import SimCore, default_drive_params, default_params
from thor_wbc.behavior import BehaviorConfig, BehaviorInput, RequestResult, Supervisor
from thor_wbc.behavior.walk import measured_feet
from thor_wbc.controller.controller import WholeBodyController
from thor_wbc.controller.outputs import STATUS_OK
from thor_wbc.references import UPPER_BODY_JOINTS
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.evaluation import drift_xy, has_fallen, pelvis_tilt
from thor_wbc.estimation import CONTACT_NAMES, EstimatorConfig, SensorInput, StateEstimate, StateEstimator
from thor_wbc.params import load_params
from thor_wbc.planning import DCMPlanner, DCMPlannerParams, FootstepParams, FootstepPlanner, Pose2D
from thor_wbc.planning.session import MeasuredState, Plan, PlannerSession
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.trajectories import quat_to_matrix

STAGES = ("sim", "estimator", "behavior", "controller")
"""The stages :meth:`ClosedLoop.time_stages` times: simulator step, estimator step, behaviour step
(not its start), controller tick."""

PELVIS_BACK = (-0.1, 0.0, 0.0)
"""Back of the pelvis in the pelvis frame [m] (push point of the paper's Sec. 6.1 experiment)."""


@dataclass
class LoopStats:
    """Evaluation figures of a run (ground truth vs estimate; SI units).

    Attributes:
        ticks: control ticks run; sim_time: simulated time [s]; wall_time [s].
        fell: a fall was detected (:func:`thor_wbc.evaluation.has_fallen`).
        fall_time: sim time of the fall [s] (nan if none).
        com_start, com_end: true CoM at start / end [m]; com_drift_xy: max horizontal distance of
            the true CoM from its start [m].
        est_pelvis_err_max, est_com_err_max: max |estimate − truth| of pelvis position / CoM [m];
        est_pelvis_vel_err_rms: RMS |estimated − true| pelvis linear velocity [m/s]; these and
            ``dcm_err_max`` use the estimates computed (every ``decimation``-th tick).
        dcm_err_max: max |ξ_est − ξ_r| [m]; fallback_ticks: ticks with a controller fallback
            (hold or damping); qp_fallback_ticks: ticks whose QP answer was not OK as solved
            (the fallback backend's re-solve, or a failure);
        qp_time_median: median QP solve time [s]; min_pelvis_height [m].
        pelvis_tilt: true pelvis tilt from upright at the last tick [rad]; max_pelvis_tilt [rad].
    """

    ticks: int = 0
    sim_time: float = 0.0
    wall_time: float = 0.0
    fell: bool = False
    fall_time: float = math.nan
    com_start: np.ndarray = field(default_factory=lambda: np.zeros(3))
    com_end: np.ndarray = field(default_factory=lambda: np.zeros(3))
    com_drift_xy: float = 0.0
    est_pelvis_err_max: float = 0.0
    est_com_err_max: float = 0.0
    est_pelvis_vel_err_rms: float = 0.0
    dcm_err_max: float = 0.0
    fallback_ticks: int = 0
    qp_fallback_ticks: int = 0
    qp_time_median: float = math.nan
    min_pelvis_height: float = math.inf
    pelvis_tilt: float = 0.0
    max_pelvis_tilt: float = 0.0


class ClosedLoop:
    """The simulated robot with the full estimation/behaviour/control chain in one process.

    Args:
        drive_mode: "ideal" or "sea" (SEA drives; ``sea_transport`` from the sim params, default CAN).
        sim_overrides: entries replacing ``params/sim_bridge.yaml`` values (e.g. ``{"seed": 3}``).
        behavior_params, controller_path, planner_params: optional parameter overrides (the
            ``behavior`` mapping, a ``wbc_controller`` file, the ``planner`` mapping).
        decimation: the estimator/behaviour/controller chain runs on every ``decimation``-th sensor
            sample only (>= 1; 1: every sample).
        latency_periods: a command is applied ``latency_periods`` control periods after the sample
            it answers (>= 0; 0: in the same period).

    Raises:
        ValueError: ``decimation`` < 1 or ``latency_periods`` < 0 (or not integers).
    """

    def __init__(self, drive_mode: str = "ideal", sim_overrides: dict[str, Any] | None = None,
                 behavior_params: dict[str, Any] | None = None, controller_path: str | None = None,
                 decimation: int = 1, latency_periods: int = 0, planner_params: dict[str, Any] | None = None) -> None:
        if not isinstance(decimation, int) or decimation < 1:
            raise ValueError(f"decimation must be an integer >= 1, got {decimation!r}")
        if not isinstance(latency_periods, int) or latency_periods < 0:
            raise ValueError(f"latency_periods must be an integer >= 0, got {latency_periods!r}")
        self.decimation = decimation
        self.latency_periods = latency_periods
        p = default_params()
        p["drive_mode"] = drive_mode
        p.update(sim_overrides or {})
        self.sim = SimCore(p, default_drive_params() if drive_mode == "sea" else None)
        self.estimator = StateEstimator(EstimatorConfig.from_params(load_params("state_estimator")),
                                        RobotDynamics.from_mjcf())
        self.controller = WholeBodyController.from_params(path=controller_path)
        nominal = self.controller.dyn.q_nominal[7:]
        posture = nominal[[JOINT_NAMES.index(j) for j in UPPER_BODY_JOINTS]]
        self.behavior = Supervisor(BehaviorConfig.from_params(behavior_params), posture, self.controller.dyn)
        pp = planner_params if planner_params is not None else load_params("planner")
        self.planner = PlannerSession(FootstepPlanner(FootstepParams.from_params(pp["footsteps"])),
                                      DCMPlanner(DCMPlannerParams.from_params(pp["dcm"])))
        self._input = SensorInput.zeros()
        self._revision = -1
        self.stats = LoopStats()
        self._qp_times: list[float] = []
        self._vel_sq = 0.0
        self._estimates = 0
        self._started = False
        self._pending: deque[tuple[int, JointCommandData]] = deque()
        self.stage_ns: dict[str, list[int]] | None = None
        """Wall time [ns] of every call per stage of :data:`STAGES` since :meth:`time_stages`; None: not timed."""

    def time_stages(self) -> dict[str, list[int]]:
        """From now on record the wall time [ns] of every call of each stage (:data:`STAGES`) in
        :attr:`stage_ns`, emptied here; returns it (filled as the loop runs)."""
        self.stage_ns = {stage: [] for stage in STAGES}
        return self.stage_ns

    def _timed(self, stage: str, call: Callable[[Any], Any], arg: Any) -> Any:
        """``call(arg)``, its wall time added to ``stage`` when the stages are timed."""
        if self.stage_ns is None:
            return call(arg)
        t0 = time.perf_counter_ns()
        out = call(arg)
        self.stage_ns[stage].append(time.perf_counter_ns() - t0)
        return out

    # ------------------------------------------------------------------ one tick
    def _sensor_input(self) -> SensorInput:
        s, si = self.sim.sample, self._input
        si.stamp_ns = s.stamp_ns
        np.copyto(si.joint_position, s.q)
        np.copyto(si.joint_velocity, s.qd)
        si.imu_quat[:3], si.imu_quat[3] = s.imu_quat[1:], s.imu_quat[0]      # w x y z → x y z w
        np.copyto(si.imu_gyro, s.imu_gyro)
        np.copyto(si.ft_left, s.ft_left)
        np.copyto(si.ft_right, s.ft_right)
        return si

    def step(self) -> None:
        """One simulator period: on every ``decimation``-th sample estimate, behaviour and controller
        (the command is queued ``latency_periods`` ahead); apply the newest due command (else keep
        the previous one), advance the simulator and evaluate."""
        n, est = self.sim.tick, None
        if n % self.decimation == 0:
            est = self._timed("estimator", self.estimator.step, self._sensor_input())
            self._pending.append((n + self.latency_periods, self._control(est)))
        cmd = None
        while self._pending and self._pending[0][0] <= n:
            cmd = self._pending.popleft()[1]
        self._timed("sim", self.sim.step, cmd)
        self._evaluate(est)

    def _control(self, est: StateEstimate) -> JointCommandData:
        """Behaviour and controller on one estimate; returns a copy of the command.

        As the nodes in lockstep (:mod:`thor_wbc.controller.schedule`): the tick uses the
        references the behaviour stepped to on the previous estimate (the first, its start's).
        """
        inp = BehaviorInput.from_estimate(est)
        stepped = self._started
        if not stepped:
            self._apply(self.behavior.start(inp))
            self._started = True
            self.stats.com_start = self.sim.sample.com.copy()
        cmd, diag = self._timed("controller", self.controller.tick, est)
        if diag.status != STATUS_OK:
            self.stats.qp_fallback_ticks += 1
        if diag.qp_ok:
            self.estimator.set_acceleration_input(diag.qdd_admissible, est.stamp_ns)
            self._qp_times.append(diag.solve_time)
        else:
            self.stats.fallback_ticks += 1
        if stepped:
            self._timed("behavior", self.behavior.step, inp)
            for request in self.behavior.take_replan_requests():
                try:
                    self._deliver(self.planner.handle(request))
                except (ValueError, ArithmeticError) as exc:     # as the planner node answers on /planner/status
                    self.behavior.on_plan_rejected(request.stamp, str(exc))
            self._apply(self.behavior.refs)
        return JointCommandData(cmd.mode, cmd.effort.copy(), cmd.velocity.copy(), cmd.position.copy(),
                                cmd.stiffness.copy(), cmd.damping.copy(), cmd.sensor_stamp_ns)

    def _apply(self, refs) -> None:
        """New references (on change) to the controller and their contacts to the estimator."""
        if refs.revision != self._revision:
            self.controller.set_references(refs)
            self.estimator.set_contacts(CONTACT_NAMES, refs.contact_mask())
            self._revision = refs.revision

    def _deliver(self, plan: Plan) -> None:
        """A plan to the controller and the behaviour (as the planner node's topics do)."""
        self.controller.set_dcm_plan(plan.dcm, plan.plan_id)
        self.behavior.on_plan(plan)

    def walk_to(self, x: float, y: float, yaw: float) -> Plan:
        """A goal for the stance centre (world frame [m, rad]): planned from the current estimate
        and handed to the behaviour, which walks it (``walk_on_plan``); returns the plan.

        Raises:
            FootstepPlanError: the goal cannot be planned (the reason says why).
        """
        est = self.estimator.estimate
        feet = measured_feet(est.contact_positions)
        state = MeasuredState(feet["left"], feet["right"], est.dcm.copy(), est.com.copy())
        plan = self.planner.plan_goal(Pose2D(float(x), float(y), float(yaw)), state, est.stamp_ns * 1e-9)
        self._deliver(plan)
        return plan

    def _evaluate(self, est: StateEstimate | None) -> None:
        """Ground truth every tick; the estimate (``None``: none computed this tick) when valid."""
        s, st = self.sim.sample, self.stats
        st.ticks += 1
        st.sim_time = self.sim.time
        if est is not None:
            self._estimates += 1
        if est is not None and est.valid:
            st.est_pelvis_err_max = max(st.est_pelvis_err_max, float(np.linalg.norm(est.pelvis_position - s.base_pos)))
            st.est_com_err_max = max(st.est_com_err_max, float(np.linalg.norm(est.com - s.com)))
            R = quat_to_matrix(np.r_[s.base_quat[1:], s.base_quat[0]])
            self._vel_sq += float(np.sum((est.pelvis_linear_velocity - R @ s.base_linvel) ** 2))
            st.dcm_err_max = max(st.dcm_err_max, float(np.linalg.norm(
                self.controller.diagnostics.dcm_reference - est.dcm)))
        st.est_pelvis_vel_err_rms = math.sqrt(self._vel_sq / self._estimates)     # the first tick has one
        st.com_drift_xy = max(st.com_drift_xy, drift_xy(s.com, st.com_start))
        st.com_end = s.com.copy()
        st.min_pelvis_height = min(st.min_pelvis_height, float(s.base_pos[2]))
        tilt = pelvis_tilt(s.base_quat)
        st.pelvis_tilt, st.max_pelvis_tilt = tilt, max(st.max_pelvis_tilt, tilt)
        if not st.fell and has_fallen(s.base_pos[2], tilt):
            st.fell, st.fall_time = True, self.sim.time
        if self._qp_times:
            st.qp_time_median = float(np.median(self._qp_times[-2000:]))

    # ------------------------------------------------------------------ runs
    def run(self, duration: float, stop_on_fall: bool = True,
            on_tick: Callable[["ClosedLoop"], None] | None = None) -> LoopStats:
        """Run ``duration`` seconds of sim time (stops early after a fall when asked)."""
        t_end = self.sim.time + duration - 0.5 * self.sim.period
        wall = time.perf_counter()
        while self.sim.time < t_end:
            self.step()
            if on_tick is not None:
                on_tick(self)
            if stop_on_fall and self.stats.fell:
                break
        self.stats.wall_time += time.perf_counter() - wall
        return self.stats

    def run_until_state(self, state: str, timeout: float) -> bool:
        """Run until the behaviour is in ``state`` (True) or ``timeout`` sim seconds pass (False)."""
        t_end = self.sim.time + timeout
        while self.sim.time < t_end and not self.stats.fell:
            if self.behavior.state == state:
                return True
            self.step()
        return self.behavior.state == state

    def reach_single_support(self, stance: str, settle: float = 0.5, timeout: float = 8.0) -> bool:
        """Stand ``settle`` s in double support, request ``stand_<stance>`` and run until the other
        foot hovers (True) — False if the request is rejected, the robot falls or it times out."""
        self.run(settle)
        if not self.request(f"stand_{stance}").accepted:
            return False
        return self.run_until_state(f"single_support_{stance}", timeout) and not self.stats.fell

    def request(self, name: str) -> RequestResult:
        """A behaviour request (``SetBehavior``)."""
        return self.behavior.request(name)

    def push(self, force: Any, duration: float, body: str = "pelvis", point: Any = (0.0, 0.0, 0.0)) -> None:
        """Apply a world-frame force [N] for ``duration`` [s] at ``point`` (body frame) of ``body``."""
        self.sim.request_push(body, point, force, duration)

    def close(self) -> None:
        self.sim.close()
