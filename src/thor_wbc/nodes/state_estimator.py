"""ROS 2 node ``state_estimator``: Sec. 5.2 (Eqs. 28-30) around :class:`thor_wbc.estimation.StateEstimator`.

Collects the four sensor messages of each sample (``/joint_states``, ``/imu``, ``/ft/left``,
``/ft/right``) and answers every complete sample once, in stamp order, with ``/state/robot`` and
``/state/odom``. In lockstep (``lockstep_inputs``) sample k is answered with the controller's q̈
(``/wbc/diagnostics``) and the behaviour's contact set (``/behavior/status`` → ``contacts_stamp``
→ ``/behavior/contacts``) of the sample answered before it, waiting for them if need be, so the
answer does not depend on arrival order (:class:`thor_wbc.ros.keyed_inputs.KeyedInputs`); in
real time the newest that has arrived is taken. Topics: the ``state_estimator`` rows of
docs/interfaces.md; synchronisation, waking, real time and parameters: docs/state_estimation.md.
"""
from __future__ import annotations

import struct

import numpy as np
from rclpy.node import Node

from thor_wbc.estimation import (AccelerationInputError, ContactNameError, EstimatorConfig, JointNameError,
                                 SensorInput, StateEstimate, StateEstimator, joint_index)
from thor_wbc.estimation.config import PARAM_DOCS as ESTIMATOR_DOCS
from thor_wbc.params import NodeParams, ParamDoc
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros.queues import (SKIP_STALE_OPTION, CompletingTopicWake, LoopStats, declare_period,
                                   declare_skip_stale, period_option, take_queued)
from thor_wbc.ros.convert import CdrReader, cdr_stamp_ns, ns_to_stamp, stamp_to_ns
from thor_wbc.ros.interfaces import STATE_ESTIMATOR, input_rejected
from thor_wbc.ros.keyed_inputs import KeyedInputs
from thor_wbc.ros.messages import RobotStateWriter
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params, declare_option
from thor_wbc.ros.qos import qos
from thor_wbc.ros.throttled_log import ThrottledLog

NAME = STATE_ESTIMATOR.name

PARAMS = NodeParams(NAME, ("state_estimator.yaml",), {
    **ESTIMATOR_DOCS,
    "sync_queue": ParamDoc("incomplete sensor samples (stamps) kept while waiting for their other topics", "-", ge=1),
    "world_frame": ParamDoc("header.frame_id of /state/robot and /state/odom", "string"),
    "base_frame": ParamDoc("child_frame_id of /state/odom", "string"),
}, {
    "skip_stale": SKIP_STALE_OPTION,
    "lockstep_inputs": (True, ParamDoc("answer sample k with the q̈ (/wbc/diagnostics) and the contact set "
                                       "(/behavior/status, /behavior/contacts) produced for the sample answered before "
                                       "it, waiting for them (lockstep: reproducible); false: the newest arrived "
                                       "(real time)", "bool")),
    "lockstep_input_timeout": (3.0, ParamDoc("lockstep_inputs: wall time to wait for one of them before it is "
                                             "taken as it arrives from then on (logged once: a node that does not "
                                             "publish it)", "s", gt=0.0)),
    "odometry_period": period_option("publish /state/odom only for a sample this much newer than the last one "
                                     "sent (/state/robot: every sample)"),
})
"""Every parameter of the node: the core's (:data:`thor_wbc.estimation.config.PARAM_DOCS`) and the node's own."""

SENSOR_TOPICS = ("/joint_states", "/imu", "/ft/left", "/ft/right")


def _vec(target, values) -> None:
    target.x, target.y, target.z = (float(v) for v in values)


class StateEstimatorNode(Node):
    """Thin ROS shell: topics, parameters, per-stamp synchronisation; the algorithm is in the core."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self._log = ThrottledLog(self.get_logger(), period=2.0)
        from geometry_msgs.msg import WrenchStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import Imu, JointState
        from thor_msgs.msg import BehaviorStatus, ContactState, ControllerDiagnostics, RobotState

        params = declare_node_params(self, PARAMS)
        self.estimator = StateEstimator(EstimatorConfig.from_params(params))
        self._sync_queue = int(params["sync_queue"])
        self._skip_stale = declare_skip_stale(self, PARAMS)
        self._odom_gate = declare_period(self, PARAMS, "odometry_period")
        self._keyed = KeyedInputs(("/wbc/diagnostics", "/behavior/status", "/behavior/contacts"),
                                  float(declare_option(self, PARAMS, "lockstep_input_timeout")),
                                  self.get_logger().error) \
            if declare_option(self, PARAMS, "lockstep_inputs") else None
        self._ready: list[tuple[int, list]] = []       # complete samples waiting for their keyed inputs
        self._contacts_applied = -1                    # header.stamp of the contact set in the estimator

        types = {"/joint_states": JointState, "/imu": Imu, "/ft/left": WrenchStamped, "/ft/right": WrenchStamped,
                 "/behavior/contacts": ContactState, "/wbc/diagnostics": ControllerDiagnostics,
                 "/behavior/status": BehaviorStatus, "/state/robot": RobotState, "/state/odom": Odometry}
        topics = {t.name: t for t in (*STATE_ESTIMATOR.publishes, *STATE_ESTIMATOR.subscribes)}
        if set(topics) != set(types):
            raise RuntimeError(f"contract topics {sorted(topics)} differ from the node's {sorted(types)}")
        self._pub_state = self.create_publisher(RobotState, "/state/robot", qos(topics["/state/robot"].qos))
        self._pub_odom = self.create_publisher(Odometry, "/state/odom", qos(topics["/state/odom"].qos))
        self._sensor_subs = [
            self.create_subscription(types[name], name, lambda data, slot=slot: self._on_sensor(slot, data),
                                     qos(topics[name].qos), raw=True)
            for slot, name in enumerate(SENSOR_TOPICS)]
        self._wake = CompletingTopicWake(self._sensor_subs)
        self.create_subscription(ContactState, "/behavior/contacts", self._on_contacts,
                                 qos(topics["/behavior/contacts"].qos))
        self._diag_sub = self.create_subscription(ControllerDiagnostics, "/wbc/diagnostics", self._on_diagnostics,
                                                  qos(topics["/wbc/diagnostics"].qos))
        self.create_subscription(BehaviorStatus, "/behavior/status", self._on_status,
                                 qos(topics["/behavior/status"].qos))
        if self._keyed is not None:
            from rclpy.clock import Clock, ClockType    # wall time: sim time stands still while it waits
            self.create_timer(0.2, self._try_ready, clock=Clock(clock_type=ClockType.STEADY_TIME))
        services = {s.name for s in STATE_ESTIMATOR.services}
        if services != {"/state_estimator/reset"}:
            raise RuntimeError(f"contract services {sorted(services)} differ from the node's")
        from std_srvs.srv import Trigger
        self.create_service(Trigger, "/state_estimator/reset", self._on_reset)

        self._pending: dict[int, list] = {}
        self._last_answered = -1
        self._last_published = -1
        self._names_cdr = b""                   # serialised JointState.name of the current permutation
        self._n_names = len(JOINT_NAMES)
        self._perm = np.arange(len(JOINT_NAMES))
        self._input = SensorInput.zeros()
        self.dropped = 0
        self.rejected = 0
        self.down_samples = 0                         # samples answered with the robot down (no DCM)
        self.stats = LoopStats()
        self._write_state = RobotStateWriter(params["world_frame"], self.estimator.estimate.contact_names)
        self._state = b""                             # the last /state/robot sent, serialised
        self._odom = Odometry()
        self._odom.header.frame_id = params["world_frame"]
        self._odom.child_frame_id = params["base_frame"]
        self.get_logger().info(f"{NAME} up: dt={self.estimator.config.dt} s, {self.estimator.kalman!r}")

    # ------------------------------------------------------------------ inputs
    def _on_reset(self, req, resp):
        """``/state_estimator/reset``: forget the latched contacts and filter states (after ``/sim/reset``)."""
        self.estimator.reset()
        xy = self.estimator.config.initial_pelvis_xy
        resp.success = True
        resp.message = (f"estimate re-initialised at the next sample: pelvis x, y = {xy[0]:g}, {xy[1]:g} m, "
                        f"soles at z = {self.estimator.config.initial_ground_height:g} m")
        self.get_logger().info(f"/state_estimator/reset: {resp.message}")
        return resp

    def _on_contacts(self, msg) -> None:
        if self._keyed is None:
            self._set_contacts(msg)
            return
        self._keyed.put("/behavior/contacts", stamp_to_ns(msg.header.stamp), msg)
        self._try_ready()

    def _set_contacts(self, msg) -> None:
        try:
            self.estimator.set_contacts(list(msg.names), list(msg.active), msg.friction_coefficient)
        except ContactNameError as exc:
            self.get_logger().error(input_rejected("/behavior/contacts", str(exc)))

    def _on_status(self, msg) -> None:
        if self._keyed is not None:
            self._keyed.put("/behavior/status", stamp_to_ns(msg.sensor_stamp), stamp_to_ns(msg.contacts_stamp))
            self._try_ready()

    def _on_diagnostics(self, msg) -> None:
        if self._keyed is not None:
            for m in (msg, *take_queued(self._diag_sub)):
                self._keyed.put("/wbc/diagnostics", stamp_to_ns(m.sensor_stamp), m)
            self._try_ready()
            return
        queued = take_queued(self._diag_sub)          # real time: only the newest input u matters
        if queued:
            msg = queued[-1]
        self._set_acceleration_input(msg)

    def _set_acceleration_input(self, msg) -> None:
        if len(msg.qdd_admissible) == 0:
            return                                   # the QP gave no accelerations this tick: u = 0 after timeout
        try:
            self.estimator.set_acceleration_input(np.asarray(msg.qdd_admissible), stamp_to_ns(msg.sensor_stamp))
        except AccelerationInputError as exc:
            self._log.error("diagnostics", input_rejected("/wbc/diagnostics", str(exc)))

    def _try_ready(self) -> None:
        """Answer the complete samples whose keyed inputs (those of the sample answered before) are in."""
        while self._ready:
            prev = self._last_published
            if prev < 0:
                self._take_newest()                     # the first sample: whatever came before it
            elif not self._take_keyed(prev):
                return
            stamp, entry = self._ready.pop(0)
            with self.stats.timed("sample"):
                self._answer(stamp, entry)

    def _apply_contacts(self, msg) -> None:
        self._set_contacts(msg)
        self._contacts_applied = stamp_to_ns(msg.header.stamp)

    def _take_newest(self) -> None:
        contacts = self._keyed.newest("/behavior/contacts")
        if contacts is not None:
            self._apply_contacts(contacts)
        diag = self._keyed.newest("/wbc/diagnostics")
        if diag is not None:
            self._set_acceleration_input(diag)

    def _take_keyed(self, prev: int) -> bool:
        """Set the q̈ and contact set produced for sample ``prev``; False while one is still to come
        (an input nobody publishes is not waited for: the estimator alone, a stand-in without it)."""
        k = self._keyed
        ok_diag, diag = k.get("/wbc/diagnostics", prev, lambda: self.count_publishers("/wbc/diagnostics") > 0)
        ok_status, contacts_stamp = k.get("/behavior/status", prev,
                                          lambda: self.count_publishers("/behavior/status") > 0)
        if not (ok_diag and ok_status):
            return False
        contacts = None
        if contacts_stamp is None or "/behavior/status" in k.given_up:
            contacts = k.newest("/behavior/contacts")     # no key: the newest contact set
        elif contacts_stamp != self._contacts_applied:
            ok, contacts = k.get("/behavior/contacts", contacts_stamp,
                                 lambda: self.count_publishers("/behavior/contacts") > 0)
            if not ok:
                return False
        if contacts is not None and stamp_to_ns(contacts.header.stamp) != self._contacts_applied:
            self._apply_contacts(contacts)
            k.forget_before(self._contacts_applied, ("/behavior/contacts",))
        if diag is not None:
            self._set_acceleration_input(diag)
        k.forget_before(prev, ("/wbc/diagnostics", "/behavior/status"))
        return True

    def _on_sensor(self, slot: int, data: bytes) -> None:
        """A serialised sensor message (raw: a sample is read only when it is answered)."""
        batch = [(cdr_stamp_ns(data), slot, data)]
        for other, sub in enumerate(self._sensor_subs):
            batch += [(cdr_stamp_ns(d), other, d) for d in take_queued(sub)]
        if len(batch) > 1:                            # stable: per topic, arrival order is kept
            batch.sort(key=lambda item: item[0])
        newest = None                                 # skip_stale: the newest complete sample so far
        completed = False
        for stamp_, slot_, d in batch:
            stamp = self._add(stamp_, slot_, d)
            if stamp is None:
                continue
            completed = True
            if not self._skip_stale:
                self._complete(stamp, self._pending.pop(stamp))
                continue
            if newest is not None:
                self.stats.skipped += 1               # complete, but a newer sample is too: not answered
            newest = stamp, self._pending.pop(stamp)
        if newest is not None:
            self._complete(*newest)
        self._wake.update(slot if completed else None, self._pending.values())

    def _add(self, stamp: int, slot: int, data: bytes) -> int | None:
        """File ``data`` under its sample's ``stamp``; return that stamp once the sample is complete."""
        if stamp == self._last_published:
            # sim_bridge republishes a sample nobody has answered yet (start-up, until the first
            # command): a subscriber of ours may have joined late, so answer it again (once, on
            # its joint states), without re-filtering; its other messages are expected, not late
            if slot == 0:
                self._pub_state.publish(self._state)
                if self._odom_gate.last_ns == stamp:
                    self._pub_odom.publish(self._odom)
            return None
        if stamp <= self._last_answered:
            self._log.warning("late sensor", f"{SENSOR_TOPICS[slot]} at t={stamp * 1e-9:.4f} s arrived after that "
                              "sample was answered or dropped: ignored")
            return None
        entry = self._pending.setdefault(stamp, [None] * len(SENSOR_TOPICS))
        entry[slot] = data
        if all(m is not None for m in entry):
            return stamp
        while len(self._pending) > self._sync_queue:
            self._drop(min(self._pending), "sync queue full")
        return None

    def _complete(self, stamp: int, entry: list) -> None:
        """Answer the complete sample ``stamp``; older incomplete ones can never complete in order."""
        for old in [s for s in self._pending if s < stamp]:
            self._drop(old, "a newer sample completed first")
        self._last_answered = max(self._last_answered, stamp)
        if self._keyed is not None:
            self._ready.append((stamp, entry))
            self._try_ready()
            return
        with self.stats.timed("sample"):
            self._answer(stamp, entry)

    def _drop(self, stamp: int, why: str) -> None:
        missing = [t for t, m in zip(SENSOR_TOPICS, self._pending.pop(stamp)) if m is None]
        self.dropped += 1
        self._last_answered = max(self._last_answered, stamp)
        self._log.warning("dropped", f"sample t={stamp * 1e-9:.4f} s dropped ({why}; missing {missing}); "
                                     f"{self.dropped} dropped so far")

    # ------------------------------------------------------------------ one sample
    def _fill_input(self, stamp: int, js: bytes, imu: bytes, ft_left: bytes, ft_right: bytes) -> None:
        """The core's input from the serialised messages of one sample (fields in their .msg order).

        Raises:
            JointNameError: joint names or array sizes that do not fit the robot.
            ValueError, struct.error: data that are not such messages.
        """
        s = self._input
        s.stamp_ns = stamp
        self._read_joint_states(CdrReader(js), s)
        r = CdrReader(imu)                            # sensor_msgs/Imu: orientation, covariance, angular_velocity
        r.skip_header()
        s.imu_quat[:] = r.f64(4)
        r.f64(9)
        s.imu_gyro[:] = r.f64(3)
        for data, out in ((ft_left, s.ft_left), (ft_right, s.ft_right)):
            r = CdrReader(data)                       # geometry_msgs/WrenchStamped: force, torque
            r.skip_header()
            out[:] = r.f64(6)

    def _read_joint_states(self, r: CdrReader, s: SensorInput) -> None:
        """sensor_msgs/JointState: name (permutation recomputed only when it changes), position, velocity."""
        r.skip_header()
        r.align(4)
        if not r.skip_if_next(self._names_cdr):
            start = r.pos
            names = r.strings()
            self._perm, self._n_names = joint_index(names), len(names)
            self._names_cdr = r.raw_since(start)
        position, velocity, n = r.f64_seq(), r.f64_seq(), self._n_names
        if len(position) != n:
            raise JointNameError(f"/joint_states has {n} names but {len(position)} positions")
        s.joint_position[:] = position[self._perm]
        if len(velocity) == n:
            s.joint_velocity[:] = velocity[self._perm]
        elif self.estimator.config.joint_velocity_source == "message":
            raise JointNameError(f"/joint_states has {n} names but {len(velocity)} velocities "
                                 "(joint_velocity_source: message)")
        else:
            s.joint_velocity[:] = 0.0

    def _answer(self, stamp: int, entry: list) -> None:
        try:
            self._fill_input(stamp, *entry)
        except (JointNameError, ValueError, struct.error) as exc:
            self.rejected += 1
            self._log.error("unreadable", input_rejected("/joint_states", f"sample t={stamp * 1e-9:.4f} s not "
                                                                          f"answered: {exc}"))
            return
        with self.stats.timed("core"):
            e = self.estimator.step(self._input)
        if e.down:
            self.down_samples += 1
            self._log.error("down", f"sample t={stamp * 1e-9:.4f} s answered with no DCM (NaN): {e.reason} "
                                    f"({self.down_samples} such samples so far)")
        elif not e.valid:
            self.rejected += 1
            self._log.error("invalid", f"sample t={stamp * 1e-9:.4f} s not answered, estimate invalid: {e.reason} "
                                       f"({self.rejected} rejected so far)")
            return
        with self.stats.timed("publish state"):
            self._state = self._write_state(e, self.estimator.friction_coefficient)
            self._pub_state.publish(self._state)
        self._last_published = stamp
        if self._odom_gate.due(stamp):
            self._publish_odometry(e)
        self.stats.answered += 1

    def _publish_odometry(self, e: StateEstimate) -> None:
        od = self._odom                               # nav_msgs convention: twist in the child (pelvis) frame
        od.header.stamp = ns_to_stamp(e.stamp_ns)
        pose = od.pose.pose
        _vec(pose.position, e.pelvis_position)
        o = pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in e.pelvis_quat)
        _vec(od.twist.twist.linear, e.v[0:3])
        _vec(od.twist.twist.angular, e.v[3:6])
        with self.stats.timed("publish odometry"):
            self._pub_odom.publish(od)

    def destroy_node(self) -> None:
        summary = (f"{NAME}: {self.stats.summary()}; {self.dropped} incomplete dropped, "
                   f"{self.rejected} rejected, {self.down_samples} with the robot down")
        self.stats.write_record(self.get_name(), dropped=self.dropped, rejected=self.rejected,
                                down_samples=self.down_samples)
        log = self.get_logger()
        super().destroy_node()
        log.info(summary)   # after the node is gone: no rosout publish on a shut-down context


def main() -> None:
    run_node(StateEstimatorNode)


if __name__ == "__main__":
    main()
