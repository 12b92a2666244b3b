"""Behaviour node: the behaviour supervisor (stand, walk; Sec. 4.1-4.2, Fig. 4) between the
estimator, the planner and the controller.

Thin shell around :class:`thor_wbc.behavior.Supervisor`: steps every ``/state/robot`` sample,
publishes the task references when they change and the active contacts when theirs do (at
most one ``/behavior/contacts`` per sample stamp), answers each sample on ``/behavior/status``
(naming the contacts in force: ``contacts_stamp``, the estimator's lockstep key), walks the
planner's plans and asks for replans. A ``/behavior/set`` request with a stamp waits for the
first sample at or after it, so a scripted run takes it at the same sample every time. Topics: the ``behavior`` rows
of docs/interfaces.md; lockstep and real-time behaviour: docs/controller.md ("The nodes").
"""
from __future__ import annotations

import time

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from thor_msgs.msg import (BehaviorStatus, ContactState, DCMTrajectory, FootstepPlan, ReplanRequest, RobotState,
                           TaskReferences)
from thor_msgs.srv import SetBehavior

from thor_wbc.behavior import BehaviorConfig, BehaviorInput, Supervisor
from thor_wbc.behavior.supervisor import REQUESTS
from thor_wbc.behavior.config import PARAM_DOCS as BEHAVIOR_DOCS
from thor_wbc.references import UPPER_BODY_JOINTS, TaskReferences as TaskReferencesCore
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.params import NodeParams, ParamDoc
from thor_wbc.robot import CONTACT_NAMES
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.convert import cdr_stamp_ns, ns_to_stamp, stamp_to_ns, stamp_to_sec
from thor_wbc.ros.messages import EstimateFromMsg, MessageError, references_to_msg
from thor_wbc.ros.plan_messages import plan_from_msgs, replan_request_to_msg
from thor_wbc.ros.queues import SKIP_STALE_OPTION, LoopStats, declare_period, declare_skip_stale, period_option, take_queued
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params, declare_option
from thor_wbc.ros.qos import qos
from thor_wbc.ros.throttled_log import ThrottledLog

PARAMS = NodeParams("behavior", ("behavior.yaml",), BEHAVIOR_DOCS, {
    "skip_stale": SKIP_STALE_OPTION,
    "step_period": period_option("step the state machine and answer on /behavior/status only when the sample is "
                                 "this much newer than the last stepped one (real time; needs the controller's "
                                 "wait_for_behavior false)"),
    "hold_for_plan": (True, ParamDoc("lockstep: answer a sample that asked for a replan only once the plan has "
                                     "arrived (false in real time: the new plan is taken when it comes)", "bool")),
    "plan_timeout": (5.0, ParamDoc("wall time to wait for the planner's answer to a replan request before the walk "
                                   "stops", "s", gt=0.0)),
})
"""Every parameter of section ``behavior`` (:data:`thor_wbc.behavior.config.PARAM_DOCS`)."""


class BehaviorNode(Node):
    def __init__(self) -> None:
        super().__init__("behavior")
        self._log = ThrottledLog(self.get_logger(), period=2.0)
        params = declare_node_params(self, PARAMS)
        self.skip_stale = declare_skip_stale(self, PARAMS)
        self.step_gate = declare_period(self, PARAMS, "step_period")
        self.hold_for_plan = bool(declare_option(self, PARAMS, "hold_for_plan"))
        self.plan_timeout = float(declare_option(self, PARAMS, "plan_timeout"))
        dynamics = RobotDynamics.from_mjcf()
        posture = dynamics.q_nominal[7:][[JOINT_NAMES.index(j) for j in UPPER_BODY_JOINTS]]
        self.core = Supervisor(BehaviorConfig.from_params(params), posture, dynamics)
        self.read = EstimateFromMsg()
        self.revision = -1           # the core's revision last published
        # added to the core's revisions on the wire: a behaviour (re)started at sim time t numbers
        # its references from t in ms, above any revision one before it sent (at most one per sample)
        self.revision_base = 0
        self.started = False
        self.last_stamp: int | None = None          # sensor stamp [ns] of the last stepped sample
        self.last_state: bytes | None = None         # its serialised state (contact positions for references)
        self.held: int | None = None                 # stamp of a sample whose answer waits for a plan
        self.waiting: list[tuple[int, bytes]] = []   # samples that came while one was held
        self.asked_at = 0.0                          # wall time of the pending replan request
        self.steps_msgs: dict[int, FootstepPlan] = {}
        self.dcm_msgs: dict[int, DCMTrajectory] = {}
        self.seen_plans: set[int] = set()
        self.last_label = ""
        self.contacts_key: tuple | None = None       # content of the last /behavior/contacts sent
        self.contacts_stamp = ns_to_stamp(0)          # its header.stamp (BehaviorStatus.contacts_stamp)
        self.scheduled: list[tuple[int, str]] = []   # /behavior/set requests with a stamp, in stamp order
        self.pub_refs = self.create_publisher(TaskReferences, itf.REFERENCES.name, qos(itf.REFERENCES.qos))
        self.pub_contacts = self.create_publisher(ContactState, itf.CONTACTS.name, qos(itf.CONTACTS.qos))
        self.pub_status = self.create_publisher(BehaviorStatus, itf.BEHAVIOR_STATUS.name,
                                                qos(itf.BEHAVIOR_STATUS.qos))
        self.pub_replan = self.create_publisher(ReplanRequest, itf.REPLAN_REQUEST.name, qos(itf.REPLAN_REQUEST.qos))
        self.sub_state = self.create_subscription(RobotState, itf.ROBOT_STATE.name, self._on_state,
                                                  qos(itf.ROBOT_STATE.qos), raw=True)
        self.create_subscription(FootstepPlan, itf.FOOTSTEPS.name, self._on_footsteps, qos(itf.FOOTSTEPS.qos))
        self.create_subscription(DCMTrajectory, itf.DCM_TRAJECTORY.name, self._on_dcm, qos(itf.DCM_TRAJECTORY.qos))
        self.create_subscription(BehaviorStatus, itf.PLANNER_STATUS.name, self._on_planner_status,
                                 qos(itf.PLANNER_STATUS.qos))
        for topic in itf.HAND_TARGETS:
            side = topic.name.rsplit("/", 1)[1]
            self.create_subscription(PoseStamped, topic.name, lambda msg, side=side: self._on_hand_target(side, msg),
                                     qos(topic.qos))
        self.create_service(SetBehavior, "/behavior/set", self._on_request)
        self.create_timer(0.5, self._check_plan_timeout)
        self.refs_msg = TaskReferences()
        self.status_msg = BehaviorStatus(behavior="stand")
        self.stats = LoopStats()

    # -- state samples ---------------------------------------------------------------------------
    def _on_state(self, data: bytes) -> None:
        """Serialised state samples (taken raw: only the ones stepped are read)."""
        batch = [(cdr_stamp_ns(d, "sensor_stamp"), d) for d in (data, *take_queued(self.sub_state))]
        if self.skip_stale and len(batch) > 1:
            stamps = {stamp for stamp, _ in batch[:-1]}
            batch = batch[-1:]
            stamps -= {self.last_stamp, batch[0][0]}  # start-up repeats
            self.stats.skipped += len(stamps)
        self._on_samples(batch)

    def _on_samples(self, batch: list[tuple[int, bytes]]) -> None:
        """Step (or keep for later) state samples in stamp order."""
        for stamp, d in batch:
            if self.held is not None and stamp != self.held:
                self.waiting.append((stamp, d))   # stepped in order once the held sample is answered
            elif self._due(stamp):
                with self.stats.timed("state"):
                    self._step(stamp, d)

    def _due(self, stamp: int) -> bool:
        """Step (or answer again) this sample? False, counted: within ``step_period`` of the last stepped one."""
        if stamp == self.last_stamp or self.step_gate.due(stamp):
            return True
        self.stats.decimated += 1
        return False

    def _step(self, stamp: int, data: bytes) -> None:
        """Step the core on the serialised state sample ``data`` of ``stamp`` and answer it."""
        if stamp == self.last_stamp:
            # the same sample again (lockstep start-up republish): answer again, do not step twice
            if self.held is None:
                self.pub_status.publish(self.status_msg)
            return
        self.last_stamp, self.last_state = stamp, data
        try:
            est = self.read.from_cdr(data)
        except MessageError as exc:
            self._log.error("state", itf.input_rejected(itf.ROBOT_STATE.name, f"sample t={stamp * 1e-9:.4f} s "
                                                        f"ignored: {exc}"))
            return
        inp = BehaviorInput.from_estimate(est)
        self._take_scheduled(stamp)
        with self.stats.timed("core"):
            if self.started:
                self.core.step(inp)
            else:
                self.revision_base = stamp // 1_000_000
                self.core.start(inp)
                self.started = True
        for request in self.core.take_replan_requests():
            self.pub_replan.publish(replan_request_to_msg(request))
            self.asked_at = time.monotonic()
        self._publish_references()
        if self.hold_for_plan and self.core.awaiting_plan:
            self.held = stamp                        # answered once the plan is in (_adopt)
            return
        self._answer(stamp)

    def _answer(self, stamp: int) -> None:
        s = self.core.status
        st = self.status_msg
        st.header.stamp = st.sensor_stamp = ns_to_stamp(stamp)
        st.reference_revision = self.revision + self.revision_base
        st.contacts_stamp = self.contacts_stamp
        st.behavior, st.state, st.time_in_state, st.ok, st.message = (
            s.behavior, s.state, float(s.time_in_state), bool(s.ok), s.message)
        if s.state != self.last_label:           # every transition in the log (a fall, a step, safe mode)
            self.last_label = s.state
            self.get_logger().info(f"{s.behavior}: {s.state} at t={stamp * 1e-9:.3f} s: {s.message}")
        p = s.progress
        st.step_index, st.step_count, st.plan_id = p.step_index, p.step_count, p.plan_id
        st.distance_left, st.yaw_left = float(p.distance_left), float(p.yaw_left)
        with self.stats.timed("publish status"):
            self.pub_status.publish(st)
        self.stats.answered += 1

    def _publish_references(self) -> None:
        """The references, when changed, with the contact positions and friction of the last state."""
        refs: TaskReferencesCore = self.core.refs
        if refs is None or refs.revision == self.revision:
            return
        self.revision = refs.revision
        state = deserialize_message(self.last_state, RobotState)
        m = references_to_msg(refs, self.refs_msg)
        m.revision += self.revision_base
        m.header.stamp = state.sensor_stamp
        m.contacts.header.stamp = state.sensor_stamp
        m.contacts.positions = list(state.contacts.positions) if len(state.contacts.positions) == len(CONTACT_NAMES) \
            else []
        m.contacts.friction_coefficient = state.contacts.friction_coefficient
        self.pub_refs.publish(m)
        c = m.contacts
        key = (c.phase, tuple(c.active), tuple((q.x, q.y, q.z) for q in c.positions), c.friction_coefficient)
        if key != self.contacts_key:
            if self.contacts_key is not None and stamp_to_ns(c.header.stamp) == stamp_to_ns(self.contacts_stamp):
                self.get_logger().warning(f"contacts changed twice at t={stamp_to_sec(c.header.stamp):.4f} s: "
                                          "the estimator may take either")
            self.contacts_key, self.contacts_stamp = key, c.header.stamp
            self.pub_contacts.publish(c)

    # -- plans -----------------------------------------------------------------------------------
    def _on_footsteps(self, msg: FootstepPlan) -> None:
        self.steps_msgs[msg.plan_id] = msg
        self._pair(msg.plan_id)

    def _on_dcm(self, msg: DCMTrajectory) -> None:
        self.dcm_msgs[msg.plan_id] = msg
        self._pair(msg.plan_id)

    def _pair(self, plan_id: int) -> None:
        """A plan whose two messages are in: to the core (each plan once)."""
        if plan_id not in self.steps_msgs or plan_id not in self.dcm_msgs or plan_id in self.seen_plans:
            return
        steps, dcm = self.steps_msgs.pop(plan_id), self.dcm_msgs.pop(plan_id)
        for old in [k for k in (*self.steps_msgs, *self.dcm_msgs) if k < plan_id]:
            self.steps_msgs.pop(old, None)
            self.dcm_msgs.pop(old, None)
        self.seen_plans.add(plan_id)
        if not self.started:
            return                                   # a plan from before this node ran: not walked
        try:
            plan = plan_from_msgs(steps, dcm)
        except MessageError as exc:
            self.get_logger().error(f"plan {plan_id} ignored: {exc}")
            return
        if plan.request_stamp is None:
            self.get_logger().info(f"plan {plan_id}: goal ({plan.footsteps.goal.x:.3f}, {plan.footsteps.goal.y:.3f}, "
                                   f"{plan.footsteps.goal.yaw:.3f}), {len(plan.footsteps.steps)} steps")
        self.core.on_plan(plan)
        self._adopted()

    def _on_planner_status(self, msg: BehaviorStatus) -> None:
        if msg.state == "rejected" and self.core.awaiting_plan and stamp_to_ns(msg.sensor_stamp) != 0:
            self.core.on_plan_rejected(stamp_to_sec(msg.sensor_stamp), msg.message)
            self._adopted()

    def _check_plan_timeout(self) -> None:
        if self.core.awaiting_plan and time.monotonic() - self.asked_at > self.plan_timeout:
            self.core.on_plan_rejected(None, f"no answer from the planner within {self.plan_timeout:g} s")
            self._adopted()

    def _adopted(self) -> None:
        """After a plan (or its refusal): new references out, then the held answer."""
        for request in self.core.take_replan_requests():
            self.pub_replan.publish(replan_request_to_msg(request))
            self.asked_at = time.monotonic()
        self._publish_references()
        if self.held is not None and not self.core.awaiting_plan:
            stamp, self.held = self.held, None
            self._answer(stamp)
            waiting, self.waiting = self.waiting, []
            self._on_samples(waiting)

    # -- operator --------------------------------------------------------------------------------
    def _on_request(self, req: SetBehavior.Request, res: SetBehavior.Response) -> SetBehavior.Response:
        at = stamp_to_ns(req.stamp)
        if at == 0:
            result = self.core.request(req.behavior)
            res.accepted, res.reason = bool(result.accepted), result.reason
            self._log_request(req.behavior, result.accepted, result.reason)
            return res
        last = -1 if self.last_stamp is None else self.last_stamp
        if req.behavior not in REQUESTS:
            res.accepted, res.reason = False, f"unknown behaviour {req.behavior!r}; known: {list(REQUESTS)}"
        elif at <= last:
            res.accepted, res.reason = False, (f"stamp t={at * 1e-9:.4f} s is not after the last stepped sample "
                                               f"t={last * 1e-9:.4f} s")
        else:
            self.scheduled.append((at, req.behavior))
            self.scheduled.sort()
            res.accepted, res.reason = True, (f"scheduled for the first sample at or after t={at * 1e-9:.4f} s "
                                              "(checked then; the outcome goes to behavior.log and /behavior/status)")
        self._log_request(req.behavior, res.accepted, res.reason)
        return res

    def _take_scheduled(self, stamp: int) -> None:
        """Requests scheduled at or before the sample ``stamp``: taken before it is stepped."""
        while self.scheduled and self.scheduled[0][0] <= stamp:
            _, name = self.scheduled.pop(0)
            result = self.core.request(name)
            self._log_request(name, result.accepted, f"{result.reason} (scheduled, taken at t={stamp * 1e-9:.4f} s)")

    def _log_request(self, name: str, accepted: bool, reason: str) -> None:
        # one logging call per severity: rclpy refuses a second severity from the same call site
        if accepted:
            self.get_logger().info(f"request '{name}': accepted: {reason}")
        else:
            self.get_logger().warning(f"request '{name}': rejected: {reason}")

    def _on_hand_target(self, side: str, msg: PoseStamped) -> None:
        """An operator hand target (taken at the last stepped sample; the references go out with the next)."""
        p, o = msg.pose.position, msg.pose.orientation
        result = self.core.request_hand(side, msg.header.frame_id, (p.x, p.y, p.z), (o.x, o.y, o.z, o.w))
        if result.accepted:
            self.get_logger().info(f"hand target: accepted: {result.reason}")
        else:
            self.get_logger().warning(f"hand target: rejected: {result.reason}")

    def destroy_node(self) -> None:
        summary = f"behavior: {self.stats.summary()}"
        self.stats.write_record(self.get_name())
        log = self.get_logger()
        super().destroy_node()
        log.info(summary)   # after the node is gone: no rosout publish on a shut-down context


def main() -> None:
    run_node(BehaviorNode)


if __name__ == "__main__":
    main()
