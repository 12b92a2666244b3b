"""Foundation pieces that need no running stack: params, typestore, interface table, env."""
from __future__ import annotations

import importlib
import os
import subprocess
import sys

import numpy as np
import pytest

from thor_wbc.params import PARAMS_DIR, REPO_ROOT, ParamsError, load_params
from thor_wbc.ros.env import FASTDDS_PROFILE, apply_local_ros_defaults
from thor_wbc.ros.interfaces import NODES


def test_params_loader_merges_shared_section(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    a: 1\n    nest: {x: 1, y: 2}\n"
                 "node_a:\n  ros__parameters:\n    b: 2\n    nest: {y: 5}\n")
    assert load_params("node_a", f) == {"a": 1, "b": 2, "nest": {"x": 1, "y": 5}}
    with pytest.raises(ParamsError, match="no section 'node_b'"):
        load_params("node_b", _only_section(tmp_path))
    with pytest.raises(ParamsError, match="not found"):
        load_params("node_a", tmp_path / "missing.yaml")


def _only_section(tmp_path):
    f = tmp_path / "q.yaml"
    f.write_text("node_a:\n  ros__parameters:\n    b: 2\n")
    return f


def test_every_params_file_is_ros2_format():
    import yaml
    files = sorted(PARAMS_DIR.glob("*.yaml"))
    assert files, "params/ holds no parameter files"
    for f in files:
        doc = yaml.safe_load(f.read_text())
        assert isinstance(doc, dict) and doc, f
        for section, body in doc.items():
            assert set(body) == {"ros__parameters"}, f"{f.name}:{section} must hold only ros__parameters"


@pytest.mark.parametrize("path", sorted(PARAMS_DIR.glob("*.yaml")), ids=lambda p: p.name)
def test_params_files_parse_with_rcl(path):
    """Nodes receive these files with --params-file: rcl's parser must accept them."""
    from thor_wbc.ros.paramcheck import check_params_file
    check_params_file(path)


@pytest.mark.parametrize("path", sorted(PARAMS_DIR.glob("*.yaml")), ids=lambda p: p.name)
def test_ros_free_loader_reads_the_same_values_as_rcl(path):
    """A node (rcl's --params-file parser) and a core (load_params) see the same values and types."""
    import rclpy
    import yaml

    from thor_wbc.ros.params import _flatten
    for section in yaml.safe_load(path.read_text()):
        if section == "/**":
            continue
        ours = _flatten(load_params(section, path))
        context = rclpy.Context()
        rclpy.init(context=context, args=["--ros-args", "--params-file", str(path)])
        try:
            node = rclpy.create_node(section, context=context, automatically_declare_parameters_from_overrides=True,
                                     start_parameter_services=False)
            theirs = {n: p.value for n, p in node.get_parameters_by_prefix("").items()}
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
        for name, value in ours.items():
            if isinstance(value, list) and not value:
                continue  # rcl cannot type an empty list; nodes pass it on undeclared
            rcl = theirs[name]
            rcl = list(rcl) if hasattr(rcl, "__len__") and not isinstance(rcl, str) else rcl
            assert rcl == value and type(rcl) is type(value) or (
                isinstance(value, list) and [type(v) for v in value] == [type(v) for v in rcl]
                and rcl == value), f"{path.name}: {name}: load_params {value!r} vs rcl {rcl!r}"


def test_rcl_rejection_names_the_file(tmp_path):
    from thor_wbc.ros.paramcheck import ParamsFileError, check_params_file
    bad = tmp_path / "bad.yaml"
    bad.write_text("n:\n  ros__parameters:\n    m: [[1.0, 2.0], [3.0, 4.0]]\n")
    with pytest.raises(ParamsFileError, match="bad.yaml"):
        check_params_file(bad)


def test_local_ros_defaults_do_not_override_user_choice(monkeypatch):
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    monkeypatch.setenv("ROS_DOMAIN_ID", "17")
    env = apply_local_ros_defaults()
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["ROS_DOMAIN_ID"] == "17"
    monkeypatch.setenv("FASTDDS_DEFAULT_PROFILES_FILE", "/mine.xml")
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in apply_local_ros_defaults()


def _fastdds_output(profile: Path) -> str:
    """Output of a process that creates a node and a publisher with ``profile`` loaded."""
    code = ("import rclpy; from std_msgs.msg import String; rclpy.init(); n = rclpy.create_node('profile_check'); "
            "n.create_publisher(String, 'profile_check', 10); n.destroy_node(); rclpy.shutdown()")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ, ROS_DOMAIN_ID="99", FASTRTPS_DEFAULT_PROFILES_FILE=str(profile)))
    assert res.returncode == 0, res.stderr
    return res.stdout + res.stderr  # Fast DDS logs its errors on stdout


def test_fastdds_profile_is_the_default_and_fast_dds_accepts_it(monkeypatch, tmp_path):
    monkeypatch.delenv("FASTDDS_DEFAULT_PROFILES_FILE", raising=False)
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    env = apply_local_ros_defaults()
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(FASTDDS_PROFILE)
    # Fast DDS reports a profile it cannot parse and goes on with its defaults
    assert "XMLPARSER" not in _fastdds_output(FASTDDS_PROFILE)
    bad = tmp_path / "bad.xml"
    bad.write_text(FASTDDS_PROFILE.read_text().replace("heartbeatPeriod", "heartbeat_period"))
    assert "XMLPARSER" in _fastdds_output(bad)  # the check sees a profile Fast DDS rejects


def test_interface_doc_is_generated_from_the_table():
    res = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "gen_interface_doc.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize("name", sorted(NODES))
def test_contract_types_and_modules_exist(name):
    from thor_wbc.ros.graph import message_class
    iface = NODES[name]
    importlib.import_module(iface.module)
    for topic in iface.publishes + iface.subscribes:
        message_class(topic.type)
    for srv in iface.services:
        message_class(srv.type)
    if iface.ready_topic:
        assert iface.ready_topic in {t.name for t in iface.publishes}


def test_custom_messages_roundtrip_between_rclpy_and_rosbags():
    """The typestore built from msgs/ decodes what rclpy serialises (bags of custom types)."""
    from geometry_msgs.msg import Point
    from rclpy.serialization import serialize_message
    from thor_msgs.msg import ContactState, RobotState

    from thor_wbc.ros.typestore import stack_typestore

    msg = RobotState()
    msg.joint_names = ["a", "b"]
    msg.position = [0.5, -1.25]
    msg.omega = 3.3
    msg.contacts = ContactState(phase=ContactState.PHASE_LEFT_SUPPORT, names=["l_toe_outer"], active=[True],
                                positions=[Point(x=1.0, y=2.0, z=3.0)], friction_coefficient=0.7)
    store = stack_typestore()
    decoded = store.deserialize_cdr(serialize_message(msg), "thor_msgs/msg/RobotState")
    assert decoded.joint_names == ["a", "b"]
    np.testing.assert_array_equal(decoded.position, [0.5, -1.25])
    assert decoded.omega == 3.3
    assert decoded.contacts.phase == ContactState.PHASE_LEFT_SUPPORT
    assert decoded.contacts.positions[0].y == 2.0


@pytest.mark.parametrize("fields", [{}, {"name": ["a"]}, {"name": ["a"], "position": [1.0]},
                                    {"name": ["a"], "position": [], "velocity": [2.5], "effort": [3.5]}])
def test_decode_tolerates_fast_cdr_trailing_bytes(fields):
    """rclpy serialises messages ending in empty sequences with trailing bytes rosbags rejects."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from thor_wbc.ros.typestore import decode
    got = decode(serialize_message(JointState(**fields)), "sensor_msgs/msg/JointState")
    for key, value in fields.items():
        assert list(getattr(got, key)) == value


def test_timing_overrides_keep_the_control_period_consistent():
    from thor_wbc.ros.runner import RunnerError, timing_overrides

    nodes = ("sim_bridge", "state_estimator", "behavior", "wbc_controller")
    rt = timing_overrides(nodes, realtime=True)
    assert rt["sim_bridge"] == {"mode": "realtime"}
    assert all(rt[n]["skip_stale"] == "true" for n in nodes[1:])
    assert rt["wbc_controller"]["wait_for_behavior"] == "false"
    r = timing_overrides(nodes, rate_hz=250)
    assert float(r["sim_bridge"]["control_rate_hz"]) == float(r["sim_bridge"]["can.control_rate_hz"]) == 250.0
    assert float(r["state_estimator"]["dt"]) == float(r["wbc_controller"]["dt"]) == 0.004
    assert set(timing_overrides(("sim_bridge", "gravity_comp"), realtime=True)) == {"sim_bridge"}
    params = {**load_params("sim_bridge"), **load_params("state_estimator"), **load_params("wbc_controller")}
    assert {"control_rate_hz", "dt", "mode"} <= set(params), "overrides name parameters that exist"
    assert "control_rate_hz" in load_params("sim_bridge", PARAMS_DIR / "drives.yaml")["can"]
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(RunnerError, match="control rate"):
            timing_overrides(nodes, rate_hz=bad)
