"""Planner node: operator goal → footsteps → time-varying DCM reference (Sec. 4.2).

Thin shell around :class:`thor_wbc.planning.session.PlannerSession`. Topics and services
are the ``planner`` row of docs/interfaces.md. Goals arrive as ``geometry_msgs/PoseStamped``
(frame ``world``; the heading is the quaternion's yaw); bad goals are rejected with the
reason on ``/planner/status`` and nothing is published on the plan topics.
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Pose, PoseStamped
from rclpy.node import Node
from std_srvs.srv import Trigger
from thor_msgs.msg import BehaviorStatus, ContactState, DCMTrajectory, Footstep, FootstepPlan, RobotState

from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.planning import DCMPlanner, DCMPlannerParams, FootstepParams, FootstepPlanError, FootstepPlanner
from thor_wbc.planning.footsteps import FootPose, Pose2D
from thor_wbc.planning.session import MeasuredState, PlannerSession, PlannerSessionError
from thor_wbc.robot import JOINT_NAMES, SOLE_SITES
from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.convert import (points, quaternion_from_yaw, sec_to_stamp, vectors, xyz,
                                  yaw_from_quaternion)
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params
from thor_wbc.ros.qos import qos

WORLD_FRAMES = ("", "world")


class PlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("planner")
        p = declare_node_params(self)
        self.session = PlannerSession(FootstepPlanner(FootstepParams.from_params(p["footsteps"])),
                                      DCMPlanner(DCMPlannerParams.from_params(p["dcm"])))
        self.robot = RobotDynamics.from_mjcf()
        self.state: RobotState | None = None
        self.pub_steps = self.create_publisher(FootstepPlan, itf.FOOTSTEPS.name, qos(itf.FOOTSTEPS.qos))
        self.pub_dcm = self.create_publisher(DCMTrajectory, itf.DCM_TRAJECTORY.name, qos(itf.DCM_TRAJECTORY.qos))
        self.pub_status = self.create_publisher(BehaviorStatus, itf.PLANNER_STATUS.name,
                                                qos(itf.PLANNER_STATUS.qos))
        self.create_subscription(RobotState, itf.ROBOT_STATE.name, self._on_state, qos(itf.ROBOT_STATE.qos))
        self.create_subscription(PoseStamped, itf.GOAL_POSE.name, self._on_goal, qos(itf.GOAL_POSE.qos))
        self.create_service(Trigger, "/planner/replan", self._on_replan)
        self._status("idle", True, "waiting for a goal on /goal_pose")

    # -- inputs ----------------------------------------------------------------------------------
    def _on_state(self, msg: RobotState) -> None:
        self.state = msg

    def _on_goal(self, msg: PoseStamped) -> None:
        try:
            goal = self._goal(msg)
            plan = self.session.plan_goal(goal, self._measured(), self._now())
        except (FootstepPlanError, PlannerSessionError, ValueError) as exc:
            reason = getattr(exc, "reason", "invalid")
            self.get_logger().warning(f"goal rejected ({reason}): {exc}")
            self._status("rejected", False, f"goal rejected ({reason}): {exc}")
            return
        self._publish(plan)
        self._status("planned", True, f"{len(plan.footsteps.steps)} steps to ({goal.x:.3f}, {goal.y:.3f}, "
                                      f"{goal.yaw:.3f}), {plan.footsteps.duration:.2f} s")

    def _on_replan(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        try:
            plan = self.session.replan(self._measured(), self._now())
        except (PlannerSessionError, ValueError) as exc:
            res.success, res.message = False, f"replan rejected ({getattr(exc, 'reason', 'invalid')}): {exc}"
            self._status("rejected", False, res.message)
            return res
        self._publish(plan)
        res.success, res.message = True, f"replanned: {len(plan.footsteps.steps)} steps left"
        self._status("planned", True, res.message)
        return res

    # -- helpers ---------------------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    @staticmethod
    def _goal(msg: PoseStamped) -> Pose2D:
        if msg.header.frame_id not in WORLD_FRAMES:
            raise PlannerSessionError("bad_frame", f"goal frame '{msg.header.frame_id}' is not 'world'")
        q = msg.pose.orientation
        values = (msg.pose.position.x, msg.pose.position.y, q.x, q.y, q.z, q.w)
        if not all(math.isfinite(v) for v in values):
            raise FootstepPlanError("non_finite", f"goal has non-finite values: {values}")
        norm = math.sqrt(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2)
        if abs(norm - 1.0) > 1e-3:
            raise PlannerSessionError("bad_orientation", f"goal orientation is not a unit quaternion (|q| = {norm:.4f})")
        return Pose2D(msg.pose.position.x, msg.pose.position.y, yaw_from_quaternion(q))

    def _measured(self) -> MeasuredState:
        s = self.state
        if s is None:
            raise PlannerSessionError("no_state", "no state estimate received on /state/robot yet")
        index = {n: i for i, n in enumerate(s.joint_names)}
        missing = [n for n in JOINT_NAMES if n not in index]
        if missing:
            raise PlannerSessionError("bad_state", f"state estimate lacks joints {missing}")
        if not all(math.isfinite(v) for v in (s.dcm.x, s.dcm.y, s.dcm.z)):
            raise PlannerSessionError("robot_down", "the state estimate has no DCM (NaN: the robot is down)")
        pose = s.pelvis_pose
        q = np.concatenate([[pose.position.x, pose.position.y, pose.position.z, pose.orientation.x,
                             pose.orientation.y, pose.orientation.z, pose.orientation.w],
                            [s.position[index[n]] for n in JOINT_NAMES]])
        self.robot.update(q, np.zeros(self.robot.nv))
        feet = {}
        for side, site in SOLE_SITES.items():
            m = self.robot.placement(site)
            yaw = math.atan2(m.rotation[1, 0], m.rotation[0, 0])
            feet[side] = FootPose(float(m.translation[0]), float(m.translation[1]), yaw, float(m.translation[2]))
        return MeasuredState(feet["left"], feet["right"], xyz(s.dcm), xyz(s.com))

    def _publish(self, plan) -> None:
        stamp = self.get_clock().now().to_msg()
        steps = FootstepPlan()
        steps.header.stamp, steps.header.frame_id = stamp, "world"
        steps.start_time = sec_to_stamp(plan.start_time)
        g = plan.footsteps.goal
        steps.goal = Pose()
        steps.goal.position.x, steps.goal.position.y = g.x, g.y
        steps.goal.orientation = quaternion_from_yaw(g.yaw)
        for s in plan.footsteps.steps:
            f = Footstep(side=Footstep.SIDE_LEFT if s.side == "left" else Footstep.SIDE_RIGHT,
                         step_duration=s.duration,
                         double_support_fraction=s.double_support_duration / s.duration,
                         swing_apex=s.swing_apex_height)
            f.pose.position.x, f.pose.position.y, f.pose.position.z = s.x, s.y, s.z
            f.pose.orientation = quaternion_from_yaw(s.yaw)
            steps.steps.append(f)
        traj = plan.dcm
        msg = DCMTrajectory()
        msg.header.stamp, msg.header.frame_id = stamp, "world"
        msg.t0, msg.dt = sec_to_stamp(float(traj.t[0])), traj.dt
        msg.dcm, msg.dcm_velocity, msg.vrp = points(traj.xi), vectors(traj.xi_dot), points(traj.vrp)
        msg.cop, msg.com = points(traj.cop), points(traj.com)
        msg.omega, msg.omega_dot = traj.omega.tolist(), traj.omega_dot.tolist()
        msg.phase = self._phase_per_sample(traj).tolist()
        self.pub_steps.publish(steps)
        self.pub_dcm.publish(msg)

    @staticmethod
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

    def _status(self, state: str, ok: bool, message: str) -> None:
        msg = BehaviorStatus(behavior="planner", state=state, ok=ok, message=message)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_status.publish(msg)


def main() -> None:
    run_node(PlannerNode)


if __name__ == "__main__":
    main()
