"""Operator hand targets through the node processes: ``/operator/hand_target/<side>`` reaches the
behaviour, an accepted target is in ``/behavior/references`` and tracked without QP fallbacks,
a bad one is refused with the reason in ``/behavior/status``, and ``release_hands`` drops it."""
from __future__ import annotations

import pytest

pytestmark = pytest.mark.ros
NODES = "--nodes=sim_bridge,state_estimator,behavior,wbc_controller"


def test_hand_targets_over_the_topics_are_taken_refused_and_released(stack, probe):
    from geometry_msgs.msg import PoseStamped
    from thor_msgs.msg import BehaviorStatus, ControllerDiagnostics, TaskReferences
    from thor_msgs.srv import SetBehavior

    from thor_wbc.ros.qos import qos

    stack(NODES)
    status = probe.collect("/behavior/status", BehaviorStatus, depth=2000)
    refs = probe.collect("/behavior/references", TaskReferences, "latched")
    diag = probe.collect("/wbc/diagnostics", ControllerDiagnostics, depth=2000)
    assert probe.spin_until(lambda: status and status[-1].state == "double_support", 90.0), "the robot does not stand"
    pub = probe.node.create_publisher(PoseStamped, "/operator/hand_target/right", qos("status"))
    assert probe.spin_until(lambda: pub.get_subscription_count() > 0, 10.0), "the behaviour does not subscribe"

    def send(x: float, frame: str = "pelvis") -> None:
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, -0.25, 0.1
        pub.publish(msg)                                   # all-zero orientation: keep the palm's

    send(4.0)
    assert probe.spin_until(lambda: "outside the workspace" in status[-1].message, 10.0), status[-1].message
    assert not refs or not refs[-1].hand_sides
    send(0.45)
    assert probe.spin_until(lambda: refs and list(refs[-1].hand_sides) == ["right"], 10.0)
    assert list(refs[-1].hand_frames) == ["pelvis"] and "right" in status[-1].message
    probe.spin_for(4.0)                                    # the move (at most 0.2 m/s) and a hold
    assert diag and all(d.status == 0 for d in diag[-200:]), "QP fallbacks while the hand tracks its target"
    client = probe.node.create_client(SetBehavior, "/behavior/set")
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(SetBehavior.Request(behavior="release_hands"))
    assert probe.spin_until(future.done, 10) and future.result().accepted, future.result()
    assert probe.spin_until(lambda: not refs[-1].hand_sides, 10.0)
    assert status[-1].state == "double_support" and status[-1].ok
