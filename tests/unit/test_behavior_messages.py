"""TaskReferences survive the trip through thor_msgs/TaskReferences (behaviour → controller)."""
from __future__ import annotations

import numpy as np
import pytest

from thor_wbc.references import DCM_FREE, DCM_HOLD, UPPER_BODY_JOINTS, TaskReferences
from thor_wbc.robot import CONTACT_SITES
from thor_wbc.trajectories import MinJerkOrientation, MinJerkTrajectory


def _refs(swing: bool, dcm_mode: str = DCM_HOLD) -> TaskReferences:
    q = np.array([0.0, 0.0, np.sin(0.1), np.cos(0.1)])
    extra = {}
    if swing:
        extra = dict(swing_side="right",
                     swing_position=MinJerkTrajectory(np.array([1.0, 2.0]), np.array([[0, -.1, 0], [0, -.1, .05]])),
                     swing_orientation=MinJerkOrientation(np.array([1.0]), q[None, :]))
    contacts = CONTACT_SITES["left"] + (() if swing else CONTACT_SITES["right"])
    return TaskReferences(revision=7, contacts=contacts, dcm_mode=dcm_mode,
                          dcm=MinJerkTrajectory.move([0, 0, .9], [0, .1, .9], 1.0, 1.5),
                          pelvis_orientation=MinJerkOrientation(np.array([0.0, 2.0]), np.stack([[0, 0, 0, 1], q])),
                          upper_body=MinJerkTrajectory.hold(np.linspace(-.2, .2, len(UPPER_BODY_JOINTS)), 0.5),
                          **extra)


@pytest.mark.parametrize("swing, dcm_mode", [(False, DCM_HOLD), (True, DCM_HOLD), (True, DCM_FREE)])
def test_references_roundtrip_through_the_message(swing, dcm_mode):
    from thor_wbc.ros.messages import references_from_msg, references_to_msg

    refs = _refs(swing, dcm_mode)
    back = references_from_msg(references_to_msg(refs))
    assert back.revision == 7 and back.contacts == refs.contacts and back.swing_side == refs.swing_side
    assert back.dcm_mode == dcm_mode
    for t in (0.0, 1.3, 1.9, 5.0):
        for a, b in ((refs.dcm, back.dcm), (refs.upper_body, back.upper_body)):
            np.testing.assert_allclose(a.sample(t)[0], b.sample(t)[0], atol=1e-12)
        if swing:
            np.testing.assert_allclose(refs.swing_position.sample(t)[0], back.swing_position.sample(t)[0])
            np.testing.assert_allclose(refs.swing_orientation.sample(t)[0], back.swing_orientation.sample(t)[0])
        np.testing.assert_allclose(refs.pelvis_orientation.sample(t)[0], back.pelvis_orientation.sample(t)[0])


def test_malformed_reference_message_is_rejected():
    from thor_wbc.ros.messages import MessageError, references_from_msg, references_to_msg

    msg = references_to_msg(_refs(False))
    msg.joint_positions = msg.joint_positions[:-1]
    with pytest.raises(MessageError, match="joint_positions"):
        references_from_msg(msg)
    msg = references_to_msg(_refs(False))
    msg.dcm_mode = "walk"
    with pytest.raises((MessageError, ValueError), match="dcm_mode"):
        references_from_msg(msg)


def test_estimate_from_msg_reorders_joints_and_flags_bad_values():
    from geometry_msgs.msg import Point
    from thor_msgs.msg import RobotState

    from thor_wbc.estimation.contacts import CONTACT_NAMES
    from thor_wbc.robot import JOINT_NAMES
    from thor_wbc.ros.convert import FloatArray
    from thor_wbc.ros.messages import EstimateFromMsg, MessageError

    n = len(JOINT_NAMES)
    order = list(range(n))[::-1]
    m = RobotState(joint_names=[JOINT_NAMES[i] for i in order])
    q = FloatArray(n)
    m.position = q.set([0.01 * i for i in order])         # array('d') buffers, as the estimator publishes
    m.velocity = FloatArray(n).set(np.zeros(n))
    m.pelvis_pose.orientation.w = 1.0
    m.contacts.names = list(CONTACT_NAMES)
    m.contacts.active = [True] * len(CONTACT_NAMES)
    m.contacts.positions = [Point(x=float(i)) for i in range(len(CONTACT_NAMES))]
    read = EstimateFromMsg()
    e = read(m)
    assert e.valid
    np.testing.assert_allclose(e.joint_position, 0.01 * np.arange(n))
    np.testing.assert_allclose(e.contact_positions[:, 0], np.arange(len(CONTACT_NAMES)))
    m.omega, m.dcm.x = float("nan"), float("nan")          # the estimator's robot down
    assert not read(m).valid and "robot down" in read(m).reason
    m.omega, m.dcm.x = 3.3, 0.0
    assert read(m).valid
    m.position = q.set([np.nan] * n)
    assert not read(m).valid and "non-finite" in read(m).reason
    m.contacts.names = list(CONTACT_NAMES)[::-1]
    with pytest.raises(MessageError, match="contacts"):
        read(m)


def test_set_vectors_reuses_the_messages():
    from geometry_msgs.msg import Vector3

    from thor_wbc.ros.convert import set_vectors

    first = set_vectors([], np.arange(6.0).reshape(2, 3))
    again = set_vectors(first, np.ones((2, 3)))
    assert again is first and all(isinstance(v, Vector3) for v in again) and again[1].z == 1.0
    assert len(set_vectors(first, np.zeros((3, 3)))) == 3
