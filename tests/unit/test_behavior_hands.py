"""Operator hand targets (Sec. 6.4): checks, rate limit, frames, persistence and the message trip."""
from __future__ import annotations

import numpy as np
import pytest

from thor_wbc.behavior import BehaviorConfig, BehaviorInput, Supervisor
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.estimation import CONTACT_NAMES

DT = 0.002


@pytest.fixture(scope="module")
def dyn() -> RobotDynamics:
    return RobotDynamics.from_mjcf()


def _standing(dyn) -> tuple[Supervisor, BehaviorInput]:
    q = dyn.q_nominal.copy()
    dyn.update(q, np.zeros(dyn.nv))
    corners = np.array([dyn.position(c) for c in CONTACT_NAMES])
    inp = BehaviorInput(1.0, True, np.r_[corners[:, :2].mean(axis=0), 0.9], 0.0, np.array([290.0, 290.0]), corners,
                        q[3:7].copy(), q[7:].copy(), pelvis_position=q[:3].copy())
    beh = Supervisor(BehaviorConfig.from_params(), dynamics=dyn)
    beh.start(inp)
    return beh, inp


@pytest.mark.parametrize("side, frame, position, quat, why", [
    ("middle", "pelvis", (0.4, -0.2, 0.0), (0, 0, 0, 0), "unknown hand"),
    ("right", "camera", (0.4, -0.2, 0.0), (0, 0, 0, 0), "frame must be"),
    ("right", "pelvis", (np.nan, -0.2, 0.0), (0, 0, 0, 0), "finite"),
    ("right", "pelvis", (0.4, -0.2, 0.0), (0, 0, 0, 3), "unit quaternion"),
    ("right", "pelvis", (1.5, -0.2, 0.0), (0, 0, 0, 0), "outside the workspace"),
    ("right", "world", (0.4, -0.2, -0.5), (0, 0, 0, 0), "outside the workspace"),
])
def test_bad_hand_targets_are_refused_with_the_reason_and_change_nothing(dyn, side, frame, position, quat, why):
    beh, _ = _standing(dyn)
    before = beh.refs
    r = beh.request_hand(side, frame, position, quat)
    assert not r.accepted and why in r.reason
    assert beh.refs is before and why in beh.status.message


def test_a_target_is_reached_rate_limited_and_kept_until_released(dyn):
    beh, inp = _standing(dyn)
    cfg = beh.config.hands
    r = beh.request_hand("right", "pelvis", (0.45, -0.25, 0.1), (0, 0, 0, 0))
    assert r.accepted, r.reason
    (hand,) = beh.refs.hands
    assert hand.side == "right" and hand.frame == "pelvis"
    p0, p1 = hand.position.points[0], hand.position.points[-1]
    np.testing.assert_allclose(p1, (0.45, -0.25, 0.1))
    duration = hand.position.end_time - hand.position.start_time
    assert duration >= max(cfg.min_duration, 1.875 * np.linalg.norm(p1 - p0) / cfg.max_speed) - 1e-9
    speeds = [np.linalg.norm(hand.position.sample(t)[1]) for t in np.linspace(1.0, 1.0 + duration, 200)]
    assert max(speeds) <= cfg.max_speed + 1e-9
    np.testing.assert_allclose(hand.orientation.quats[0], hand.orientation.quats[-1], atol=1e-12, err_msg="kept orientation")
    r2 = beh.request_hand("right", "pelvis", (0.45, -0.10, 0.1), (0, 0, 0, 0))
    assert r2.accepted and len(beh.refs.hands) == 1
    np.testing.assert_allclose(beh.refs.hands[0].position.points[0], p0, atol=1e-12, err_msg="from where the reference is")
    assert beh.request("release_hands").accepted and beh.refs.hands == ()
    beh.request("safe")
    assert not beh.request_hand("right", "pelvis", (0.45, -0.25, 0.1), (0, 0, 0, 0)).accepted


def test_hand_targets_survive_the_message_trip(dyn):
    from thor_wbc.ros.messages import MessageError, references_from_msg, references_to_msg

    beh, _ = _standing(dyn)
    assert beh.request_hand("left", "world", (0.4, 0.25, 1.0), (0.0, 0.0, 0.0, 1.0)).accepted
    assert beh.request_hand("right", "pelvis", (0.45, -0.25, 0.1), (0, 0, 0, 0)).accepted
    refs = beh.refs
    back = references_from_msg(references_to_msg(refs))
    assert [(h.side, h.frame) for h in back.hands] == [("left", "world"), ("right", "pelvis")]
    for a, b in zip(refs.hands, back.hands):
        for t in (0.5, 1.7, 9.0):
            np.testing.assert_allclose(a.position.sample(t)[0], b.position.sample(t)[0], atol=1e-12)
            np.testing.assert_allclose(a.orientation.sample(t)[0], b.orientation.sample(t)[0], atol=1e-12)
    msg = references_to_msg(refs)
    msg.hand_waypoints = [1]
    with pytest.raises(MessageError, match="hand_"):
        references_from_msg(msg)
