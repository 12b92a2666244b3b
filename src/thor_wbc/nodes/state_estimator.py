"""ROS 2 node ``state_estimator``: Sec. 5.2 (eqs. 28-30) around :class:`thor_wbc.estimation.StateEstimator`.

Contract row ``interfaces.STATE_ESTIMATOR``. The sensor topics of one sample (``/joint_states``,
``/imu``, ``/ft/left``, ``/ft/right``, identical header stamps from ``sim_bridge``) are collected
per stamp; once all four are in, the core runs and ``/state/robot`` (``RobotState``, header
stamp = ``sensor_stamp`` = the sample's stamp) and ``/state/odom`` are published: every complete
sample is answered exactly once, in stamp order. An older sample still incomplete when a newer
one completes is dropped with a warning (it can never be completed in order). A sample with bad
input (NaN, wrong joint names) is logged and not answered. Each sensor callback also takes what
is already queued on the four sensor topics (:mod:`thor_wbc.nodes.queues`). When that completes
several samples at once they are all answered in stamp order, or, with ``skip_stale`` (real
time: the loop slower than the sensors), only the newest, the older complete ones skipped and
counted.

``/behavior/contacts`` sets the requested contact set; ``/wbc/diagnostics`` provides the Kalman
input u = q̈_a (Eq. 29). Parameters: section ``state_estimator`` of ``params/state_estimator.yaml``
(declared with descriptions; a ``--params-file`` overrides them).
"""
from __future__ import annotations
import numpy as np
from rclpy.node import Node

from thor_wbc.estimation import (AccelerationInputError, ContactNameError, EstimatorConfig, JointNameError,
                                 SensorInput, StateEstimator, joint_index)
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.nodes.queues import LoopStats, declare_skip_stale, take_queued
from thor_wbc.ros.convert import FloatArray
from thor_wbc.ros.interfaces import STATE_ESTIMATOR
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params
from thor_wbc.ros.qos import qos

NAME = STATE_ESTIMATOR.name

DESCRIPTIONS: dict[str, str] = {
    "dt": "sensor sample period = Kalman Delta T of eq. (29) [s]",
    "gravity": "g for omega = sqrt(g / (z_com - z_support)) [m/s^2]",
    "omega": "fixed DCM natural frequency for eq. (4) [1/s]; 0 = from the CoM height",
    "min_com_height": "z_com - z_support below this flags the estimate invalid [m]",
    "initial_pelvis_xy": "pelvis x, y at start, world frame [m]",
    "initial_ground_height": "height of the lowest sole corner at start [m]",
    "joint_velocity_source": "'message' (JointState.velocity) or 'differentiate' (backward difference of positions)",
    "contact_force_threshold": "sole normal force for a foot to count as loaded [N]",
    "gate_contacts_by_force": "use requested contacts only while their foot is loaded",
    "input_timeout": "QP accelerations older than this are ignored, u = 0 [s]",
    "sync_queue": "incomplete sensor stamps kept while waiting for the other topics",
    "world_frame": "frame_id of /state/robot and /state/odom",
    "base_frame": "child_frame_id of /state/odom",
}
for _group in ("base_linear", "base_angular", "leg_joints", "upper_body_joints"):
    DESCRIPTIONS[f"kalman.{_group}.process_noise"] = f"eq. (30) process noise variance Q of the {_group} channels"
    DESCRIPTIONS[f"kalman.{_group}.measurement_noise"] = f"eq. (30) measurement noise variance R of the {_group} channels"

SENSOR_TOPICS = ("/joint_states", "/imu", "/ft/left", "/ft/right")


def _stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _vec(target, values) -> None:
    target.x, target.y, target.z = (float(v) for v in values)


class StateEstimatorNode(Node):
    """Thin ROS shell: topics, parameters, per-stamp synchronisation; the algorithm is in the core."""

    def __init__(self) -> None:
        super().__init__(NAME)
        from geometry_msgs.msg import Point, WrenchStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import Imu, JointState
        from thor_msgs.msg import ContactState, ControllerDiagnostics, RobotState

        params = declare_node_params(self, NAME, descriptions=DESCRIPTIONS)
        self.estimator = StateEstimator(EstimatorConfig.from_params(params))
        self._sync_queue = int(params["sync_queue"])
        self._skip_stale = declare_skip_stale(self)

        types = {"/joint_states": JointState, "/imu": Imu, "/ft/left": WrenchStamped, "/ft/right": WrenchStamped,
                 "/behavior/contacts": ContactState, "/wbc/diagnostics": ControllerDiagnostics,
                 "/state/robot": RobotState, "/state/odom": Odometry}
        topics = {t.name: t for t in (*STATE_ESTIMATOR.publishes, *STATE_ESTIMATOR.subscribes)}
        if set(topics) != set(types):
            raise RuntimeError(f"contract topics {sorted(topics)} differ from the node's {sorted(types)}")
        self._pub_state = self.create_publisher(RobotState, "/state/robot", qos(topics["/state/robot"].qos))
        self._pub_odom = self.create_publisher(Odometry, "/state/odom", qos(topics["/state/odom"].qos))
        self._sensor_subs = [
            self.create_subscription(types[name], name, lambda msg, slot=slot: self._on_sensor(slot, msg),
                                     qos(topics[name].qos))
            for slot, name in enumerate(SENSOR_TOPICS)]
        self.create_subscription(ContactState, "/behavior/contacts", self._on_contacts,
                                 qos(topics["/behavior/contacts"].qos))
        self._diag_sub = self.create_subscription(ControllerDiagnostics, "/wbc/diagnostics", self._on_diagnostics,
                                                  qos(topics["/wbc/diagnostics"].qos))

        self._pending: dict[int, list] = {}
        self._last_answered = -1
        self._last_published = -1
        self._joint_names: tuple[str, ...] | None = None
        self._perm = np.arange(len(JOINT_NAMES))
        self._input = SensorInput.zeros()
        self.dropped = 0
        self.rejected = 0
        self.stats = LoopStats()
        self._state = RobotState()
        self._state.header.frame_id = params["world_frame"]
        self._state.joint_names = list(JOINT_NAMES)
        self._state.contacts.header.frame_id = params["world_frame"]
        self._state.contacts.names = list(self.estimator.estimate.contact_names)
        self._state.contacts.positions = [Point() for _ in self._state.contacts.names]
        self._buf_q, self._buf_qd = FloatArray(len(JOINT_NAMES)), FloatArray(len(JOINT_NAMES))
        self._buf_fz = FloatArray(2)
        self._odom = Odometry()
        self._odom.header.frame_id = params["world_frame"]
        self._odom.child_frame_id = params["base_frame"]
        self.get_logger().info(f"{NAME} up: dt={self.estimator.config.dt} s, {self.estimator.kalman!r}")

    # ------------------------------------------------------------------ inputs
    def _on_contacts(self, msg) -> None:
        try:
            self.estimator.set_contacts(list(msg.names), list(msg.active), msg.friction_coefficient)
        except ContactNameError as exc:
            self.get_logger().error(f"/behavior/contacts ignored: {exc}")

    def _on_diagnostics(self, msg) -> None:
        queued = take_queued(self._diag_sub)          # only the newest input u matters
        if queued:
            msg = queued[-1]
        if len(msg.qdd_admissible) == 0:
            return                                   # the QP gave no accelerations this tick: u = 0 after timeout
        try:
            self.estimator.set_acceleration_input(np.asarray(msg.qdd_admissible), _stamp_ns(msg.sensor_stamp))
        except AccelerationInputError as exc:
            self.get_logger().error(f"/wbc/diagnostics ignored: {exc}", throttle_duration_sec=2.0)

    def _on_sensor(self, slot: int, msg) -> None:
        batch = [(slot, msg)]
        for other, sub in enumerate(self._sensor_subs):
            batch += [(other, m) for m in take_queued(sub)]
        if len(batch) > 1:                            # stable: per topic, arrival order is kept
            batch.sort(key=lambda item: _stamp_ns(item[1].header.stamp))
        newest = None                                 # skip_stale: the newest complete sample so far
        for slot_, m in batch:
            stamp = self._add(slot_, m)
            if stamp is None:
                continue
            if not self._skip_stale:
                self._complete(stamp, self._pending.pop(stamp))
                continue
            if newest is not None:
                self.stats.skipped += 1               # complete, but a newer sample is too: not answered
            newest = stamp, self._pending.pop(stamp)
        if newest is not None:
            self._complete(*newest)

    def _add(self, slot: int, msg) -> int | None:
        """File ``msg`` under its sample's stamp; return that stamp once the sample is complete."""
        stamp = _stamp_ns(msg.header.stamp)
        if stamp == self._last_published and slot == 0:
            # sim_bridge republishes a sample nobody has answered yet (lockstep start-up): a
            # subscriber of ours may have joined late, so answer it again, without re-filtering
            self._pub_state.publish(self._state)
            self._pub_odom.publish(self._odom)
            return None
        if stamp <= self._last_answered:
            self.get_logger().warn(f"{SENSOR_TOPICS[slot]} at t={stamp * 1e-9:.4f} s arrived after that sample "
                                   "was answered or dropped: ignored", throttle_duration_sec=2.0)
            return None
        entry = self._pending.setdefault(stamp, [None] * len(SENSOR_TOPICS))
        entry[slot] = msg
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
        with self.stats.timed("sample"):
            self._answer(stamp, entry)

    def _drop(self, stamp: int, why: str) -> None:
        missing = [t for t, m in zip(SENSOR_TOPICS, self._pending.pop(stamp)) if m is None]
        self.dropped += 1
        self._last_answered = max(self._last_answered, stamp)
        self.get_logger().warn(f"sample t={stamp * 1e-9:.4f} s dropped ({why}; missing {missing}); "
                               f"{self.dropped} dropped so far", throttle_duration_sec=2.0)

    # ------------------------------------------------------------------ one sample
    def _fill_input(self, stamp: int, js, imu, ft_left, ft_right) -> None:
        names = tuple(js.name)
        if names != self._joint_names:
            self._perm = joint_index(names)
            self._joint_names = names
        if len(js.position) != len(names):
            raise JointNameError(f"/joint_states has {len(names)} names but {len(js.position)} positions")
        s = self._input
        s.stamp_ns = stamp
        s.joint_position[:] = np.asarray(js.position)[self._perm]
        if len(js.velocity) == len(names):
            s.joint_velocity[:] = np.asarray(js.velocity)[self._perm]
        elif self.estimator.config.joint_velocity_source == "message":
            raise JointNameError(f"/joint_states has {len(names)} names but {len(js.velocity)} velocities "
                                 "(joint_velocity_source: message)")
        else:
            s.joint_velocity[:] = 0.0
        o, w = imu.orientation, imu.angular_velocity
        s.imu_quat[:] = (o.x, o.y, o.z, o.w)
        s.imu_gyro[:] = (w.x, w.y, w.z)
        for msg, out in ((ft_left, s.ft_left), (ft_right, s.ft_right)):
            f, t = msg.wrench.force, msg.wrench.torque
            out[:] = (f.x, f.y, f.z, t.x, t.y, t.z)

    def _answer(self, stamp: int, entry: list) -> None:
        js = entry[0]
        try:
            self._fill_input(stamp, *entry)
        except JointNameError as exc:
            self.rejected += 1
            self.get_logger().error(f"sample t={stamp * 1e-9:.4f} s not answered: {exc}", throttle_duration_sec=2.0)
            return
        with self.stats.timed("core"):
            e = self.estimator.step(self._input)
        if not e.valid:
            self.rejected += 1
            self.get_logger().error(f"sample t={stamp * 1e-9:.4f} s not answered, estimate invalid: {e.reason} "
                                    f"({self.rejected} rejected so far)", throttle_duration_sec=2.0)
            return
        m = self._state
        m.header.stamp = js.header.stamp
        m.sensor_stamp = js.header.stamp
        _vec(m.pelvis_pose.position, e.pelvis_position)
        qx, qy, qz, qw = e.pelvis_quat
        o = m.pelvis_pose.orientation
        o.x, o.y, o.z, o.w = float(qx), float(qy), float(qz), float(qw)
        _vec(m.pelvis_twist.linear, e.pelvis_linear_velocity)
        _vec(m.pelvis_twist.angular, e.pelvis_angular_velocity)
        m.position = self._buf_q.set(e.joint_position)
        m.velocity = self._buf_qd.set(e.joint_velocity)
        _vec(m.com, e.com)
        _vec(m.com_velocity, e.com_velocity)
        _vec(m.dcm, e.dcm)
        m.omega = e.omega
        _vec(m.linear_momentum, e.linear_momentum)
        _vec(m.angular_momentum, e.angular_momentum)
        m.support_height = float(e.support_height)
        m.foot_normal_force = self._buf_fz.set(e.foot_normal_force)
        c = m.contacts
        c.header.stamp = js.header.stamp
        c.phase = e.phase
        c.active = e.contact_active.tolist()
        for point, p in zip(c.positions, e.contact_positions):
            _vec(point, p)
        c.friction_coefficient = self.estimator.friction_coefficient
        with self.stats.timed("publish state"):
            self._pub_state.publish(m)
        self._last_published = stamp

        od = self._odom                               # nav_msgs convention: twist in the child (pelvis) frame
        od.header.stamp = js.header.stamp
        od.pose.pose = m.pelvis_pose
        _vec(od.twist.twist.linear, e.v[0:3])
        _vec(od.twist.twist.angular, e.v[3:6])
        self._pub_odom.publish(od)
        self.stats.answered += 1

    def destroy_node(self) -> None:
        self.get_logger().info(f"{NAME}: {self.stats.summary()}; {self.dropped} incomplete dropped, "
                               f"{self.rejected} rejected")
        super().destroy_node()


def main() -> None:
    run_node(StateEstimatorNode)


if __name__ == "__main__":
    main()
