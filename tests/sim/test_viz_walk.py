"""Walking figures (paper Figs. 9, 10, 12, 14) and the video overlay, from a small walk bag written here."""
from __future__ import annotations

import math

import numpy as np
import pytest

from thor_wbc.robot import CONTACT_SITES, JOINT_NAMES

N = 100                 # samples every 2 ms: 0.2 s
SWING = (30, 70)        # swing_left from sample 30 until sample 70 (0.06 s to 0.14 s)
LOAD = 400.0            # normal force on each sole [N]


def _write_walk_bag(path, topics=None):
    """A robot standing level with zero joints (soles flat on z = 0), both soles loaded; the CoP the
    QP wants is 3 cm ahead, 4 cm left of the measured one; one swing_left, one plan, one push."""
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Point, Vector3, WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    from sensor_msgs.msg import JointState
    from thor_msgs.msg import (BehaviorStatus, ControllerDiagnostics, DCMTrajectory, Footstep, FootstepPlan,
                               RobotState)
    from visualization_msgs.msg import Marker

    from thor_wbc.ros.convert import sec_to_stamp
    from thor_wbc.ros.typestore import stack_typestore
    from thor_wbc.viz.walk_plots import Kinematics

    kin = Kinematics()
    sites, _ = kin(np.array([0, 0, 0, 1, 0, 0, 0.0]), np.zeros(30))
    z = -sites[0, 2]                                   # pelvis height with the soles on the floor
    sites[:, 2] += z
    ft_mid = (sites[2] + sites[3]) / 2                 # the measured CoP: between the F/T origins
    types = {"/wbc/diagnostics": "thor_msgs/msg/ControllerDiagnostics", "/state/robot": "thor_msgs/msg/RobotState",
             "/ft/left": "geometry_msgs/msg/WrenchStamped", "/ft/right": "geometry_msgs/msg/WrenchStamped",
             "/behavior/status": "thor_msgs/msg/BehaviorStatus", "/planner/footsteps": "thor_msgs/msg/FootstepPlan",
             "/planner/dcm_trajectory": "thor_msgs/msg/DCMTrajectory", "/sim/pushes": "visualization_msgs/msg/Marker",
             "/ground_truth/odom": "nav_msgs/msg/Odometry", "/joint_states": "sensor_msgs/msg/JointState"}
    topics = topics or list(types)
    store = stack_typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(t, types[t], typestore=store) for t in topics}

        def put(topic, t, msg):
            if topic in conns:
                w.write(conns[topic], int(round(t * 1e9)), serialize_message(msg))

        plan = FootstepPlan(plan_id=1, goal_id=1, steps=[
            Footstep(side=s, step_duration=0.1) for s in (Footstep.SIDE_LEFT, Footstep.SIDE_RIGHT)])
        for k, step in enumerate(plan.steps):
            step.pose.position.x, step.pose.position.y = 0.2 * (k + 1), sites[k, 1]
            step.pose.orientation.w = 1.0
        put("/planner/footsteps", 0.0, plan)
        traj = DCMTrajectory(plan_id=1, dt=0.01, vrp=[Point(x=0.01 * i) for i in range(10)])
        put("/planner/dcm_trajectory", 0.0, traj)
        push = Marker(ns="pelvis", type=Marker.ARROW, points=[Point(y=0.3, z=z), Point(z=z)],
                      lifetime=Duration(nanosec=100_000_000))
        push.header.stamp = sec_to_stamp(0.1)
        put("/sim/pushes", 0.1, push)
        for k in range(N):
            t = 0.002 * k
            stamp = sec_to_stamp(t)
            d = ControllerDiagnostics(contact_names=list(CONTACT_SITES["left"]),
                                      contact_forces=[Vector3(z=LOAD / 4)] * 4)
            d.header.stamp = stamp
            d.dcm.x, d.dcm_reference.x, d.vrp_command.x = 0.01, 0.0, 0.02
            d.cop_admissible.x, d.cop_admissible.y = ft_mid[0] + 0.03, ft_mid[1] + 0.04
            s = RobotState(joint_names=list(JOINT_NAMES), position=[0.0] * 30)
            s.header.stamp = stamp
            s.pelvis_pose.position.z, s.pelvis_pose.orientation.w = z, 1.0
            s.com = Point(x=0.001 * k, z=z)
            status = BehaviorStatus(behavior="walk", state="swing_left" if SWING[0] <= k < SWING[1] else
                                    "double_support", step_index=1, step_count=2)
            status.header.stamp = stamp
            odom = Odometry()
            odom.header.stamp = stamp
            odom.pose.pose.position.z, odom.pose.pose.orientation.w = z, 1.0
            js = JointState(name=list(JOINT_NAMES), position=[0.0] * 30)
            js.header.stamp = stamp
            for topic, msg in (("/wbc/diagnostics", d), ("/state/robot", s), ("/behavior/status", status),
                               ("/ground_truth/odom", odom), ("/joint_states", js)):
                put(topic, t, msg)
            for side in ("left", "right"):
                ft = WrenchStamped()
                ft.header.stamp = stamp
                ft.wrench.force.z = LOAD
                put(f"/ft/{side}", t, ft)
    return ft_mid


def test_walk_figures_from_a_bag(tmp_path):
    from thor_wbc.viz.walk_plots import load_walk, measured_cop, plot_walk, qp_wrench

    ft_mid = _write_walk_bag(tmp_path / "bag")
    run = load_walk(tmp_path / "bag", origin=-1.0)
    assert len(run["diag"]["t"]) == N // 2, "the 500 Hz streams are read at 250 Hz"
    assert run["diag"]["t"][0] == pytest.approx(1.0), "time from the origin"
    t, cop = measured_cop(run)
    np.testing.assert_allclose(cop, np.tile(ft_mid[:2], (len(t), 1)), atol=1e-9)
    wrench = qp_wrench(run)
    np.testing.assert_allclose(wrench[:, :3], np.tile([0, 0, LOAD], (len(wrench), 1)), atol=1e-9)
    # corners 0.15 m ahead and 0.1 m behind the F/T origin, 100 N each: My = -(2 * 0.15 - 2 * 0.1) * 100
    np.testing.assert_allclose(wrench[:, 4], -10.0, atol=1e-9)
    swing = [p for p in run["phases"] if p[3] == "swing_left"]
    assert len(swing) == 1 and swing[0][:2] == pytest.approx((0.002 * SWING[0] + 1.0, 0.002 * SWING[1] + 1.0))

    pngs = plot_walk(tmp_path / "bag", tmp_path / "walk")
    assert [p.name for p in pngs] == ["fig9_dcm_vrp.png", "fig10_foot_wrench.png", "fig12_paths.png",
                                      "fig14_cop_error.png"], pngs.skipped
    assert all(p.stat().st_size > 10_000 for p in pngs)


def test_walk_figures_without_their_data_are_skipped_with_the_reason(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    from thor_wbc.viz.walk_plots import plot_walk

    _write_walk_bag(tmp_path / "diag", topics=["/wbc/diagnostics", "/behavior/status"])
    pngs = plot_walk(tmp_path / "diag", tmp_path / "out")
    assert [p.name for p in pngs] == ["fig9_dcm_vrp.png"]
    assert "/state/robot" in pngs.skipped["fig10_foot_wrench"]
    assert "/state/robot" in pngs.skipped["fig12_paths"]
    assert "/ft/left" in pngs.skipped["fig14_cop_error"]
    with Writer(tmp_path / "empty", version=9, storage_plugin=StoragePlugin.MCAP):
        pass
    pngs = plot_walk(tmp_path / "empty", tmp_path / "out2")
    assert pngs == [] and len(pngs.skipped) == 4 and "/wbc/diagnostics" in pngs.skipped["fig9_dcm_vrp"]


def test_overlay_draws_footholds_and_the_push_while_it_acts(tmp_path):
    import mujoco

    from thor_wbc.viz.video import _caption, _draw_scene, _overlay_series, _video_model

    _write_walk_bag(tmp_path / "bag")
    over = _overlay_series(tmp_path / "bag")
    assert [s[1] for s in over["states"]] == ["walk: double_support  (step 1/2)", "walk: swing_left  (step 1/2)",
                                              "walk: double_support  (step 1/2)"]
    model = _video_model(mujoco)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    push = "push on pelvis: 150 N along (+0.00, -1.00, +0.00) for 0.10 s"
    for t, geoms, caption in ((0.05, 2, []), (0.15, 3, [push]), (0.5, 3, [push + " (over)"]), (0.7, 2, [])):
        scene = mujoco.MjvScene(model, maxgeom=100)
        assert _draw_scene(mujoco, model, data, scene, over, t, np.array([0.125, 0.0625]), {}) == caption
        assert scene.ngeom == geoms, t
    types = [scene.geoms[k].type for k in range(2)]
    assert types == [mujoco.mjtGeom.mjGEOM_BOX] * 2
    frame = np.zeros((120, 160, 3), np.uint8)
    assert _caption(frame, ["sim time 1.00 s"]).any()


def test_video_of_a_walk_bag(tmp_path):
    from thor_wbc.viz.video import VideoError, render_video

    _write_walk_bag(tmp_path / "bag")
    try:
        mp4 = render_video(tmp_path / "bag", tmp_path / "walk.mp4", width=160, height=120, origin=0.0)
    except VideoError as exc:
        assert "off-screen rendering unavailable" in str(exc)
        pytest.skip(str(exc))
    import imageio.v2 as iio
    assert iio.get_reader(mp4).count_frames() == math.ceil(0.198 * 30)
