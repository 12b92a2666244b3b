"""Behaviour node: the stand state machine (Sec. 4.1) between the estimator and the controller.

Thin shell around :class:`thor_wbc.behavior.StandBehavior` (rows ``behavior`` of
docs/interfaces.md). Every ``/state/robot`` sample is stepped once; when the task references
change (a new revision) they are published on ``/behavior/references`` and the active
contacts on ``/behavior/contacts`` (both latched), then ``/behavior/status`` answers the
sample with its ``sensor_stamp`` and the revision in force — the controller waits for that
answer in lockstep, so which references a tick uses never depends on process timing.
Operator requests arrive on the ``/behavior/set`` service and are accepted or rejected with
a reason by the core. State samples already queued are taken at once and stepped in order, or,
with ``skip_stale`` (real time, the loop slower than the sensor rate), only the newest, the
skipped ones counted (:mod:`thor_wbc.nodes.queues`).

``step_period`` (real time; 0 = every sample): a sample less than that much sim time after the
last stepped one is neither stepped nor answered, and counted as decimated. The state machine is
supervisory and the references are trajectories the controller samples by time, so 100 Hz is
enough; a controller that waits for every answer (``wait_for_behavior``, lockstep) must not be
paired with it, it would wait forever for a sample that is not answered. State samples are taken
serialised and only the stepped ones are read, straight from the CDR bytes
(``EstimateFromMsg.from_cdr``; rclpy's decoding of a ``RobotState`` costs ~0.1 ms, done only
when new references echo the state's contacts).
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.serialization import deserialize_message
from thor_msgs.msg import BehaviorStatus, ContactState, RobotState, TaskReferences
from thor_msgs.srv import SetBehavior

from thor_wbc.behavior import BehaviorConfig, BehaviorInput, StandBehavior
from thor_wbc.controller.references import UPPER_BODY_JOINTS, TaskReferences as TaskReferencesCore
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.estimation.contacts import CONTACT_NAMES
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.convert import cdr_stamp_ns, ns_to_stamp
from thor_wbc.ros.messages import EstimateFromMsg, MessageError, references_to_msg
from thor_wbc.nodes.queues import LoopStats, declare_period, declare_skip_stale, take_queued
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params
from thor_wbc.ros.qos import qos
from thor_wbc.ros.throttled_log import ThrottledLog


class BehaviorNode(Node):
    def __init__(self) -> None:
        super().__init__("behavior")
        self._log = ThrottledLog(self.get_logger(), period=2.0)
        params = declare_node_params(self)
        self.skip_stale = declare_skip_stale(self)
        self.step_gate = declare_period(
            self, "step_period", "step the state machine and answer on /behavior/status only when the sample is "
                                 "this much newer than the last stepped one (real time; needs the controller's "
                                 "wait_for_behavior false)")
        nominal = RobotDynamics.from_mjcf().q_nominal[7:]
        posture = nominal[[JOINT_NAMES.index(j) for j in UPPER_BODY_JOINTS]]
        self.core = StandBehavior(BehaviorConfig.from_params(params), posture)
        self.read = EstimateFromMsg()
        self.revision = -1
        self.started = False
        self.last_stamp: int | None = None          # sensor stamp [ns] of the last stepped sample
        self.pub_refs = self.create_publisher(TaskReferences, itf.REFERENCES.name, qos(itf.REFERENCES.qos))
        self.pub_contacts = self.create_publisher(ContactState, itf.CONTACTS.name, qos(itf.CONTACTS.qos))
        self.pub_status = self.create_publisher(BehaviorStatus, itf.BEHAVIOR_STATUS.name,
                                                qos(itf.BEHAVIOR_STATUS.qos))
        self.sub_state = self.create_subscription(RobotState, itf.ROBOT_STATE.name, self._on_state,
                                                  qos(itf.ROBOT_STATE.qos), raw=True)
        self.create_service(SetBehavior, "/behavior/set", self._on_request)
        self.refs_msg = TaskReferences()
        self.status_msg = BehaviorStatus(behavior="stand")
        self.stats = LoopStats()

    def _on_state(self, data: bytes) -> None:
        """Serialised state samples (taken raw: only the ones stepped are read)."""
        batch = [(cdr_stamp_ns(d, "sensor_stamp"), d) for d in (data, *take_queued(self.sub_state))]
        if self.skip_stale and len(batch) > 1:
            stamps = {stamp for stamp, _ in batch[:-1]}
            batch = batch[-1:]
            stamps -= {self.last_stamp, batch[0][0]}  # start-up repeats
            self.stats.skipped += len(stamps)
        for stamp, d in batch:
            if self._due(stamp):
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
            self.pub_status.publish(self.status_msg)
            return
        self.last_stamp = stamp
        try:
            est = self.read.from_cdr(data)
        except MessageError as exc:
            self._log.error("state", f"state sample ignored: {exc}")
            return
        inp = BehaviorInput.from_estimate(est)
        with self.stats.timed("core"):
            refs = self.core.step(inp) if self.started else self.core.start(inp)
        self.started = True
        if refs.revision != self.revision:
            self.revision = refs.revision
            self._publish_references(refs, deserialize_message(data, RobotState))
        s = self.core.status
        st = self.status_msg
        st.header.stamp = st.sensor_stamp = ns_to_stamp(stamp)
        st.reference_revision = self.revision
        st.behavior, st.state, st.time_in_state, st.ok, st.message = (
            s.behavior, s.state, float(s.time_in_state), bool(s.ok), s.message)
        with self.stats.timed("publish status"):
            self.pub_status.publish(st)
        self.stats.answered += 1

    def _publish_references(self, refs: TaskReferencesCore, state: RobotState) -> None:
        """The new references, with the contact positions and friction of the state they were made from."""
        m = references_to_msg(refs, self.refs_msg)
        m.header.stamp = state.sensor_stamp
        m.contacts.header.stamp = state.sensor_stamp
        m.contacts.positions = list(state.contacts.positions) if len(state.contacts.positions) == len(CONTACT_NAMES) \
            else []
        m.contacts.friction_coefficient = state.contacts.friction_coefficient
        self.pub_refs.publish(m)
        self.pub_contacts.publish(m.contacts)

    def _on_request(self, req: SetBehavior.Request, res: SetBehavior.Response) -> SetBehavior.Response:
        result = self.core.request(req.behavior)
        res.accepted, res.reason = bool(result.accepted), result.reason
        # one logging call per severity: rclpy refuses a second severity from the same call site
        if result.accepted:
            self.get_logger().info(f"request '{req.behavior}': accepted: {result.reason}")
        else:
            self.get_logger().warning(f"request '{req.behavior}': rejected: {result.reason}")
        return res

    def destroy_node(self) -> None:
        self.get_logger().info(f"behavior: {self.stats.summary()}")
        super().destroy_node()


def main() -> None:
    run_node(BehaviorNode)


if __name__ == "__main__":
    main()
