"""Message ↔ core conversions for the estimator, controller and behaviour nodes.

* :class:`EstimateFromMsg`: ``thor_msgs/RobotState`` (decoded, or its CDR bytes) → the
  estimator core's :class:`~thor_wbc.estimation.StateEstimate` (what the controller and
  behaviour cores read), into one preallocated object.
* :class:`RobotStateWriter`: the estimator's :class:`~thor_wbc.estimation.StateEstimate` →
  serialised ``thor_msgs/RobotState`` (what ``from_cdr`` reads); :class:`JointCommandWriter`:
  the controller's command → serialised ``thor_msgs/JointCommand``.
* :func:`references_to_msg` / :func:`references_from_msg`: the behaviour's
  :class:`~thor_wbc.references.TaskReferences` ↔ ``thor_msgs/TaskReferences``.
* :func:`dcm_trajectory_from_msg`: ``thor_msgs/DCMTrajectory`` → a sampled
  :class:`~thor_wbc.planning.DCMTrajectory`.
"""
from __future__ import annotations

import math
import struct
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import Point, Quaternion, Vector3
from thor_msgs.msg import RobotState
from thor_msgs.msg import TaskReferences as TaskReferencesMsg

from thor_wbc.references import TaskReferences
from thor_wbc.estimation import StateEstimate
from thor_wbc.robot import CONTACT_NAMES
from thor_wbc.finite import is_finite
from thor_wbc.planning import DCMTrajectory
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros.convert import CdrReader, CdrWriter, stamp_to_ns, stamp_to_sec
from thor_wbc.trajectories import MinJerkOrientation, MinJerkTrajectory, TrajectoryError, quat_to_matrix


class MessageError(ValueError):
    """A message that cannot be turned into core data (wrong names, sizes, non-finite values)."""


def _xyz(v) -> tuple[float, float, float]:
    return v.x, v.y, v.z


class EstimateFromMsg:
    """Fills one :class:`StateEstimate` from ``RobotState`` messages (joint order by name).

    Called every tick by the behaviour and the controller: the joint permutation is computed
    only when the names change, the contact names are compared, not copied. :meth:`from_cdr`
    reads the same from the serialised message of a raw subscription, ~10x faster than
    rclpy's decoding into Python objects (which alone costs ~0.1 ms per ``RobotState``).
    """

    _CONTACT_NAMES = list(CONTACT_NAMES)

    def __init__(self) -> None:
        self.estimate = StateEstimate()
        self._names: list[str] | None = None
        self._perm = np.arange(len(JOINT_NAMES))
        self._names_cdr = b""            # serialised joint_names of the last from_cdr message
        self._contact_names_cdr = b""    # serialised CONTACT_NAMES, once seen

    def __call__(self, msg: RobotState) -> StateEstimate:
        if msg.joint_names != self._names:
            self._set_joint_names(list(msg.joint_names))
        e = self.estimate
        e.stamp_ns = stamp_to_ns(msg.sensor_stamp)
        p, o = msg.pelvis_pose.position, msg.pelvis_pose.orientation
        e.pelvis_position[:] = (p.x, p.y, p.z)
        e.pelvis_quat[:] = (o.x, o.y, o.z, o.w)
        e.pelvis_linear_velocity[:] = _xyz(msg.pelvis_twist.linear)
        e.pelvis_angular_velocity[:] = _xyz(msg.pelvis_twist.angular)
        e.joint_position[:] = np.asarray(msg.position)[self._perm]
        e.joint_velocity[:] = np.asarray(msg.velocity)[self._perm]
        e.com[:], e.com_velocity[:], e.dcm[:] = _xyz(msg.com), _xyz(msg.com_velocity), _xyz(msg.dcm)
        e.omega = msg.omega
        e.support_height = msg.support_height
        e.linear_momentum[:], e.angular_momentum[:] = _xyz(msg.linear_momentum), _xyz(msg.angular_momentum)
        if len(msg.foot_normal_force) == 2:
            e.foot_normal_force[:] = msg.foot_normal_force
        c = msg.contacts
        if c.names != self._CONTACT_NAMES or len(c.positions) != len(CONTACT_NAMES):
            raise MessageError(f"RobotState contacts must name {CONTACT_NAMES} in order, got {list(c.names)}")
        e.contact_active[:] = c.active
        e.contact_positions[:] = [_xyz(q) for q in c.positions]
        e.phase = c.phase
        return self._finish()

    def from_cdr(self, data: bytes) -> StateEstimate:
        """The same as calling it with the decoded message, from the CDR bytes of a ``RobotState``.

        Raises:
            MessageError: as for a decoded message, and for data that are not a ``RobotState``.
        """
        try:
            return self._read_cdr(CdrReader(data))
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            raise MessageError(f"malformed serialised RobotState: {exc}") from None

    def _read_cdr(self, r: CdrReader) -> StateEstimate:
        """Fields in the order of msgs/msg/RobotState.msg."""
        e = self.estimate
        r.skip_header()
        e.stamp_ns = r.stamp_ns()
        base = r.f64(13)                                   # pose (position, quaternion x y z w), twist
        e.pelvis_position[:], e.pelvis_quat[:] = base[0:3], base[3:7]
        e.pelvis_linear_velocity[:], e.pelvis_angular_velocity[:] = base[7:10], base[10:13]
        r.align(4)
        if not r.skip_if_next(self._names_cdr):
            start = r.pos
            self._set_joint_names(r.strings())
            self._names_cdr = r.raw_since(start)
        position, velocity = r.f64_seq(), r.f64_seq()
        if not len(position) == len(velocity) == len(self._names):
            raise MessageError(f"RobotState has {len(self._names)} joint names but {len(position)} positions "
                               f"and {len(velocity)} velocities")
        e.joint_position[:], e.joint_velocity[:] = position[self._perm], velocity[self._perm]
        x = r.f64(17)                                      # com, com_velocity, dcm, omega, l, k, support_height
        e.com[:], e.com_velocity[:], e.dcm[:], e.omega = x[0:3], x[3:6], x[6:9], float(x[9])
        e.linear_momentum[:], e.angular_momentum[:], e.support_height = x[10:13], x[13:16], float(x[16])
        force = r.f64_seq()
        if len(force) == 2:
            e.foot_normal_force[:] = force
        self._read_contacts_cdr(r)
        return self._finish()

    def _read_contacts_cdr(self, r: CdrReader) -> None:
        e = self.estimate
        r.skip_header()
        e.phase = r.u8()
        r.align(4)
        if not r.skip_if_next(self._contact_names_cdr):
            start = r.pos
            names = r.strings()
            if names != self._CONTACT_NAMES:
                raise MessageError(f"RobotState contacts must name {CONTACT_NAMES} in order, got {names}")
            self._contact_names_cdr = r.raw_since(start)
        active, positions = r.bool_seq(), r.points()
        if len(active) != len(CONTACT_NAMES) or len(positions) != len(CONTACT_NAMES):
            raise MessageError(f"RobotState contacts have {len(active)} active flags and {len(positions)} "
                               f"positions for {len(CONTACT_NAMES)} names")
        e.contact_active[:], e.contact_positions[:] = active, positions

    def _set_joint_names(self, names: list[str]) -> None:
        index = {n: i for i, n in enumerate(names)}
        missing = [n for n in JOINT_NAMES if n not in index]
        if missing:
            raise MessageError(f"RobotState lacks joints {missing}")
        self._perm = np.array([index[n] for n in JOINT_NAMES])
        self._names = names
        self._names_cdr = b""

    def _finish(self) -> StateEstimate:
        """The generalized coordinates from the pose and joints; valid when all is finite (a NaN
        DCM and ω: the estimator has the robot down)."""
        e = self.estimate
        e.q[:3], e.q[3:7], e.q[7:] = e.pelvis_position, e.pelvis_quat, e.joint_position
        if not (is_finite(e.q) and is_finite(e.pelvis_linear_velocity) and is_finite(e.pelvis_angular_velocity)
                and is_finite(e.joint_velocity) and is_finite(e.com)):
            e.valid, e.reason = False, "non-finite values in RobotState"
            return e
        if not (is_finite(e.dcm) and math.isfinite(e.omega)):
            e.valid, e.reason = False, "no DCM in RobotState (NaN: the estimator has the robot down)"
            return e
        try:
            R = quat_to_matrix(e.pelvis_quat)
        except TrajectoryError as exc:
            e.valid, e.reason = False, f"RobotState pelvis orientation: {exc}"
            return e
        e.v[:3], e.v[3:6], e.v[6:] = R.T @ e.pelvis_linear_velocity, R.T @ e.pelvis_angular_velocity, e.joint_velocity
        e.valid, e.reason = True, ""
        return e


class RobotStateWriter:
    """Serialises a :class:`StateEstimate` as the estimator's ``RobotState``, straight to CDR bytes.

    Joints in stack order, both frames ``frame_id``, both stamps the estimate's. rclpy's own
    conversion of the message costs ~70 us per publish, this ~15 us.
    """

    def __init__(self, frame_id: str, contact_names: Sequence[str]) -> None:
        self.frame_id = frame_id
        self._joint_names = CdrWriter.block(JOINT_NAMES)
        self._contact_names = CdrWriter.block(contact_names)
        self._base = np.zeros(13)       # pose (position, quaternion x y z w), twist
        self._centroidal = np.zeros(17)  # com, com_velocity, dcm, omega, l, k, support_height

    def __call__(self, e: StateEstimate, friction_coefficient: float) -> bytes:
        """The ``RobotState`` of ``e``; ``friction_coefficient`` for its contact state. Fields in .msg order."""
        b, x, w = self._base, self._centroidal, CdrWriter()
        b[0:3], b[3:7], b[7:10], b[10:13] = (e.pelvis_position, e.pelvis_quat, e.pelvis_linear_velocity,
                                             e.pelvis_angular_velocity)
        x[0:3], x[3:6], x[6:9], x[9] = e.com, e.com_velocity, e.dcm, e.omega
        x[10:13], x[13:16], x[16] = e.linear_momentum, e.angular_momentum, e.support_height
        w.header(e.stamp_ns, self.frame_id)
        w.stamp(e.stamp_ns)
        w.f64(b)
        w.raw(self._joint_names)
        w.f64_seq(e.joint_position)
        w.f64_seq(e.joint_velocity)
        w.f64(x)
        w.f64_seq(e.foot_normal_force)
        w.header(e.stamp_ns, self.frame_id)                # contacts
        w.u8(e.phase)
        w.raw(self._contact_names)
        w.bool_seq(e.contact_active)
        w.points(e.contact_positions)
        w.f64((friction_coefficient,))
        return w.data()


class JointCommandWriter:
    """Serialises a controller command as ``thor_msgs/JointCommand`` CDR bytes (joints in stack order).

    ``cmd`` has ``mode`` and the (n,) arrays of :data:`FIELDS`; both stamps are the answered
    sample's, ``frame_id`` empty. ~25 us less per publish than rclpy's conversion of the message.
    """

    FIELDS = ("effort", "velocity", "position", "stiffness", "damping")

    def __init__(self) -> None:
        self._joint_names = CdrWriter.block(JOINT_NAMES)

    def __call__(self, sensor_stamp_ns: int, cmd) -> bytes:
        w = CdrWriter()
        w.header(sensor_stamp_ns, "")
        w.stamp(sensor_stamp_ns)
        w.u8(int(cmd.mode))
        w.raw(self._joint_names)
        for field in self.FIELDS:
            w.f64_seq(getattr(cmd, field))
        return w.data()


def _points(a) -> list[Point]:
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(a)]


def _quats(a) -> list[Quaternion]:
    return [Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)) for x, y, z, w in np.asarray(a)]


def references_to_msg(refs: TaskReferences, msg: TaskReferencesMsg | None = None) -> TaskReferencesMsg:
    """Encode ``refs`` (the caller sets ``header.stamp``)."""
    from thor_wbc.references import UPPER_BODY_JOINTS

    m = msg or TaskReferencesMsg()
    m.header.frame_id = "world"
    m.revision = int(refs.revision)
    m.contacts.phase = refs.phase
    m.contacts.names = list(CONTACT_NAMES)
    m.contacts.active = [bool(a) for a in refs.contact_mask()]
    m.dcm_mode = refs.dcm_mode
    m.dcm_plan_id = int(refs.plan_id)
    m.dcm_times, m.dcm_points = refs.dcm.times.tolist(), _points(refs.dcm.points)
    m.pelvis_times = refs.pelvis_orientation.times.tolist()
    m.pelvis_orientations = _quats(refs.pelvis_orientation.quats)
    m.swing_side = refs.swing_side
    if refs.swing_side:
        m.swing_times, m.swing_positions = refs.swing_position.times.tolist(), _points(refs.swing_position.points)
        v = refs.swing_position.velocities
        m.swing_velocities = [] if v is None else [Vector3(x=float(a), y=float(b), z=float(c)) for a, b, c in v]
        m.swing_orientation_times = refs.swing_orientation.times.tolist()
        m.swing_orientations = _quats(refs.swing_orientation.quats)
    else:
        m.swing_times, m.swing_positions, m.swing_orientation_times, m.swing_orientations = [], [], [], []
        m.swing_velocities = []
    m.joint_names = list(UPPER_BODY_JOINTS)
    m.joint_times = refs.upper_body.times.tolist()
    m.joint_positions = refs.upper_body.points.reshape(-1).tolist()
    m.safe = bool(refs.safe)
    m.toe_off_side, m.toe_pitch_limit = refs.toe_off_side, float(refs.toe_pitch_limit)
    m.hand_sides, m.hand_frames, m.hand_waypoints, m.hand_times = [], [], [], []
    m.hand_positions, m.hand_orientations = [], []
    for h in refs.hands:       # position and orientation share their waypoint times (HandTeleop makes them so)
        if not np.array_equal(h.position.times, h.orientation.times):
            raise MessageError(f"hand {h.side}: position and orientation waypoints must share their times")
        m.hand_sides.append(h.side)
        m.hand_frames.append(h.frame)
        m.hand_waypoints.append(len(h.position.times))
        m.hand_times.extend(h.position.times.tolist())
        m.hand_positions.extend(_points(h.position.points))
        m.hand_orientations.extend(_quats(h.orientation.quats))
    return m


def _hands_from_msg(m: TaskReferencesMsg) -> tuple:
    from thor_wbc.references import HandTarget
    n = [int(k) for k in m.hand_waypoints]
    if len(n) != len(m.hand_sides) or len(m.hand_frames) != len(n) or not (sum(n) == len(m.hand_times) == len(m.hand_positions)
                                            == len(m.hand_orientations)) or any(k < 1 for k in n):
        raise MessageError("hand_sides, hand_frames, hand_waypoints, hand_times, hand_positions and hand_orientations "
                           "do not fit")
    out, start = [], 0
    for side, frame, k in zip(m.hand_sides, m.hand_frames, n):
        sl = slice(start, start + k)
        times = np.array(m.hand_times[sl])
        out.append(HandTarget(side, MinJerkTrajectory(times, np.array([_xyz(p) for p in m.hand_positions[sl]])),
                              MinJerkOrientation(times, np.array([(q.x, q.y, q.z, q.w) for q in m.hand_orientations[sl]])),
                              frame))
        start += k
    return tuple(out)


def references_from_msg(m: TaskReferencesMsg) -> TaskReferences:
    """Decode a ``TaskReferences`` message.

    Raises:
        MessageError: sizes or names do not fit (the core's own checks raise ``ReferenceError``).
    """
    from thor_wbc.references import UPPER_BODY_JOINTS

    if list(m.contacts.names) != list(CONTACT_NAMES) or len(m.contacts.active) != len(CONTACT_NAMES):
        raise MessageError(f"contacts must name {CONTACT_NAMES} in order")
    if list(m.joint_names) != list(UPPER_BODY_JOINTS):
        raise MessageError(f"joint_names must be the upper-body joints {UPPER_BODY_JOINTS}")
    n_t, n_j = len(m.joint_times), len(m.joint_names)
    if len(m.joint_positions) != n_t * n_j:
        raise MessageError(f"joint_positions has {len(m.joint_positions)} values, expected {n_t} x {n_j}")
    contacts = tuple(n for n, a in zip(CONTACT_NAMES, m.contacts.active) if a)
    swing_pos = swing_rot = None
    if m.swing_side:
        vel = np.array([_xyz(v) for v in m.swing_velocities]) if len(m.swing_velocities) else None
        if vel is not None and len(vel) != len(m.swing_positions):
            raise MessageError(f"swing_velocities has {len(vel)} entries for {len(m.swing_positions)} positions")
        swing_pos = MinJerkTrajectory(np.array(m.swing_times), np.array([_xyz(p) for p in m.swing_positions]), vel)
        swing_rot = MinJerkOrientation(np.array(m.swing_orientation_times), np.array(
            [(q.x, q.y, q.z, q.w) for q in m.swing_orientations]))
    return TaskReferences(
        revision=int(m.revision), contacts=contacts, dcm_mode=m.dcm_mode,
        dcm=MinJerkTrajectory(np.array(m.dcm_times), np.array([_xyz(p) for p in m.dcm_points])),
        pelvis_orientation=MinJerkOrientation(np.array(m.pelvis_times), np.array(
            [(q.x, q.y, q.z, q.w) for q in m.pelvis_orientations])),
        upper_body=MinJerkTrajectory(np.array(m.joint_times), np.array(m.joint_positions).reshape(n_t, n_j)),
        swing_side=m.swing_side, swing_position=swing_pos, swing_orientation=swing_rot, safe=bool(m.safe),
        plan_id=int(m.dcm_plan_id), toe_off_side=m.toe_off_side, toe_pitch_limit=float(m.toe_pitch_limit),
        hands=_hands_from_msg(m))


def dcm_trajectory_from_msg(m) -> DCMTrajectory:
    """A :class:`DCMTrajectory` (sampling only: no footstep plan attached) from its message."""
    n = len(m.dcm)
    if n == 0 or not (len(m.dcm_velocity) == len(m.vrp) == len(m.cop) == len(m.com) == len(m.omega)
                      == len(m.omega_dot) == n):
        raise MessageError("DCMTrajectory arrays are empty or of different lengths")
    arr = lambda seq: np.array([_xyz(v) for v in seq])  # noqa: E731
    t = stamp_to_sec(m.t0) + m.dt * np.arange(n)
    xi, com, omega = arr(m.dcm), arr(m.com), np.array(m.omega)
    phase = np.asarray(m.phase, dtype=int)
    changes = np.flatnonzero(np.diff(phase)) + 1 if len(phase) == n else np.array([], dtype=int)
    return DCMTrajectory(t=t, xi=xi, xi_dot=arr(m.dcm_velocity), omega=omega, omega_dot=np.array(m.omega_dot),
                         vrp=arr(m.vrp), cop=arr(m.cop), com=com, com_velocity=omega[:, None] * (xi - com),
                         com_height=com[:, 2].copy(), xi_nominal=xi, vrp_nominal=arr(m.vrp),
                         phase_times=np.concatenate([[t[0]], t[changes], [t[-1]]]), footstep_plan=None)
