"""ROS 2 node ``state_estimator``: Sec. 5.2 (eqs. 28-30) around :class:`thor_wbc.estimation.StateEstimator`.

Contract row ``interfaces.STATE_ESTIMATOR``. The sensor topics of one sample (``/joint_states``,
``/imu``, ``/ft/left``, ``/ft/right``, identical header stamps from ``sim_bridge``) are collected
per stamp; once all four are in, the core runs and ``/state/robot`` (``RobotState``, header
stamp = ``sensor_stamp`` = the sample's stamp) and ``/state/odom`` are published: every complete
sample is answered exactly once, in stamp order. An older sample still incomplete when a newer
one completes is dropped with a warning (it can never be completed in order). A sample with bad
input (NaN, wrong joint names) is logged and not answered. Each sensor callback also takes what
is already queued on the four sensor topics (:mod:`thor_wbc.nodes.queues`); when that completes
several samples at once (real time, the loop slower than the sensors) only the newest is
answered and the older complete ones are skipped and counted. In lockstep one sample is in
flight at a time, so none is skipped.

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
from thor_wbc.nodes.queues import LoopStats, take_queued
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
        self._add(slot, msg)
        for other, sub in enumerate(self._sensor_subs):
            for m in take_queued(sub):
                self._add(other, m)
        complete = [s for s, entry in self._pending.items() if all(m is not None for m in entry)]
        if not complete:
            return
        newest = max(complete)
        for old in [s for s in self._pending if s < newest]:
            if all(m is not None for m in self._pending[old]):
                del self._pending[old]               # complete, but a newer sample is too: not answered
                self.stats.skipped += 1
            else:
                self._drop(old, "a newer sample completed first")
        entry = self._pending.pop(newest)
        self._last_answered = newest
        with self.stats.timed("sample"):
            self._answer(newest, entry)

    def _add(self, slot: int, msg) -> None:
        """File ``msg`` under its sample's stamp (or answer a start-up republish again)."""
        stamp = _stamp_ns(msg.header.stamp)
        if stamp == self._last_published and slot == 0:
            # sim_bridge republishes a sample nobody has answered yet (lockstep start-up): a
            # subscriber of ours may have joined late, so answer it again, without re-filtering
            self._pub_state.publish(self._state)
            self._pub_odom.publish(self._odom)
            return
        if stamp <= self._last_answered:
            self.get_logger().warn(f"{SENSOR_TOPICS[slot]} at t={stamp * 1e-9:.4f} s arrived after that sample "
                                   "was answered or dropped: ignored", throttle_duration_sec=2.0)
            return
        entry = self._pending.setdefault(stamp, [None] * len(SENSOR_TOPICS))
        entry[slot] = msg
        while len(self._pending) > self._sync_queue:
            self._drop(min(self._pending), "sync queue full")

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
        m.position = e.joint_position
        m.velocity = e.joint_velocity
        _vec(m.com, e.com)
        _vec(m.com_velocity, e.com_velocity)
        _vec(m.dcm, e.dcm)
        m.omega = e.omega
        _vec(m.linear_momentum, e.linear_momentum)
        _vec(m.angular_momentum, e.angular_momentum)
        m.support_height = float(e.support_height)
        m.foot_normal_force = [float(f) for f in e.foot_normal_force]
        c = m.contacts
        c.header.stamp = js.header.stamp
        c.phase = e.phase
        c.active = [bool(a) for a in e.contact_active]
        for point, p in zip(c.positions, e.contact_positions):
            _vec(point, p)
        c.friction_coefficient = self.estimator.friction_coefficient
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
