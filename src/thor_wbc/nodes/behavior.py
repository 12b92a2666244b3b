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
"""
from __future__ import annotations

from rclpy.node import Node
from thor_msgs.msg import BehaviorStatus, ContactState, RobotState, TaskReferences
from thor_msgs.srv import SetBehavior

from thor_wbc.behavior import BehaviorConfig, BehaviorInput, StandBehavior
from thor_wbc.controller.references import UPPER_BODY_JOINTS
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.estimation.contacts import CONTACT_NAMES
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.messages import EstimateFromMsg, MessageError, references_to_msg
from thor_wbc.nodes.queues import LoopStats, declare_skip_stale, take_queued
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params
from thor_wbc.ros.qos import qos


class BehaviorNode(Node):
    def __init__(self) -> None:
        super().__init__("behavior")
        params = declare_node_params(self)
        self.skip_stale = declare_skip_stale(self)
        nominal = RobotDynamics.from_mjcf().q_nominal[7:]
        posture = nominal[[JOINT_NAMES.index(j) for j in UPPER_BODY_JOINTS]]
        self.core = StandBehavior(BehaviorConfig.from_params(params), posture)
        self.read = EstimateFromMsg()
        self.revision = -1
        self.started = False
        self.last_stamp: tuple[int, int] | None = None
        self.pub_refs = self.create_publisher(TaskReferences, itf.REFERENCES.name, qos(itf.REFERENCES.qos))
        self.pub_contacts = self.create_publisher(ContactState, itf.CONTACTS.name, qos(itf.CONTACTS.qos))
        self.pub_status = self.create_publisher(BehaviorStatus, itf.BEHAVIOR_STATUS.name,
                                                qos(itf.BEHAVIOR_STATUS.qos))
        self.sub_state = self.create_subscription(RobotState, itf.ROBOT_STATE.name, self._on_state,
                                                  qos(itf.ROBOT_STATE.qos))
        self.create_service(SetBehavior, "/behavior/set", self._on_request)
        self.refs_msg = TaskReferences()
        self.status_msg = BehaviorStatus(behavior="stand")
        self.stats = LoopStats()

    def _on_state(self, msg: RobotState) -> None:
        msgs = [msg, *take_queued(self.sub_state)]
        if self.skip_stale and len(msgs) > 1:
            stamps = {(m.sensor_stamp.sec, m.sensor_stamp.nanosec) for m in msgs[:-1]}
            msgs = msgs[-1:]
            stamps -= {self.last_stamp, (msgs[0].sensor_stamp.sec, msgs[0].sensor_stamp.nanosec)}  # start-up repeats
            self.stats.skipped += len(stamps)
        for m in msgs:
            with self.stats.timed("state"):
                self._step(m)

    def _step(self, msg: RobotState) -> None:
        stamp = (msg.sensor_stamp.sec, msg.sensor_stamp.nanosec)
        if stamp == self.last_stamp:
            # the same sample again (lockstep start-up republish): answer again, do not step twice
            self.pub_status.publish(self.status_msg)
            return
        self.last_stamp = stamp
        try:
            est = self.read(msg)
        except MessageError as exc:
            self.get_logger().error(f"state sample ignored: {exc}", throttle_duration_sec=2.0)
            return
        inp = BehaviorInput.from_estimate(est)
        refs = self.core.step(inp) if self.started else self.core.start(inp)
        self.started = True
        if refs.revision != self.revision:
            self.revision = refs.revision
            m = references_to_msg(refs, self.refs_msg)
            m.header.stamp = msg.sensor_stamp
            m.contacts.header.stamp = msg.sensor_stamp
            m.contacts.positions = list(msg.contacts.positions) if len(msg.contacts.positions) == len(CONTACT_NAMES) \
                else []
            m.contacts.friction_coefficient = msg.contacts.friction_coefficient
            self.pub_refs.publish(m)
            self.pub_contacts.publish(m.contacts)
        s = self.core.status
        st = self.status_msg
        st.header.stamp = msg.sensor_stamp
        st.sensor_stamp = msg.sensor_stamp
        st.reference_revision = self.revision
        st.behavior, st.state, st.time_in_state, st.ok, st.message = (
            s.behavior, s.state, float(s.time_in_state), bool(s.ok), s.message)
        with self.stats.timed("publish status"):
            self.pub_status.publish(st)
        self.stats.answered += 1

    def _on_request(self, req: SetBehavior.Request, res: SetBehavior.Response) -> SetBehavior.Response:
        result = self.core.request(req.behavior)
        res.accepted, res.reason = bool(result.accepted), result.reason
        log = self.get_logger().info if result.accepted else self.get_logger().warning
        log(f"request '{req.behavior}': {'accepted' if result.accepted else 'rejected'}: {result.reason}")
        return res

    def destroy_node(self) -> None:
        self.get_logger().info(f"behavior: {self.stats.summary()}")
        super().destroy_node()


def main() -> None:
    run_node(BehaviorNode)


if __name__ == "__main__":
    main()
