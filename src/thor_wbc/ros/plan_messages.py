"""Message ↔ core conversions between the planner and the behaviour (Sec. 4.2).

* :func:`plan_to_msgs` / :func:`plan_from_msgs`: a :class:`~thor_wbc.planning.session.Plan` ↔
  its ``thor_msgs/FootstepPlan`` and ``thor_msgs/DCMTrajectory`` (paired by ``plan_id``).
* :func:`replan_request_to_msg` / :func:`replan_request_from_msg`: a
  :class:`~thor_wbc.planning.session.ReplanRequest` ↔ ``thor_msgs/ReplanRequest``.
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Pose
from thor_msgs.msg import ContactState, DCMTrajectory, Footstep, FootstepPlan, ReplanRequest

from thor_wbc.finite import is_finite
from thor_wbc.planning.footsteps import Footstep as FootstepCore
from thor_wbc.planning.footsteps import FootPose, FootstepPlan as FootstepPlanCore, Pose2D
from thor_wbc.planning.session import MeasuredState, Plan, ReplanRequest as ReplanRequestCore
from thor_wbc.ros.convert import (points, quaternion_from_yaw, sec_to_stamp, stamp_to_sec, vectors, xyz,
                                  yaw_from_quaternion)
from thor_wbc.ros.messages import MessageError, dcm_trajectory_from_msg


def foot_to_pose(foot: FootPose | Pose2D) -> Pose:
    """A sole-centre (or stance-centre) pose as ``geometry_msgs/Pose`` (yaw only)."""
    pose = Pose()
    pose.position.x, pose.position.y = float(foot.x), float(foot.y)
    pose.position.z = float(getattr(foot, "z", 0.0))
    pose.orientation = quaternion_from_yaw(float(foot.yaw))
    return pose


def pose_to_foot(pose: Pose, what: str) -> FootPose:
    """``geometry_msgs/Pose`` → :class:`FootPose` (x, y, yaw, z).

    Raises:
        MessageError: non-finite values or a quaternion that is not of unit length.
    """
    p, q = pose.position, pose.orientation
    values = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        raise MessageError(f"{what}: non-finite pose {values}")
    if abs(math.sqrt(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2) - 1.0) > 1e-3:
        raise MessageError(f"{what}: orientation is not a unit quaternion")
    return FootPose(p.x, p.y, yaw_from_quaternion(q), p.z)


def _phase_per_sample(traj) -> np.ndarray:
    codes = []
    for ph in traj.phases:
        if ph.kind == "double":
            codes.append(ContactState.PHASE_DOUBLE_SUPPORT)
        else:
            codes.append(ContactState.PHASE_LEFT_SUPPORT if ph.stance_side == "left"
                         else ContactState.PHASE_RIGHT_SUPPORT)
    idx = np.clip(np.searchsorted(traj.phase_times, traj.t, side="right") - 1, 0, len(codes) - 1)
    return np.asarray(codes, dtype=np.uint8)[idx]


def plan_to_msgs(plan: Plan, stamp) -> tuple[FootstepPlan, DCMTrajectory]:
    """The two messages of a plan (``stamp``: the header stamp, when planned)."""
    steps = FootstepPlan()
    steps.header.stamp, steps.header.frame_id = stamp, "world"
    steps.plan_id, steps.goal_id, steps.steps_done = plan.plan_id, plan.goal_id, plan.steps_done
    steps.replan = plan.request_stamp is not None
    steps.request_stamp = sec_to_stamp(plan.request_stamp if plan.request_stamp is not None else 0.0)
    steps.start_time = sec_to_stamp(plan.start_time)
    fp = plan.footsteps
    steps.goal = foot_to_pose(fp.goal)
    steps.left_start, steps.right_start = foot_to_pose(fp.left_start), foot_to_pose(fp.right_start)
    steps.final_double_support_duration = float(fp.final_double_support_duration)
    for s in fp.steps:
        f = Footstep(side=Footstep.SIDE_LEFT if s.side == "left" else Footstep.SIDE_RIGHT,
                     step_duration=float(s.duration),
                     double_support_fraction=float(s.double_support_duration / s.duration) if s.duration > 0 else 0.0,
                     swing_apex=float(s.swing_apex_height))
        f.pose = foot_to_pose(s)
        steps.steps.append(f)
    traj = plan.dcm
    msg = DCMTrajectory()
    msg.header.stamp, msg.header.frame_id = stamp, "world"
    msg.plan_id = plan.plan_id
    msg.t0, msg.dt = sec_to_stamp(float(traj.t[0])), traj.dt
    msg.dcm, msg.dcm_velocity, msg.vrp = points(traj.xi), vectors(traj.xi_dot), points(traj.vrp)
    msg.cop, msg.com = points(traj.cop), points(traj.com)
    msg.omega, msg.omega_dot = traj.omega.tolist(), traj.omega_dot.tolist()
    msg.phase = _phase_per_sample(traj).tolist()
    return steps, msg


def plan_from_msgs(steps: FootstepPlan, dcm: DCMTrajectory) -> Plan:
    """A :class:`Plan` from its two messages (the DCM reference for sampling).

    Raises:
        MessageError: the ids differ, or a pose or timing is invalid.
    """
    if steps.plan_id != dcm.plan_id:
        raise MessageError(f"FootstepPlan {steps.plan_id} and DCMTrajectory {dcm.plan_id} are different plans")
    out = []
    for i, f in enumerate(steps.steps):
        pose = pose_to_foot(f.pose, f"step {i}")
        if not (math.isfinite(f.step_duration) and f.step_duration > 0.0 and 0.0 <= f.double_support_fraction < 1.0):
            raise MessageError(f"step {i}: invalid timing {f.step_duration} s, {f.double_support_fraction}")
        ds = f.step_duration * f.double_support_fraction
        out.append(FootstepCore("left" if f.side == Footstep.SIDE_LEFT else "right", pose.x, pose.y, pose.yaw,
                                pose.z, ds, f.step_duration - ds, f.swing_apex))
    goal = pose_to_foot(steps.goal, "goal")
    footsteps = FootstepPlanCore(pose_to_foot(steps.left_start, "left_start"),
                                 pose_to_foot(steps.right_start, "right_start"), tuple(out),
                                 float(steps.final_double_support_duration), Pose2D(goal.x, goal.y, goal.yaw))
    return Plan(footsteps, dcm_trajectory_from_msg(dcm), stamp_to_sec(steps.start_time), int(steps.plan_id),
                int(steps.goal_id), int(steps.steps_done),
                stamp_to_sec(steps.request_stamp) if steps.replan else None)


def replan_request_to_msg(req: ReplanRequestCore) -> ReplanRequest:
    m = ReplanRequest()
    m.header.stamp, m.header.frame_id = sec_to_stamp(req.stamp), "world"
    m.plan_id, m.next_step = int(req.plan_id), int(req.next_step)
    m.swing_time_left = float(req.swing_time_left)
    m.target_moved = req.target is not None
    if req.target is not None:
        m.target = foot_to_pose(req.target)
    m.stop = bool(req.stop)
    m.left_foot, m.right_foot = foot_to_pose(req.state.left_foot), foot_to_pose(req.state.right_foot)
    m.dcm.x, m.dcm.y, m.dcm.z = (float(v) for v in req.state.dcm)
    m.com.x, m.com.y, m.com.z = (float(v) for v in req.state.com)
    return m


def replan_request_from_msg(m: ReplanRequest) -> ReplanRequestCore:
    """Raises :class:`MessageError` for non-finite or malformed fields."""
    dcm, com = xyz(m.dcm), xyz(m.com)
    if not (is_finite(dcm) and is_finite(com) and math.isfinite(m.swing_time_left) and m.swing_time_left >= 0.0):
        raise MessageError("replan request: non-finite DCM, CoM or swing time")
    state = MeasuredState(pose_to_foot(m.left_foot, "left_foot"), pose_to_foot(m.right_foot, "right_foot"), dcm, com)
    return ReplanRequestCore(stamp_to_sec(m.header.stamp), int(m.plan_id), int(m.next_step), state,
                             float(m.swing_time_left), pose_to_foot(m.target, "target") if m.target_moved else None,
                             bool(m.stop))
