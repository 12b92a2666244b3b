"""Plots and videos are made from bags: check both on a small bag written here."""
from __future__ import annotations

import math

import numpy as np
import pytest

from thor_wbc.robot import JOINT_NAMES


def _write_bag(path, n=60):
    from geometry_msgs.msg import Point
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    from sensor_msgs.msg import JointState
    from thor_msgs.msg import ContactState, ControllerDiagnostics, JointCommand

    from thor_wbc.estimation.contacts import CONTACT_NAMES
    from thor_wbc.ros.convert import sec_to_stamp
    from thor_wbc.ros.typestore import stack_typestore

    store = stack_typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(t, ty, typestore=store) for t, ty in (
            ("/ground_truth/odom", "nav_msgs/msg/Odometry"), ("/joint_states", "sensor_msgs/msg/JointState"),
            ("/wbc/diagnostics", "thor_msgs/msg/ControllerDiagnostics"),
            ("/behavior/contacts", "thor_msgs/msg/ContactState"), ("/joint_command", "thor_msgs/msg/JointCommand"))}
        for k in range(n):
            t = 0.02 * k
            stamp = sec_to_stamp(t)
            odom = Odometry()
            odom.header.stamp = stamp
            odom.pose.pose.position.z = 1.0
            js = JointState(name=list(JOINT_NAMES), position=[0.1 * math.sin(t)] * 30)
            js.header.stamp = stamp
            d = ControllerDiagnostics()
            d.header.stamp = stamp
            d.dcm.x, d.dcm_reference.x, d.vrp_command.x, d.cop_admissible.x = 0.01 * k, 0.0, 0.02 * k, 0.005 * k
            cmd = JointCommand(joint_names=list(JOINT_NAMES), effort=[float(k)] * 30)
            cmd.header.stamp = stamp
            msgs = [("/ground_truth/odom", odom), ("/joint_states", js), ("/wbc/diagnostics", d),
                    ("/joint_command", cmd)]
            if k == 0:
                c = ContactState(names=list(CONTACT_NAMES), active=[True] * 8,
                                 positions=[Point(x=float(i % 2) * 0.25, y=float(i // 4) * 0.2) for i in range(8)])
                c.header.stamp = stamp
                msgs.append(("/behavior/contacts", c))
            for topic, m in msgs:
                w.write(conns[topic], int(t * 1e9), serialize_message(m))


def test_run_plot_reads_the_series_from_a_bag(tmp_path):
    from thor_wbc.viz.run_plots import load_run, plot_run

    _write_bag(tmp_path / "bag")
    run = load_run(tmp_path / "bag")
    np.testing.assert_allclose(run["vrp"][:, 0], 0.02 * np.arange(60))
    np.testing.assert_allclose(run["support_min"][0], [0.0, 0.0])
    np.testing.assert_allclose(run["support_max"][0], [0.25, 0.2])
    assert run["torque"].shape == (60, 12)
    assert run["t"][0] == 0.0, "default: time from the first diagnostics sample"
    late = load_run(tmp_path / "bag", origin=-0.5)   # a recorder that started 0.5 s into the run
    np.testing.assert_allclose(late["t"], run["t"] + 0.5)
    np.testing.assert_allclose(late["support_t"], run["support_t"] + 0.5)
    np.testing.assert_allclose(late["torque_t"], run["torque_t"] + 0.5)
    png = plot_run(tmp_path / "bag", tmp_path / "run.png")
    assert png.stat().st_size > 10_000


def test_video_has_one_frame_per_thirtieth_of_a_second(tmp_path):
    from thor_wbc.viz.video import VideoError, render_video

    _write_bag(tmp_path / "bag")
    try:
        mp4 = render_video(tmp_path / "bag", tmp_path / "run.mp4", width=160, height=120)
    except VideoError as exc:  # no EGL on this machine: the error must say so
        assert "off-screen rendering unavailable" in str(exc)
        pytest.skip(str(exc))
    import imageio.v2 as iio
    frames = iio.get_reader(mp4).count_frames()
    assert abs(frames - 1.18 * 30) <= 2


def test_plot_of_a_bag_without_controller_says_so(tmp_path):
    from thor_wbc.viz.run_plots import PlotError, plot_run
    from rosbags.rosbag2 import StoragePlugin, Writer

    with Writer(tmp_path / "empty", version=9, storage_plugin=StoragePlugin.MCAP):
        pass
    with pytest.raises(PlotError, match="/wbc/diagnostics"):
        plot_run(tmp_path / "empty", tmp_path / "x.png")


def test_events_at_the_same_time_share_one_mark():
    from thor_wbc.viz.run_plots import event_marks

    events = {"1: stand": 0.0, "4: push": 7.0, "5: recover": 7.0, "6: push": 11.0, "7: step": 11.004}
    assert event_marks(events) == [(0.0, "1"), (7.0, "4,5"), (11.0, "6,7")]
