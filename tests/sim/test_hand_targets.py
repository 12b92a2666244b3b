"""Upper-body Cartesian teleoperation (Sec. 6.4) in the closed loop: the right hand, carrying an
unmodelled 2 kg load, tracks a sweep of five palm targets 10-20 cm apart while the robot stands on
the 5° μ = 0.4 deck (SEA drives over CAN)."""
from __future__ import annotations

import copy

import numpy as np
import pinocchio as pin
import pytest

from sim_bridge.closed_loop import ClosedLoop
from sim_bridge.core import default_params
from thor_wbc.trajectories import heading_rotation

SWEEP = ((0.25, 0.0, 0.15), (0.25, 0.15, 0.15), (0.25, 0.15, 0.30), (0.25, 0.0, 0.30), (0.35, 0.05, 0.20))
"""Palm targets relative to the palm's start position, pelvis heading frame [m] (10-20 cm apart)."""


def _pose(position, quat_xyzw) -> pin.SE3:
    return pin.SE3(pin.Quaternion(np.asarray(quat_xyzw, dtype=float)).toRotationMatrix(), np.asarray(position, dtype=float))


@pytest.mark.slow
def test_the_hand_tracks_five_targets_within_2cm_on_the_deck_with_a_2kg_load():
    p = default_params()
    terrain, load = copy.deepcopy(p["terrain"]), copy.deepcopy(p["hand_load"])
    terrain.update(name="incline", parameter=5.0, direction=45.0, friction=0.4)
    load["right"] = 2.0
    loop = ClosedLoop("sea", sim_overrides={"terrain": terrain, "hand_load": load})
    try:
        loop.run(1.5)
        m, d = loop.sim.physics.model, loop.sim.physics.data
        hand, est = m.site("r_hand").id, loop.estimator.estimate

        def truth_of_est() -> pin.SE3:      # the estimator's world is the stack's; the truth's differs by its start
            return _pose(d.qpos[:3], np.r_[d.qpos[4:7], d.qpos[3]]) * _pose(est.pelvis_position, est.pelvis_quat).inverse()

        def heading() -> np.ndarray:
            return heading_rotation(pin.Quaternion(np.asarray(est.pelvis_quat)).toRotationMatrix())

        palm0 = heading().T @ (truth_of_est().inverse() * d.site_xpos[hand] - est.pelvis_position)
        errors = []
        for offset in SWEEP:
            result = loop.behavior.request_hand("right", "pelvis", palm0 + np.array(offset), np.zeros(4))
            assert result.accepted, result.reason
            loop.run(2.5)
            assert not loop.stats.fell
            target = truth_of_est() * (est.pelvis_position + heading() @ (palm0 + np.array(offset)))
            errors.append(float(np.linalg.norm(d.site_xpos[hand] - target)))
        print(f"\n[hands] palm errors after each move (true, cm): {[round(100 * e, 2) for e in errors]}")
        assert max(errors) < 0.02, errors
        assert loop.stats.qp_fallback_ticks == 0
        r = loop.behavior.request("release_hands")
        assert r.accepted and not loop.behavior.refs.hands
    finally:
        loop.close()
