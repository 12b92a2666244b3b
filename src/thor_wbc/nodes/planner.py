"""Planner node: operator goal → footsteps → time-varying DCM reference (Sec. 4.2, Eqs. 4-9).

Thin shell around :class:`thor_wbc.planning.session.PlannerSession`: answers goals
(``/goal_pose``, ``/planner/plan_goal``) and the behaviour's replan requests with a plan on the
plan topics, or with the reason on ``/planner/status``. Topics and services: the ``planner`` rows
of docs/interfaces.md; the replan protocol: docs/planning.md and docs/walking.md.
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from std_srvs.srv import Trigger
from thor_msgs.msg import BehaviorStatus, DCMTrajectory, FootstepPlan, ReplanRequest, RobotState
from thor_msgs.srv import PlanGoal

from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.planning import CircleRegion, DCMPlanner, DCMPlannerParams, FootstepParams, FootstepPlanError, FootstepPlanner
from thor_wbc.params import NodeParams, ParamDoc, field_docs
from thor_wbc.planning.dcm_planner import MPCParams
from thor_wbc.planning.footsteps import FootPose, Pose2D
from thor_wbc.planning.session import (OVERRIDE_DOCS, GoalOverrides, MeasuredState, PlannerSession,
                                      PlannerSessionError)
from thor_wbc.robot import JOINT_NAMES, SOLE_SITES
from thor_wbc.ros import interfaces as itf
from thor_wbc.ros.convert import xyz, yaw_from_quaternion
from thor_wbc.ros.messages import MessageError
from thor_wbc.ros.plan_messages import plan_to_msgs, replan_request_from_msg
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params, declare_option
from thor_wbc.ros.qos import qos

WORLD_FRAMES = ("", "world")

PARAMS = NodeParams("planner", ("planner.yaml",), {
    **field_docs(FootstepParams, "footsteps."), **field_docs(DCMPlannerParams, "dcm."),
    **field_docs(MPCParams, "dcm.mpc."), **OVERRIDE_DOCS}, {
    "keep_out_circles": ([], ParamDoc("keep-out circles for every goal and route, flat [x, y, radius, ...] (world)",
                                      "m")),
})
"""Every parameter of section ``planner``: the footstep and DCM planners' fields and the override limits."""


class PlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("planner")
        p = declare_node_params(self, PARAMS)
        self.override_limits = p["overrides"]
        self.session = PlannerSession(FootstepPlanner(FootstepParams.from_params(p["footsteps"])),
                                      DCMPlanner(DCMPlannerParams.from_params(p["dcm"])), self._keep_out())
        self.robot = RobotDynamics.from_mjcf()
        self.state: RobotState | None = None
        self.pub_steps = self.create_publisher(FootstepPlan, itf.FOOTSTEPS.name, qos(itf.FOOTSTEPS.qos))
        self.pub_dcm = self.create_publisher(DCMTrajectory, itf.DCM_TRAJECTORY.name, qos(itf.DCM_TRAJECTORY.qos))
        self.pub_status = self.create_publisher(BehaviorStatus, itf.PLANNER_STATUS.name,
                                                qos(itf.PLANNER_STATUS.qos))
        self.create_subscription(RobotState, itf.ROBOT_STATE.name, self._on_state, qos(itf.ROBOT_STATE.qos))
        self.create_subscription(PoseStamped, itf.GOAL_POSE.name, self._on_goal, qos(itf.GOAL_POSE.qos))
        self.create_subscription(ReplanRequest, itf.REPLAN_REQUEST.name, self._on_replan_request,
                                 qos(itf.REPLAN_REQUEST.qos))
        self.create_service(Trigger, "/planner/replan", self._on_replan)
        self.create_service(PlanGoal, "/planner/plan_goal", self._on_plan_goal)
        self._status("idle", True, "waiting for a goal on /goal_pose")

    def _keep_out(self) -> list[CircleRegion]:
        """The ``keep_out_circles`` parameter: a flat list x, y, radius, ... [m] of keep-out circles."""
        flat = declare_option(self, PARAMS, "keep_out_circles")
        if len(flat) % 3 or any(not math.isfinite(v) for v in flat) or any(r <= 0 for r in flat[2::3]):
            raise ValueError(f"keep_out_circles must be finite triples x, y, radius > 0, got {flat}")
        return [CircleRegion(*flat[i:i + 3]) for i in range(0, len(flat), 3)]

    # -- inputs ----------------------------------------------------------------------------------
    def _on_state(self, msg: RobotState) -> None:
        self.state = msg

    def _on_goal(self, msg: PoseStamped) -> None:
        self._plan_goal(msg, GoalOverrides())

    def _on_plan_goal(self, req: PlanGoal.Request, res: PlanGoal.Response) -> PlanGoal.Response:
        plan, res.reason = self._plan_goal(req.goal, GoalOverrides(req.step_duration, req.stride))
        res.accepted = plan is not None
        if plan is not None:
            res.plan_id, res.step_count = plan.plan_id, len(plan.footsteps.steps)
            res.duration = float(plan.footsteps.duration)
            res.step_duration = float(plan.footsteps.steps[0].duration) if plan.footsteps.steps else 0.0
        return res

    def _plan_goal(self, msg: PoseStamped, overrides: GoalOverrides):
        """Plan ``msg`` and publish it: (plan, summary), or (None, why) with the rejection on /planner/status."""
        try:
            goal = self._goal(msg)
            params = overrides.apply(self.session.footstep_planner.params, self.override_limits)
            plan = self.session.plan_goal(goal, self._measured(), self._now(), params)
        except (FootstepPlanError, PlannerSessionError, ValueError) as exc:
            reason = getattr(exc, "reason", "invalid")
            text = f"goal rejected ({reason}): {exc}"
            self.get_logger().warning(text)
            self._status("rejected", False, text)
            return None, text
        self._publish(plan)
        text = (f"{len(plan.footsteps.steps)} steps to ({goal.x:.3f}, {goal.y:.3f}, {goal.yaw:.3f}), "
                f"{plan.footsteps.duration:.2f} s")
        self._status("planned", True, text)
        return plan, text

    def _on_replan_request(self, msg: ReplanRequest) -> None:
        try:
            plan = self.session.handle(replan_request_from_msg(msg))
        except (MessageError, FootstepPlanError, PlannerSessionError, ValueError) as exc:
            reason = getattr(exc, "reason", "invalid")
            self.get_logger().warning(f"replan request rejected ({reason}): {exc}")
            self._status("rejected", False, f"replan rejected ({reason}): {exc}", msg.header.stamp)
            return
        self._publish(plan, msg.header.stamp)
        self._status("planned", True, f"replanned plan {msg.plan_id} from step {msg.next_step}: plan {plan.plan_id}, "
                                      f"{len(plan.footsteps.steps)} steps left", msg.header.stamp)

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
        """The time a plan from the measured state starts: that state sample's (so a plan depends only
        on the sample it was made from, not on when it was made: reproducible lockstep runs)."""
        return self._stamp().sec + self._stamp().nanosec * 1e-9

    def _stamp(self):
        """Stamp of the plan messages: the newest state sample's (the clock's before the first)."""
        return self.state.header.stamp if self.state is not None else self.get_clock().now().to_msg()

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

    def _publish(self, plan, stamp=None) -> None:
        """``stamp``: the replan request's (default: the state sample's the plan was made from)."""
        steps, dcm = plan_to_msgs(plan, stamp if stamp is not None else self._stamp())
        self.pub_dcm.publish(dcm)             # first: the controller must hold it when the references name it
        self.pub_steps.publish(steps)

    def _status(self, state: str, ok: bool, message: str, request_stamp=None) -> None:
        msg = BehaviorStatus(behavior="planner", state=state, ok=ok, message=message)
        msg.header.stamp = request_stamp if request_stamp is not None else self._stamp()
        if request_stamp is not None:
            msg.sensor_stamp = request_stamp
        self.pub_status.publish(msg)


def main() -> None:
    run_node(PlannerNode)


if __name__ == "__main__":
    main()
