"""Topic-level test of the planner node alone: goal → footsteps + DCM plan; bad goals rejected."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.ros


def _standing_state():
    from thor_msgs.msg import RobotState

    from thor_wbc.dynamics.model import RobotDynamics
    from thor_wbc.robot import JOINT_NAMES

    robot = RobotDynamics.from_mjcf()
    q = robot.q_nominal.copy()
    robot.update(q, np.zeros(robot.nv))
    msg = RobotState()
    msg.header.frame_id = "world"
    (msg.pelvis_pose.position.x, msg.pelvis_pose.position.y, msg.pelvis_pose.position.z) = map(float, q[:3])
    o = msg.pelvis_pose.orientation
    o.x, o.y, o.z, o.w = map(float, q[3:7])
    msg.joint_names = list(JOINT_NAMES)
    msg.position = [float(v) for v in q[7:]]
    msg.velocity = [0.0] * len(JOINT_NAMES)
    c = robot.com
    msg.com.x, msg.com.y, msg.com.z = map(float, c)
    msg.dcm.x, msg.dcm.y, msg.dcm.z = map(float, c)
    msg.omega = math.sqrt(9.81 / c[2])
    return msg, robot


def _goal(x, y, yaw, frame="world"):
    from geometry_msgs.msg import PoseStamped
    g = PoseStamped()
    g.header.frame_id = frame
    g.pose.position.x, g.pose.position.y = x, y
    g.pose.orientation.z, g.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return g


def test_planner_node_plans_a_goal_and_rejects_bad_ones(stack, probe):
    from geometry_msgs.msg import PoseStamped
    from thor_msgs.msg import BehaviorStatus, DCMTrajectory, FootstepPlan, RobotState

    from thor_wbc.ros.qos import qos

    stack("--nodes=planner")
    status = probe.collect("/planner/status", BehaviorStatus, "latched")
    plans = probe.collect("/planner/footsteps", FootstepPlan, "latched")
    dcms = probe.collect("/planner/dcm_trajectory", DCMTrajectory, "latched")
    assert probe.spin_until(lambda: status and status[-1].state == "idle", 20)
    state_pub = probe.node.create_publisher(RobotState, "/state/robot", qos("stream"))
    goal_pub = probe.node.create_publisher(PoseStamped, "/goal_pose", qos("status"))
    assert probe.spin_until(lambda: goal_pub.get_subscription_count() > 0 and
                            state_pub.get_subscription_count() > 0, 10)

    goal_pub.publish(_goal(0.5, 0.0, 0.0))            # before any state: rejected, says why
    assert probe.spin_until(lambda: status[-1].state == "rejected", 10)
    assert "no state estimate" in status[-1].message

    state, robot = _standing_state()
    state_pub.publish(state)
    probe.spin_for(0.3)
    goal_pub.publish(_goal(0.7, 0.0, 0.3))
    assert probe.spin_until(lambda: plans and dcms and status[-1].state == "planned", 20), \
        [s.message for s in status]
    plan, traj = plans[-1], dcms[-1]
    assert status[-1].ok
    assert len(plan.steps) >= 4, "0.7 m at <= 0.175 m per step needs at least 4 steps"
    assert all(abs(s.step_duration - 3.5) < 0.01 for s in plan.steps)
    last_two = plan.steps[-2:]
    mid = np.mean([[s.pose.position.x, s.pose.position.y] for s in last_two], axis=0)
    np.testing.assert_allclose(mid, [0.7, 0.0], atol=0.03)
    xi0 = np.array([traj.dcm[0].x, traj.dcm[0].y, traj.dcm[0].z])
    np.testing.assert_allclose(xi0, [state.dcm.x, state.dcm.y, state.dcm.z], atol=1e-9,
                               err_msg="the reference must start at the measured DCM (no jump)")
    assert len(traj.dcm) == len(traj.vrp) == len(traj.omega) == len(traj.phase) > 100
    assert all(w > 0 for w in traj.omega)

    # replan (start of a double support): the new reference starts at the new measured DCM
    from std_srvs.srv import Trigger
    client = probe.node.create_client(Trigger, "/planner/replan")
    assert client.wait_for_service(timeout_sec=10)
    state.dcm.x += 0.01
    state_pub.publish(state)
    probe.spin_for(0.3)
    n_dcm = len(dcms)
    future = client.call_async(Trigger.Request())
    assert probe.spin_until(lambda: future.done() and len(dcms) > n_dcm, 30)
    assert future.result().success, future.result().message
    new0 = dcms[-1].dcm[0]
    np.testing.assert_allclose([new0.x, new0.y], [state.dcm.x, state.dcm.y], atol=1e-9)

    n_plans = len(plans)
    for bad, why in ((_goal(float("nan"), 0.0, 0.0), "non_finite"), (_goal(50.0, 0.0, 0.0), "too_far"),
                     (_goal(0.5, 0.0, 0.0, frame="pelvis"), "bad_frame")):
        goal_pub.publish(bad)
        assert probe.spin_until(lambda: status[-1].state == "rejected" and why in status[-1].message, 10), \
            [s.message for s in status]
    probe.spin_for(0.3)
    assert len(plans) == n_plans, "a rejected goal must not publish a plan"
