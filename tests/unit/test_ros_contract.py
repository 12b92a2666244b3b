"""Foundation pieces that need no running stack: params, typestore, interface table, env."""
from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path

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

    from thor_wbc.params import flatten
    for section in yaml.safe_load(path.read_text()):
        if section == "/**":
            continue
        ours = flatten(load_params(section, path))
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


def test_message_doc_is_generated_from_the_message_files_and_every_field_is_documented():
    res = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "gen_message_doc.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    sys.path.insert(0, str(REPO_ROOT / "scripts"))
    from gen_message_doc import MSGS, parse

    bare = [f"{path.name}: {name}" for path in sorted(MSGS.glob("*/*.*")) for section in parse(path)[1]
            for _, name, units, comment in section if "=" not in name and not (units or comment)]
    assert not bare, f"fields without a comment saying what they are: {bare}"


@pytest.mark.parametrize("name", sorted(NODES))
def test_contract_types_and_modules_exist(name):
    from thor_wbc.ros.graph import message_class
    iface = NODES[name]
    importlib.import_module(iface.module)
    for topic in iface.publishes + iface.subscribes:
        message_class(topic.type)
    for srv in iface.services + iface.actions:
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
    assert rt["sim_bridge"]["mode"] == "realtime"
    assert all(rt[n]["skip_stale"] == "true" and "use_sim_time" not in rt[n] for n in nodes[1:]), \
        "every node runs on sim time, in real time too"
    assert rt["wbc_controller"]["wait_for_behavior"] == "false", "a decimated behaviour must not be waited for"
    periods = {n: float(rt[n][p]) for n, p in (("behavior", "step_period"), ("wbc_controller", "diagnostics_period"),
                                               ("state_estimator", "odometry_period"))}
    periods |= {p: float(rt["sim_bridge"][p]) for p in ("clock_period", "ground_truth_period")}
    assert all(0.0 < v <= 0.02 for v in periods.values()), periods
    from thor_wbc.ros import interfaces as itf
    for topic, node, param in ((itf.BEHAVIOR_STATUS, "behavior", "step_period"),
                               (itf.WBC_DIAG, "wbc_controller", "diagnostics_period"),
                               (itf.STATE_ODOM, "state_estimator", "odometry_period"),
                               (itf.CLOCK, "sim_bridge", "clock_period"),
                               (itf.TRUTH_ODOM, "sim_bridge", "ground_truth_period"),
                               (itf.TRUTH_COM, "sim_bridge", "ground_truth_period")):
        key = param if node == "sim_bridge" else node
        assert topic.rate == itf.decimated(node, param, round(1.0 / periods[key])), "the contract states the rate"
    assert float(rt["state_estimator"]["input_timeout"]) > periods["wbc_controller"] + \
        load_params("state_estimator")["input_timeout"], "the held Kalman input is not timed out by the period"
    r = timing_overrides(nodes, rate_hz=250)
    assert float(r["sim_bridge"]["control_rate_hz"]) == float(r["sim_bridge"]["can.control_rate_hz"]) == 250.0
    assert float(r["state_estimator"]["dt"]) == float(r["wbc_controller"]["dt"]) == 0.004
    assert set(timing_overrides(("sim_bridge", "gravity_comp"), realtime=True)) == {"sim_bridge"}
    params = {**load_params("sim_bridge"), **load_params("state_estimator"), **load_params("wbc_controller")}
    assert {"control_rate_hz", "dt", "mode", "clock_period", "ground_truth_period"} <= set(params), "overrides name parameters that exist"
    assert "control_rate_hz" in load_params("sim_bridge", PARAMS_DIR / "drives.yaml")["can"]
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(RunnerError, match="control rate"):
            timing_overrides(nodes, rate_hz=bad)
    slow = timing_overrides(nodes, realtime=True, time_scale=0.25)
    assert float(slow["sim_bridge"]["realtime.time_scale"]) == 0.25
    assert "time_scale" in load_params("sim_bridge")["realtime"], "the override names a parameter that exists"
    for bad in (0.0, -0.5, 1.5, float("nan")):
        with pytest.raises(RunnerError, match="time scale"):
            timing_overrides(nodes, realtime=True, time_scale=bad)
    with pytest.raises(RunnerError, match="real-time mode only"):
        timing_overrides(nodes, time_scale=0.5)


def _robot_state(frame_id: str = "world", reverse: bool = False, forces: int = 2, seed: int = 0):
    """A RobotState with random values, joints in stack or reverse order, as the estimator sends it."""
    from geometry_msgs.msg import Point
    from thor_msgs.msg import RobotState

    from thor_wbc.estimation.contacts import CONTACT_NAMES
    from thor_wbc.robot import JOINT_NAMES

    rng = np.random.default_rng(seed)
    n = len(JOINT_NAMES)
    m = RobotState()
    m.header.frame_id = m.contacts.header.frame_id = frame_id
    m.sensor_stamp.sec, m.sensor_stamp.nanosec = 3, int(rng.integers(0, 10**9))
    m.joint_names = list(JOINT_NAMES)[::-1] if reverse else list(JOINT_NAMES)
    m.position, m.velocity = rng.normal(size=n).tolist(), rng.normal(size=n).tolist()
    q = rng.normal(size=4)
    o = m.pelvis_pose.orientation
    o.x, o.y, o.z, o.w = (q / np.linalg.norm(q)).tolist()
    for v in (m.pelvis_pose.position, m.pelvis_twist.linear, m.pelvis_twist.angular, m.com, m.com_velocity, m.dcm,
              m.linear_momentum, m.angular_momentum):
        v.x, v.y, v.z = rng.normal(size=3).tolist()
    m.omega, m.support_height = float(rng.uniform(2, 4)), float(rng.normal())
    m.foot_normal_force = rng.normal(size=forces).tolist()
    c = m.contacts
    c.phase, c.names = 2, list(CONTACT_NAMES)
    c.active = [bool(a) for a in rng.integers(0, 2, len(CONTACT_NAMES))]
    c.positions = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in rng.normal(size=(len(CONTACT_NAMES), 3))]
    return m


@pytest.mark.parametrize("frame_id, reverse, forces", [("world", False, 2), ("w", True, 2), ("abcdefg", False, 0),
                                                       ("", True, 3)])
def test_estimate_from_cdr_bytes_equals_the_decoded_message(frame_id, reverse, forces):
    """The controller and behaviour read RobotState from raw bytes: field for field what rclpy decodes
    (alignment after strings of any length, an empty sequence, joints in another order)."""
    from rclpy.serialization import deserialize_message, serialize_message
    from thor_msgs.msg import RobotState

    from thor_wbc.ros.convert import cdr_stamp_ns
    from thor_wbc.ros.messages import EstimateFromMsg

    decoded, raw = EstimateFromMsg(), EstimateFromMsg()
    for seed in range(3):                          # the second message on: the cached name lists
        data = serialize_message(_robot_state(frame_id, reverse, forces, seed))
        want = decoded(deserialize_message(data, RobotState))
        got = raw.from_cdr(data)
        for name, value in vars(want).items():
            assert (np.array_equal(value, getattr(got, name)) if isinstance(value, np.ndarray)
                    else value == getattr(got, name)), name
        assert got.valid and cdr_stamp_ns(data, "sensor_stamp") == got.stamp_ns
        assert cdr_stamp_ns(data) == 0


def test_estimate_from_cdr_bytes_rejects_what_the_decoded_path_rejects():
    from rclpy.serialization import serialize_message

    from thor_wbc.ros.messages import EstimateFromMsg, MessageError

    read = EstimateFromMsg()
    m = _robot_state()
    m.joint_names = m.joint_names[1:]
    with pytest.raises(MessageError, match="lacks joints"):
        read.from_cdr(serialize_message(m))
    m = _robot_state()
    m.contacts.names = m.contacts.names[::-1]
    with pytest.raises(MessageError, match="contacts must name"):
        read.from_cdr(serialize_message(m))
    m = _robot_state()
    m.velocity = m.velocity[:-1]
    with pytest.raises(MessageError, match="velocities"):
        read.from_cdr(serialize_message(m))
    with pytest.raises(MessageError, match="malformed"):
        read.from_cdr(serialize_message(_robot_state())[:200])
    m = _robot_state()
    m.com.x = float("nan")
    assert not read.from_cdr(serialize_message(m)).valid
    for quat, why in (((0.0, 0.0, float("nan"), 1.0), "non-finite"), ((0.0, 0.0, 0.0, 2.0), "norm 2 is not 1")):
        m = _robot_state()
        o = m.pelvis_pose.orientation
        o.x, o.y, o.z, o.w = quat
        for e in (read.from_cdr(serialize_message(m)), read(m)):   # invalid with a reason, never raises
            assert not e.valid and why in e.reason, e.reason
    assert read.from_cdr(serialize_message(_robot_state())).valid


def test_robot_state_writer_serialises_what_rclpy_decodes():
    """The estimator writes /state/robot as CDR bytes: rclpy decodes every field of the estimate
    (stack joint order, frames, contacts), and the controller's reader gets the estimate back."""
    from rclpy.serialization import deserialize_message, serialize_message
    from thor_msgs.msg import RobotState

    from thor_wbc.estimation.contacts import CONTACT_NAMES
    from thor_wbc.robot import JOINT_NAMES
    from thor_wbc.ros.messages import EstimateFromMsg, RobotStateWriter

    e = EstimateFromMsg().from_cdr(serialize_message(_robot_state(seed=4)))   # an estimate with random values
    e.stamp_ns, e.phase = 7_123_456_789, 1
    m = deserialize_message(RobotStateWriter("odom", CONTACT_NAMES)(e, 0.45), RobotState)
    assert m.header.stamp == m.sensor_stamp == m.contacts.header.stamp and m.header.stamp.sec == 7
    assert m.header.stamp.nanosec == 123_456_789 and m.header.frame_id == m.contacts.header.frame_id == "odom"
    assert list(m.joint_names) == list(JOINT_NAMES) and list(m.contacts.names) == list(CONTACT_NAMES)
    p, o = m.pelvis_pose.position, m.pelvis_pose.orientation
    np.testing.assert_array_equal([p.x, p.y, p.z, o.x, o.y, o.z, o.w], np.r_[e.pelvis_position, e.pelvis_quat])
    np.testing.assert_array_equal(m.position, e.joint_position)
    np.testing.assert_array_equal(m.velocity, e.joint_velocity)
    np.testing.assert_array_equal([m.dcm.x, m.dcm.y, m.dcm.z, m.omega, m.support_height],
                                  np.r_[e.dcm, e.omega, e.support_height])
    np.testing.assert_array_equal([m.angular_momentum.z, *m.foot_normal_force], np.r_[e.angular_momentum[2],
                                                                                    e.foot_normal_force])
    assert m.contacts.phase == 1 and m.contacts.friction_coefficient == 0.45
    np.testing.assert_array_equal(m.contacts.active, e.contact_active)
    np.testing.assert_array_equal([[q.x, q.y, q.z] for q in m.contacts.positions], e.contact_positions)


def test_joint_command_writer_serialises_what_rclpy_decodes():
    from types import SimpleNamespace

    from rclpy.serialization import deserialize_message
    from thor_msgs.msg import JointCommand

    from thor_wbc.robot import JOINT_NAMES
    from thor_wbc.ros.messages import JointCommandWriter

    n = len(JOINT_NAMES)
    cmd = SimpleNamespace(mode=JointCommand.MODE_DAMPING, **{f: np.arange(n) * (k + 1.5)
                                                             for k, f in enumerate(JointCommandWriter.FIELDS)})
    m = deserialize_message(JointCommandWriter()(12_000_000_002, cmd), JointCommand)
    assert m.header.stamp == m.sensor_stamp and (m.sensor_stamp.sec, m.sensor_stamp.nanosec) == (12, 2)
    assert m.header.frame_id == "" and m.mode == JointCommand.MODE_DAMPING and list(m.joint_names) == list(JOINT_NAMES)
    for field in JointCommandWriter.FIELDS:
        np.testing.assert_array_equal(getattr(m, field), getattr(cmd, field))


def test_real_time_cpu_layout_isolates_the_control_chain():
    from thor_wbc.ros.runner import RunnerError, cpu_layout, parse_cpu_list

    nodes = ("sim_bridge", "state_estimator", "behavior", "wbc_controller")
    two = cpu_layout(nodes, realtime=True, available=frozenset({0, 1}))
    assert two == {"sim_bridge": {0}, "behavior": {0}, "state_estimator": {0}, "wbc_controller": {1}}
    three = cpu_layout(nodes, realtime=True, available=frozenset({0, 1, 2}))
    assert three == {"sim_bridge": {0}, "behavior": {0}, "state_estimator": {1}, "wbc_controller": {2}}
    four = cpu_layout(nodes, realtime=True, available=frozenset({0, 1, 2, 3}))
    assert four["wbc_controller"] == {3} and four["state_estimator"] == {2}
    assert four["sim_bridge"] == four["behavior"] == {0, 1}
    bring_up = cpu_layout(("sim_bridge", "state_estimator", "gravity_comp"), realtime=True,
                          available=frozenset({0, 1}))
    assert bring_up == {"sim_bridge": {0}, "gravity_comp": {0}, "state_estimator": {1}}, "no controller: the estimator"
    assert cpu_layout(nodes, realtime=False, available=frozenset({0, 1})) == {}, "lockstep: never pinned"
    assert cpu_layout(nodes, realtime=True, available=frozenset({0})) == {}, "one CPU: nothing to isolate"
    assert cpu_layout(("sim_bridge", "gravity_comp"), realtime=True, available=frozenset({0, 1})) == {}
    pinned = cpu_layout(nodes, realtime=True, pins={"behavior": frozenset({1})}, available=frozenset({0, 1}))
    assert pinned["behavior"] == {1} and pinned["sim_bridge"] == {0}, "a pin replaces one node's CPUs"
    assert cpu_layout(nodes, realtime=False, pins={"sim_bridge": frozenset({1})},
                      available=frozenset({0, 1})) == {"sim_bridge": {1}}
    with pytest.raises(RunnerError, match="not all available"):
        cpu_layout(nodes, realtime=True, pins={"sim_bridge": frozenset({7})}, available=frozenset({0, 1}))
    with pytest.raises(RunnerError, match="not one of the nodes started"):
        cpu_layout(nodes, realtime=True, pins={"planner": frozenset({0})}, available=frozenset({0, 1}))
    assert parse_cpu_list("1") == {1} and parse_cpu_list("0,2-3") == {0, 2, 3}
    for bad in ("", "a", "3-1", "-1", "1,,2"):
        with pytest.raises(RunnerError, match="CPU list"):
            parse_cpu_list(bad)
