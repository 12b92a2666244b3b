"""sim_bridge and gravity_comp as separate ROS 2 processes: lockstep, hold, services, real time."""
from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from harness import Probe
from harness import start_node as harness_start_node
from thor_wbc.ros.convert import stamp_to_ns
from thor_wbc.ros.runner import stop_processes

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
DOMAIN = 150 + os.getpid() % 50  # this file's own domain band (150-199)


def start_node(module: str, name: str, params: str, log: Path, *overrides: str) -> subprocess.Popen:
    return harness_start_node(module, name, params, log, DOMAIN, *overrides)


def stop(procs: list[subprocess.Popen]) -> list[int | None]:
    """SIGTERM, then SIGKILL after 10 s; return the exit codes (None: had to be killed)."""
    return stop_processes(procs)


def stamp(msg) -> int:
    return stamp_to_ns(msg.header.stamp)


def call(probe: Probe, srv_type, name: str, request, timeout: float = 10.0):
    client = probe.node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=timeout), f"service {name} not available"
    future = client.call_async(request)
    assert probe.spin_until(future.done, timeout), f"{name}: no response"
    return future.result()


@pytest.fixture
def probe():
    p = Probe(DOMAIN)
    yield p
    p.close()


def test_lockstep_hanging_robot_with_gravity_comp(probe, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from thor_msgs.srv import Push, SetTerrain
    from visualization_msgs.msg import Marker

    states = probe.collect("/joint_states", JointState)
    pushes = probe.collect("/sim/pushes", Marker, "latched")
    diags = probe.collect("/drives/diagnostics", DiagnosticArray, "status")
    procs = []
    try:
        procs.append(start_node("sim_bridge.node", "sim_bridge", "sim_bridge.yaml", tmp_path / "sim.log",
                                "fixed_base:=true"))
        assert probe.spin_until(lambda: len(states) > 0, 30), (tmp_path / "sim.log").read_text()
        first = stamp(states[0])
        probe.spin_for(1.0)
        assert all(stamp(m) == first for m in states), "lockstep: no step before the first command"
        assert len(states) >= 3, "the initial sample is republished for late joiners"
        procs.append(start_node("thor_wbc.nodes.gravity_comp", "gravity_comp", "gravity_comp.yaml",
                                tmp_path / "gc.log", "use_sim_time:=true"))
        period = 2_000_000
        assert probe.spin_until(lambda: stamp(states[-1]) >= first + 600 * period, 45), (
            (tmp_path / "sim.log").read_text() + (tmp_path / "gc.log").read_text())

        stamps = np.array([stamp(m) for m in states])
        moving = stamps[stamps > first]
        assert np.all(np.diff(moving) == period), "every control period published exactly once, in order"
        assert moving[0] == first + period
        q = np.array([m.position for m in states])
        drift = np.abs(q - q[0]).max()
        assert drift < 0.01, f"hanging robot drifted {drift:.4f} rad"
        assert diags and diags[-1].status[0].values

        bad = Push.Request(body="pelvis", duration=-1.0)
        bad.force.x = math.nan
        resp = call(probe, Push, "/sim/push", bad)
        assert not resp.accepted and resp.reason
        good = Push.Request(body="torso", duration=0.05)
        good.force.y = 20.0
        assert call(probe, Push, "/sim/push", good).accepted
        assert probe.spin_until(lambda: len(pushes) == 1, 5), "one arrow per accepted push, none for the rejected"
        tail, head = (np.array([p.x, p.y, p.z]) for p in pushes[0].points)
        np.testing.assert_allclose(head - tail, [0.0, 0.04, 0.0], atol=1e-12)   # 2 mm/N along the force
        assert pushes[0].ns == "torso" and pushes[0].lifetime.nanosec == 50_000_000
        resp = call(probe, SetTerrain, "/sim/set_terrain", SetTerrain.Request(terrain="lava"))
        assert not resp.accepted and "unknown terrain" in resp.reason

        assert stop(procs[1:]) == [0], "gravity_comp exits cleanly on SIGTERM"  # sim time must stop now
        probe.spin_for(1.0)
        last = stamp(states[-1])
        probe.spin_for(1.0)
        assert stamp(states[-1]) == last, "lockstep: sim time advanced without commands"
        assert procs[0].poll() is None, "sim_bridge must keep running while waiting"
        assert stop(procs[:1]) == [0], "sim_bridge exits cleanly on SIGTERM while waiting"
    finally:
        stop(procs)


@pytest.mark.alone
def test_realtime_mode_runs_on_the_wall_clock_and_damps_without_commands(probe, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from thor_msgs.msg import JointCommand

    from thor_wbc.robot import JOINT_NAMES
    from thor_wbc.ros.qos import qos

    clocks = probe.collect("/clock", Clock)
    diags = probe.collect("/drives/diagnostics", DiagnosticArray, "status")
    procs = []
    try:
        procs.append(start_node("sim_bridge.node", "sim_bridge", "sim_bridge.yaml", tmp_path / "sim.log",
                                "mode:=realtime", "fixed_base:=true"))
        assert probe.spin_until(lambda: len(clocks) > 0, 30), (tmp_path / "sim.log").read_text()
        probe.spin_for(1.0)
        held = clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9
        assert held == 0.0, "the real-time clock must wait for the first command"
        pub = probe.node.create_publisher(JointCommand, "/joint_command", qos("stream"))
        assert probe.spin_until(lambda: pub.get_subscription_count() > 0, 10)
        n = len(JOINT_NAMES)
        damp = JointCommand(mode=JointCommand.MODE_DAMPING, joint_names=list(JOINT_NAMES), effort=[0.0] * n,
                            velocity=[0.0] * n, position=[0.0] * n, stiffness=[0.0] * n, damping=[0.0] * n)
        pub.publish(damp)
        assert probe.spin_until(lambda: clocks[-1].clock.sec + clocks[-1].clock.nanosec > 0, 10)
        for _ in range(2):     # answers to the sample already answered (a second controller): ignored, counted
            pub.publish(damp)
            probe.spin_for(0.05)
        t0 = clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9
        probe.spin_for(3.0)
        t1 = clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9
        assert 1.5 < t1 - t0 < 3.6, f"real time: {t1 - t0:.2f} s of sim time in 3 s wall"
        st = diags[-1].status[0]
        assert st.level == bytes([1]) and "timeout" in st.message, st.message
        assert {kv.key: kv.value for kv in st.values}["stale_commands"] == "2", st.values
        assert stop(procs) == [0]
    finally:
        stop(procs)


def _spin_until(executor, cond, spins: int = 200) -> bool:
    for _ in range(spins):
        if cond():
            return True
        executor.spin_once(timeout_sec=0.01)
    return cond()


def test_lean_executor_dispatches_subscriptions_timers_services_and_queued_takes():
    """:class:`LeanExecutor` (a faster rclpy executor for the nodes), :func:`take_queued` and polled
    subscriptions (:func:`set_polled`), in process."""
    import rclpy
    from std_msgs.msg import Int32
    from std_srvs.srv import Trigger

    from thor_wbc.ros.executor import ExecutorError, LeanExecutor
    from thor_wbc.ros.queues import set_polled, take_queued
    from thor_wbc.ros.qos import qos

    context = rclpy.Context()
    rclpy.init(context=context, args=["--ros-args", "-r", f"__ns:=/lean{os.getpid()}"])
    try:
        node = rclpy.create_node("lean", context=context, start_parameter_services=False)
        got, ticks = [], []
        sub = None

        def on_msg(msg) -> None:
            got.append([msg.data, *(m.data for m in take_queued(sub))])

        sub = node.create_subscription(Int32, "numbers", on_msg, qos("stream"))
        pub = node.create_publisher(Int32, "numbers", qos("stream"))
        node.create_timer(0.01, lambda: ticks.append(1))
        node.create_service(Trigger, "ping", lambda req, res: setattr(res, "message", "pong") or res)
        executor = LeanExecutor(context=context)
        executor.add_node(node)
        for k in range(5):
            pub.publish(Int32(data=k))
        for _ in range(50):
            executor.spin_once(timeout_sec=0.02)
            if got and ticks:
                break
        assert [x for batch in got for x in batch] == list(range(5)), got
        assert len(got) < 5, "queued messages are taken in the first callback"
        assert ticks, "timer callbacks run"

        other = rclpy.create_node("lean_client", context=context)
        client = other.create_client(Trigger, "ping")
        assert client.wait_for_service(timeout_sec=5.0)
        future = client.call_async(Trigger.Request())
        from rclpy.executors import SingleThreadedExecutor
        client_exec = SingleThreadedExecutor(context=context)
        client_exec.add_node(other)
        for _ in range(100):
            executor.spin_once(timeout_sec=0.01)
            client_exec.spin_once(timeout_sec=0.01)
            if future.done():
                break
        assert future.done() and future.result().message == "pong"

        polled = []
        quiet = node.create_subscription(Int32, "quiet", lambda m: polled.append(m.data), qos("stream"))
        set_polled(quiet, True)                   # taken by the node itself: no wake, no callback
        quiet_pub = node.create_publisher(Int32, "quiet", qos("stream"))
        assert _spin_until(executor, lambda: quiet_pub.get_subscription_count() == 1)
        quiet_pub.publish(Int32(data=7))
        pub.publish(Int32(data=8))
        assert _spin_until(executor, lambda: got[-1] == [8])
        assert polled == [] and [m.data for m in take_queued(quiet)] == [7]
        set_polled(quiet, False)
        quiet_pub.publish(Int32(data=9))
        assert _spin_until(executor, lambda: polled == [9])

        node.create_client(Trigger, "elsewhere")
        with pytest.raises(ExecutorError, match="clients"):
            executor.spin_once(timeout_sec=0.0)
        executor.shutdown()
        client_exec.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_lean_executor_follows_entities_created_and_destroyed_in_callbacks():
    """A timer that destroys itself and creates a subscription from its callback (as sim_bridge's
    start-up republish timer does): the executor neither fails on the destroyed handle nor misses
    the new subscription."""
    import rclpy
    from std_msgs.msg import Int32

    from thor_wbc.ros.executor import LeanExecutor
    from thor_wbc.ros.qos import qos

    context = rclpy.Context()
    rclpy.init(context=context, args=["--ros-args", "-r", f"__ns:=/lean_change{os.getpid()}"])
    try:
        node = rclpy.create_node("lean_change", context=context, start_parameter_services=False)
        got, fired = [], []
        pub = node.create_publisher(Int32, "numbers", qos("stream"))

        def once() -> None:
            fired.append(1)
            node.destroy_timer(timer)
            node.create_subscription(Int32, "numbers", lambda m: got.append(m.data), qos("stream"))

        timer = node.create_timer(0.01, once)
        executor = LeanExecutor(context=context)
        executor.add_node(node)
        for k in range(200):
            executor.spin_once(timeout_sec=0.02)
            if fired:
                pub.publish(Int32(data=k))
            if len(got) >= 3:
                break
        assert fired == [1], "the destroyed timer is not called again"
        assert len(got) >= 3, "the subscription created in the callback is dispatched"
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_gravity_comp_answers_a_republished_sample_again(probe, tmp_path):
    """Lockstep start-up: a command sent before sim_bridge's subscription matched is lost, so a
    republished sample (same stamp) must be answered again, or the stack waits forever."""
    from sensor_msgs.msg import Imu, JointState
    from thor_msgs.msg import JointCommand

    from thor_wbc.robot import JOINT_NAMES
    from thor_wbc.ros.qos import qos

    commands = probe.collect("/joint_command", JointCommand)
    pub_js = probe.node.create_publisher(JointState, "/joint_states", qos("stream"))
    pub_imu = probe.node.create_publisher(Imu, "/imu", qos("stream"))
    procs = [start_node("thor_wbc.nodes.gravity_comp", "gravity_comp", "gravity_comp.yaml", tmp_path / "gc.log",
                        "use_sim_time:=false")]
    try:
        assert probe.spin_until(lambda: pub_js.get_subscription_count() > 0 and pub_imu.get_subscription_count() > 0
                                and probe.node.count_publishers("/joint_command") > 0, 30), \
            (tmp_path / "gc.log").read_text()
        js = JointState(name=list(JOINT_NAMES), position=[0.0] * len(JOINT_NAMES))
        imu = Imu()
        imu.orientation.w = 1.0
        for k, t_ns in enumerate((0, 0, 0, 2_000_000)):   # t = 0 three times (republished), then t = 2 ms
            for m in (js, imu):
                m.header.stamp.sec, m.header.stamp.nanosec = 0, t_ns
            pub_js.publish(js)
            pub_imu.publish(imu)
            assert probe.spin_until(lambda: len(commands) == k + 1, 10), (k, (tmp_path / "gc.log").read_text())
        got = [c.sensor_stamp.nanosec for c in commands]
        assert got == [0, 0, 0, 2_000_000], got
        assert commands[1].effort == commands[0].effort, "the same command again, not a new one"
    finally:
        stop(procs)


def test_lockstep_gated_runs_only_up_to_run_until(probe, tmp_path):
    """The gate holds the sim at /sim/run_until; a time that moves back is said and holds it (it
    never runs backwards); a later one lets it on."""
    from rosgraph_msgs.msg import Clock

    from thor_wbc.ros.convert import ns_to_stamp
    from thor_wbc.ros.qos import qos

    clocks = probe.collect("/clock", Clock)
    gate = probe.node.create_publisher(Clock, "/sim/run_until", qos("latched"))

    def run_until(t: float) -> None:
        gate.publish(Clock(clock=ns_to_stamp(int(round(t * 1e9)))))

    def now() -> float:
        return clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9 if clocks else -1.0

    procs = []
    try:
        procs.append(start_node("sim_bridge.node", "sim_bridge", "sim_bridge.yaml", tmp_path / "sim.log",
                                "fixed_base:=true", "lockstep.gated:=true"))
        procs.append(start_node("thor_wbc.nodes.gravity_comp", "gravity_comp", "gravity_comp.yaml",
                                tmp_path / "gc.log", "use_sim_time:=true"))
        run_until(0.2)
        assert probe.spin_until(lambda: now() >= 0.2, 60), (tmp_path / "sim.log").read_text()
        probe.spin_for(1.0)
        assert now() == pytest.approx(0.2, abs=1e-9), f"the gated sim ran on to {now()} s"
        run_until(0.1)
        probe.spin_for(1.0)
        assert now() == pytest.approx(0.2, abs=1e-9), "a run_until in the past moved the sim"
        assert probe.spin_until(lambda: "moved back" in (tmp_path / "sim.log").read_text(), 10)
        run_until(0.4)
        assert probe.spin_until(lambda: now() >= 0.4, 60), "the sim did not go on to the new run_until"
    finally:
        stop(procs)
