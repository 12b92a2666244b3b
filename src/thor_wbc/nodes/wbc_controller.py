"""Whole-body controller node (Sec. 3-4, 5.1.1): state + task references → joint command.

Thin shell around :class:`thor_wbc.controller.controller.WholeBodyController`: one tick per
``/state/robot`` sample (the DCM law, Eqs. 19-20; task PD laws, 21-22; the QP, 12-18; the torque
notch, 23; the leaky integrator, 24), published on ``/joint_command`` and ``/wbc/diagnostics``.
Topics: the ``wbc_controller`` rows of docs/interfaces.md; lockstep and real-time behaviour:
docs/controller.md ("The nodes").
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.node import Node
from thor_msgs.msg import BehaviorStatus, ControllerDiagnostics, DCMTrajectory, JointCommand, RobotState
from thor_msgs.msg import TaskReferences as TaskReferencesMsg

from thor_wbc.controller.config import PARAM_DOCS as CONTROLLER_DOCS, ControllerConfig
from thor_wbc.controller.controller import ControllerError, WholeBodyController, controller_dynamics
from thor_wbc.controller.schedule import ReferenceSchedule
from thor_wbc.params import NodeParams, ParamDoc
from thor_wbc.references import DCM_FOLLOW_PLAN
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.convert import FloatArray, cdr_stamp_ns, ns_to_stamp, set_vectors, stamp_to_ns
from thor_wbc.ros.messages import (EstimateFromMsg, JointCommandWriter, MessageError, dcm_trajectory_from_msg,
                                   references_from_msg)
from thor_wbc.ros.queues import (SKIP_STALE_OPTION, LoopStats, declare_period, declare_skip_stale, period_option,
                                 set_polled, take_queued)
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params, declare_option
from thor_wbc.ros.qos import qos
from thor_wbc.ros.throttled_log import ThrottledLog
from thor_wbc.wbc.config import PARAM_DOCS as QP_DOCS
from thor_wbc.wbc.defaults import WEIGHT_DOCS

PARAMS = NodeParams("wbc_controller", ("wbc_controller.yaml",), {**QP_DOCS, **WEIGHT_DOCS, **CONTROLLER_DOCS}, {
    "wait_for_behavior": (True, ParamDoc("tick a state sample with the references /behavior/status answered the "
                                         "previous sample with, once they are in (lockstep: independent of timing, "
                                         "and the behaviour steps beside the tick); false: use the newest references at once "
                                         "(real time)", "bool")),
    "skip_stale": SKIP_STALE_OPTION,
    "diagnostics_period": period_option("publish /wbc/diagnostics only for a tick this much newer than the last "
                                        "published one (/joint_command: every tick)"),
})
"""Every parameter of section ``wbc_controller``: the QP's (:data:`thor_wbc.wbc.config.PARAM_DOCS`, the task
weights of :data:`thor_wbc.wbc.defaults.WEIGHT_DOCS`) and the controller core's
(:data:`thor_wbc.controller.config.PARAM_DOCS`)."""


def _point(target, v) -> None:
    target.x, target.y, target.z = float(v[0]), float(v[1]), float(v[2])


class WbcControllerNode(Node):
    def __init__(self) -> None:
        super().__init__("wbc_controller")
        self._log = ThrottledLog(self.get_logger(), period=2.0)
        params = declare_node_params(self, PARAMS)
        self.wait_for_behavior = bool(declare_option(self, PARAMS, "wait_for_behavior"))
        self.skip_stale = declare_skip_stale(self, PARAMS)
        self.diag_gate = declare_period(self, PARAMS, "diagnostics_period")
        config = ControllerConfig.from_params(params)
        self.core = WholeBodyController(controller_dynamics(*config.contact_inset), config, params)
        self.read = EstimateFromMsg()
        self.schedule = ReferenceSchedule()          # lockstep: which references tick which sample
        self.states: dict[int, bytes] = {}           # stamp → serialised state sample (read when ticked)
        self.last_tick = -1
        self.pub_cmd = self.create_publisher(JointCommand, itf.JOINT_COMMAND.name, qos(itf.JOINT_COMMAND.qos))
        self.pub_diag = self.create_publisher(ControllerDiagnostics, itf.WBC_DIAG.name, qos(itf.WBC_DIAG.qos))
        self.sub_state = self.create_subscription(RobotState, itf.ROBOT_STATE.name, self._on_state,
                                                  qos(itf.ROBOT_STATE.qos), raw=True)
        self.create_subscription(TaskReferencesMsg, itf.REFERENCES.name, self._on_references,
                                 qos(itf.REFERENCES.qos))
        self.sub_status = self.create_subscription(BehaviorStatus, itf.BEHAVIOR_STATUS.name, self._on_status,
                                                   qos(itf.BEHAVIOR_STATUS.qos))
        if not self.wait_for_behavior:               # nothing reads the answers: no wake for each (real time)
            set_polled(self.sub_status, True)
        self.create_subscription(DCMTrajectory, itf.DCM_TRAJECTORY.name, self._on_plan, qos(itf.DCM_TRAJECTORY.qos))
        self.write_cmd = JointCommandWriter()
        self.cmd_data = b""                          # the last /joint_command sent, serialised
        self.diag_msg = ControllerDiagnostics()
        n = len(JOINT_NAMES)
        self.buf_qdd, self.buf_tau = FloatArray(n + 6), FloatArray(n)
        self.stats = LoopStats()

    # -- inputs ----------------------------------------------------------------------------------
    def _on_references(self, msg: TaskReferencesMsg) -> None:
        try:
            refs = references_from_msg(msg)
        except (MessageError, ValueError) as exc:
            self.get_logger().error(itf.input_rejected(itf.REFERENCES.name, str(exc)))
            return
        if self.wait_for_behavior:
            self.schedule.add_references(refs)
        else:
            self.core.set_references(refs)
        self._try_ticks()

    def _on_plan(self, msg: DCMTrajectory) -> None:
        try:
            self.core.set_dcm_plan(dcm_trajectory_from_msg(msg), msg.plan_id)
        except MessageError as exc:
            self.get_logger().error(itf.input_rejected(itf.DCM_TRAJECTORY.name, f"plan {msg.plan_id}: {exc}"))
            return
        self._try_ticks()

    def _on_status(self, msg: BehaviorStatus) -> None:
        for m in (msg, *take_queued(self.sub_status)):
            self.schedule.answer(stamp_to_ns(m.sensor_stamp), m.reference_revision)
        self._try_ticks()

    def _on_state(self, data: bytes) -> None:
        for d in (data, *take_queued(self.sub_state)):
            self.states[cdr_stamp_ns(d, "sensor_stamp")] = d
        self._try_ticks()

    # -- ticking ---------------------------------------------------------------------------------
    def _ready(self, stamp: int) -> bool:
        if not self.wait_for_behavior:
            return self.core.references is not None
        revision = self.schedule.governing(stamp, self.last_tick)
        refs = None if revision is None else self.schedule.ready(revision)
        if refs is None:
            return False
        # the DCM plan the references follow (published before them, but on its own topic)
        return refs.dcm_mode != DCM_FOLLOW_PLAN or self.core.has_plan(refs.plan_id)

    def _apply_references(self, stamp: int) -> None:
        """Lockstep: hand the core the revisions up to the one that governs ``stamp``'s tick."""
        for refs in self.schedule.release(self.schedule.governing(stamp, self.last_tick)):
            self.core.set_references(refs)

    def _try_ticks(self) -> None:
        """Tick the ready samples in stamp order (``skip_stale``: only the newest ready one)."""
        if self.skip_stale:
            newest = max((s for s in self.states if s > self.last_tick and self._ready(s)), default=None)
            for stamp in [s for s in self.states if newest is not None and s < newest]:
                del self.states[stamp]
                if stamp != self.last_tick:
                    self.stats.skipped += 1
        for stamp in sorted(self.states):
            if stamp <= self.last_tick:
                if stamp == self.last_tick:  # the same sample again (start-up republish): answer again
                    self.pub_cmd.publish(self.cmd_data)
                    if self.diag_gate.last_ns == stamp:
                        self.pub_diag.publish(self.diag_msg)
                del self.states[stamp]
                continue
            if not self._ready(stamp):
                break
            if self.wait_for_behavior:
                if self.schedule.missed(self.last_tick):
                    self.get_logger().warning(f"the behaviour did not answer t={self.last_tick * 1e-9:.4f} s (it missed "
                                              f"that state sample): the tick of t={stamp * 1e-9:.4f} s takes its next "
                                              "answer; this run is not reproducible from here")
                self._apply_references(stamp)
            with self.stats.timed("tick"):
                self._tick(stamp, self.states.pop(stamp))
            self.last_tick = stamp
            self.stats.answered += 1
        self.schedule.forget_before(self.last_tick)

    def _tick(self, stamp: int, data: bytes) -> None:
        """One control tick on the serialised state sample ``data`` of ``stamp``."""
        try:
            est = self.read.from_cdr(data)
            with self.stats.timed("core"):
                cmd, diag = self.core.tick(est)
        except (MessageError, ControllerError) as exc:
            why = f"tick at {stamp * 1e-9:.4f} s failed: {exc}"
            self._log.error("tick", itf.input_rejected(itf.ROBOT_STATE.name, why) if isinstance(exc, MessageError)
                            else why)
            self.core.command.sensor_stamp_ns = stamp
            cmd, diag = self.core.command, self.core.diagnostics
            cmd.mode = JointCommand.MODE_DAMPING
        self._publish(stamp, cmd, diag)

    def _publish(self, stamp: int, cmd, diag) -> None:
        with self.stats.timed("publish command"):
            self.cmd_data = self.write_cmd(stamp, cmd)
            self.pub_cmd.publish(self.cmd_data)
        if self.diag_gate.due(stamp):
            self._publish_diagnostics(ns_to_stamp(stamp), diag)

    def _publish_diagnostics(self, stamp: Time, diag) -> None:
        d = self.diag_msg
        d.header.stamp = stamp
        d.sensor_stamp = stamp
        d.status, d.status_text = int(diag.status), diag.status_text
        d.fallback_count, d.solve_time, d.iterations = int(diag.fallback_count), float(diag.solve_time), \
            int(diag.iterations)
        d.equality_residual = float(diag.equality_residual)
        for field, value in (("dcm", diag.dcm), ("dcm_reference", diag.dcm_reference),
                             ("vrp_command", diag.vrp_command), ("cop_admissible", diag.cop_admissible)):
            _point(getattr(d, field), value)
        _point(d.momentum_rate_desired, diag.momentum_rate_desired)
        # the estimator's Kalman filters take q̈_a as input only from ticks whose QP answer was used
        d.qdd_admissible = self.buf_qdd.set(diag.qdd_admissible) if diag.qp_ok else []
        d.tau_admissible = self.buf_tau.set(diag.tau_admissible)
        if len(d.contact_names) != len(diag.contact_names) or tuple(d.contact_names) != tuple(diag.contact_names):
            d.contact_names = list(diag.contact_names)
        d.contact_forces = set_vectors(d.contact_forces, np.reshape(diag.contact_forces, (-1, 3)))
        with self.stats.timed("publish diagnostics"):
            self.pub_diag.publish(d)

    def destroy_node(self) -> None:
        summary = f"wbc_controller: {self.stats.summary()}"
        self.stats.write_record(self.get_name())
        log = self.get_logger()
        super().destroy_node()
        log.info(summary)   # after the node is gone: no rosout publish on a shut-down context


def main() -> None:
    run_node(WbcControllerNode)


if __name__ == "__main__":
    main()
