"""The ``state_estimator`` node as a process: one /state/robot and /state/odom per sensor stamp."""
from __future__ import annotations

import math
import os
import signal
from pathlib import Path

import pytest

from harness import Probe, start_node
from thor_wbc.ros.runner import stop_processes
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros.interfaces import STATE_ESTIMATOR

DOMAIN_ID = 150 + os.getpid() % 20          # this test's own domain (150-169)
PERIOD_NS = 2_000_000


@pytest.fixture(params=[False])
def node_and_probe(tmp_path: Path, request):
    log = tmp_path / "state_estimator.log"
    # the samples here are synthetic and noise-free: the same IMU and encoder values again and
    # again, which the frozen-stream checks would (rightly) refuse after 10 samples
    proc = start_node(STATE_ESTIMATOR.module, "state_estimator", "state_estimator.yaml", log, DOMAIN_ID,
                      "use_sim_time:=false", f"skip_stale:={'true' if request.param else 'false'}",
                      "imu_frozen_samples:=0", "encoders_frozen_samples:=0")
    probe = None
    try:
        probe = Probe(DOMAIN_ID)
        yield proc, probe, log
    finally:
        if probe is not None:
            probe.close()
        stop_processes([proc])


CONTACTS_ALL = ["l_toe_outer", "l_toe_inner", "l_heel_outer", "l_heel_inner",
                "r_toe_outer", "r_toe_inner", "r_heel_outer", "r_heel_inner"]


def _sensor_publishers(proc, probe, log, ready=lambda: True) -> dict:
    """Publishers of the four sensor topics, once the node subscribes to them and to the contact
    request (and ``ready()`` holds); all eight sole corners requested, μ 0.7."""
    from geometry_msgs.msg import Point, WrenchStamped
    from sensor_msgs.msg import Imu, JointState
    from thor_msgs.msg import ContactState
    from thor_wbc.ros.qos import qos

    node = probe.node
    types = (("/joint_states", JointState), ("/imu", Imu), ("/ft/left", WrenchStamped), ("/ft/right", WrenchStamped))
    pubs = {name: node.create_publisher(t, name, qos("stream")) for name, t in types}
    contacts_pub = node.create_publisher(ContactState, "/behavior/contacts", qos("latched"))
    assert probe.spin_until(lambda: proc.poll() is None and ready() and all(
        p.get_subscription_count() > 0 for p in (*pubs.values(), contacts_pub)), timeout=60.0), \
        "node did not subscribe:\n" + log.read_text(errors="replace")[-3000:]
    contacts = ContactState(names=CONTACTS_ALL, active=[True] * 8, friction_coefficient=0.7)
    contacts.positions = [Point() for _ in contacts.names]
    contacts_pub.publish(contacts)
    probe.spin_for(0.5)
    return pubs


def _standing_messages(q) -> tuple:
    """(JointState at joint angles ``q`` in stack order with zero rates, a level IMU, one sole F/T of
    296 N used for both feet), in the order of :func:`_sensor_publishers`."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import Imu, JointState

    js, imu, ft = JointState(name=list(JOINT_NAMES)), Imu(), WrenchStamped()
    js.position, js.velocity = list(map(float, q)), [0.0] * len(JOINT_NAMES)
    imu.orientation.w = 1.0
    ft.wrench.force.z = 296.0
    return js, imu, ft, ft


def _publish_sample(pubs: dict, k: int, msgs: tuple) -> None:
    """The four sensor messages of sample ``k`` (stamp k periods)."""
    from builtin_interfaces.msg import Time

    stamp = Time(sec=0, nanosec=k * PERIOD_NS)
    for pub, msg in zip(pubs.values(), msgs):
        msg.header.stamp = stamp
        pub.publish(msg)


def test_node_answers_every_sensor_stamp_once(node_and_probe) -> None:
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu, JointState
    from thor_msgs.msg import ContactState, RobotState

    proc, probe, log = node_and_probe
    states = probe.collect("/state/robot", RobotState)
    odoms = probe.collect("/state/odom", Odometry)
    pubs = _sensor_publishers(proc, probe, log)

    q_stand = RobotDynamics.from_mjcf().q_nominal[7:]
    order = list(range(len(JOINT_NAMES)))[::-1]           # message joint order differs from the stack's

    def publish(k: int, gyro_x: float = 0.0, only: tuple[str, ...] | None = None) -> None:
        stamp = Time(sec=0, nanosec=k * PERIOD_NS)
        js = JointState()
        js.header.stamp = stamp
        js.name = [JOINT_NAMES[i] for i in order]
        js.position = [float(q_stand[i]) for i in order]
        js.velocity = [0.0] * len(order)
        imu = Imu()
        imu.header.stamp = stamp
        imu.orientation.w = 1.0
        imu.angular_velocity.x = gyro_x
        msgs = {"/joint_states": js, "/imu": imu}
        for side in ("left", "right"):
            w = WrenchStamped()
            w.header.stamp = stamp
            w.wrench.force.z = 296.0
            msgs[f"/ft/{side}"] = w
        names = list(msgs) if k % 2 else list(msgs)[::-1]    # arrival order must not matter
        for name in names:
            if only is None or name in only:
                pubs[name].publish(msgs[name])

    stamps = [1, 2, 3, 4, 5, 7]
    for k in range(1, 8):
        publish(k, gyro_x=math.nan if k == 6 else 0.0)    # sample 6 is bad: not answered
        expected = sum(1 for s in stamps if s <= k)
        probe.spin_until(lambda: len(states) >= expected and len(odoms) >= expected, timeout=10.0)
    publish(8, only=("/joint_states", "/imu"))         # incomplete sample, overtaken by sample 9
    publish(9)
    stamps.append(9)
    probe.spin_until(lambda: len(states) >= len(stamps) and len(odoms) >= len(stamps), timeout=10.0)
    publish(9)                                         # sim_bridge's start-up republish: answered again
    stamps.append(9)
    probe.spin_until(lambda: len(states) >= len(stamps), timeout=10.0)
    probe.spin_for(0.5)
    assert "arrived after" not in log.read_text(errors="replace")
    publish(3, only=("/imu",))                         # really late: ignored with a warning ...
    publish(10)                                        # ... when it is taken (with the next sample's
    stamps.append(10)                                  # messages, if /imu is not the waking topic)
    probe.spin_until(lambda: len(states) >= len(stamps), timeout=10.0)
    probe.spin_for(0.5)
    text = log.read_text(errors="replace")
    assert "/imu at t=0.0060 s arrived after that sample was answered" in text
    got = [s.sensor_stamp.nanosec // PERIOD_NS for s in states]
    assert got == stamps, text[-3000:]
    assert [o.header.stamp.nanosec // PERIOD_NS for o in odoms] == stamps
    assert "estimate invalid" in text and "imu_gyro" in text
    assert "t=0.0160 s dropped" in text and "'/ft/left', '/ft/right'" in text
    for s in states:
        assert s.header.stamp == s.sensor_stamp and s.header.frame_id == "world"
        assert list(s.joint_names) == list(JOINT_NAMES)
        assert list(s.position) == pytest.approx(list(q_stand))
        assert s.pelvis_pose.position.z == pytest.approx(1.0015, abs=2e-3)      # stand keyframe height
        assert 0.8 < s.com.z < s.pelvis_pose.position.z and s.omega > 0
        assert s.contacts.phase == ContactState.PHASE_DOUBLE_SUPPORT and all(s.contacts.active)
        assert s.contacts.friction_coefficient == pytest.approx(0.7)
    assert odoms[-1].child_frame_id == "pelvis"
    assert odoms[-1].pose.pose.position.z == pytest.approx(states[-1].pelvis_pose.position.z)


@pytest.mark.parametrize("node_and_probe", [True], indirect=True)
def test_skip_stale_answers_the_newest_sample_of_a_backlog(node_and_probe) -> None:
    """Real time (skip_stale): a burst of complete samples is not worked through one by one;
    the newest is always answered, answers stay in stamp order, and every sample sent is
    answered, skipped as stale or dropped as incomplete exactly once."""
    from thor_msgs.msg import RobotState

    proc, probe, log = node_and_probe
    states = probe.collect("/state/robot", RobotState)
    pubs = _sensor_publishers(proc, probe, log)

    msgs = _standing_messages(RobotDynamics.from_mjcf().q_nominal[7:])
    sent = 200
    for k in range(1, sent + 1):                     # back to back: far faster than the node answers
        _publish_sample(pubs, k, msgs)
    last = sent * PERIOD_NS
    assert probe.spin_until(lambda: states and states[-1].sensor_stamp.nanosec == last, timeout=20.0), \
        log.read_text(errors="replace")[-3000:]
    probe.spin_for(0.3)
    got = [s.sensor_stamp.nanosec for s in states]
    assert got == sorted(set(got)), "answers in stamp order, each at most once"
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=10)
    text = log.read_text(errors="replace")
    import re
    m = re.search(r"answered (\d+) samples, skipped (\d+) stale.*; (\d+) incomplete dropped", text)
    assert m, text[-3000:]
    answered, skipped, dropped = int(m[1]), int(m[2]), int(m[3])
    assert answered == len(got) and answered + skipped + dropped == sent, text[-3000:]
    assert skipped > 0, "a 200-sample burst must leave a backlog to skip"


def test_reset_service_reinitialises_the_estimate(node_and_probe) -> None:
    """``/state_estimator/reset`` (after ``/sim/reset``): the latched contacts are forgotten and the
    next sample starts again from the configured start pose."""
    from std_srvs.srv import Trigger
    from thor_msgs.msg import RobotState

    proc, probe, log = node_and_probe
    states = probe.collect("/state/robot", RobotState)
    reset = probe.node.create_client(Trigger, "/state_estimator/reset")
    pubs = _sensor_publishers(proc, probe, log, ready=reset.service_is_ready)

    q = RobotDynamics.from_mjcf().q_nominal[7:].copy()

    def sample(k: int) -> RobotState:
        _publish_sample(pubs, k, _standing_messages(q))
        assert probe.spin_until(lambda: states and states[-1].sensor_stamp.nanosec == k * PERIOD_NS,
                                timeout=10.0), log.read_text(errors="replace")[-3000:]
        return states[-1]

    start = sample(1).pelvis_pose.position
    assert (start.x, start.y) == pytest.approx((0.0, 0.0), abs=1e-9)    # initial_pelvis_xy
    for side in ("l", "r"):                       # swing both legs back, soles flat: the pelvis moves
        q[JOINT_NAMES.index(f"{side}_hip_pitch")] += 0.1          # forward over the latched feet
        q[JOINT_NAMES.index(f"{side}_ankle_pitch")] -= 0.1
    moved = sample(2).pelvis_pose.position
    assert abs(moved.x - start.x) > 0.05, "the pelvis moves over the latched contacts"
    future = reset.call_async(Trigger.Request())
    assert probe.spin_until(future.done, timeout=10.0)
    assert future.result().success and "re-initialised" in future.result().message
    again = sample(3).pelvis_pose.position
    assert (again.x, again.y) == pytest.approx((0.0, 0.0), abs=1e-9), "started again from the start pose"
    assert again.z == pytest.approx(moved.z, abs=1e-9), "same posture, same height over the soles"
