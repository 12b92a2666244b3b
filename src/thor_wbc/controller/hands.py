"""Hands tracked in Cartesian space: Eq. (22) at the palm sites (Sec. 6.4, aiming a fire hose).

A hand with a :class:`~thor_wbc.references.HandTarget` in the references gets its ``hand[<frame>]``
task of the QP with the large ``qp.weights.hand_*`` weights and a PID on position and orientation
(integral action against an unmodelled hand load); a hand without one has weight 0 and its arm
follows the upper-body joint references (Eq. 21) like the rest. A target in the ``pelvis`` frame
is carried into the world at every tick with the estimated pelvis position, velocity and heading.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from thor_wbc.controller.laws import OrientationPID, PositionPID
from thor_wbc.references import SIDES, TaskReferences
from thor_wbc.trajectories import heading_rotation, quat_to_matrix


class HandTracker:
    """The two hand tasks of the QP and their PIDs.

    Args:
        dyn: robot dynamics (frames).
        qp: the whole-body QP holding the ``hand[<frame>]`` tasks.
        config: :class:`~thor_wbc.controller.config.ControllerConfig` (frames and gains).
        weights: (6,) linear then angular task weights while a hand has a target.
    """

    def __init__(self, dyn, qp, config, weights: np.ndarray) -> None:
        self.dyn = dyn
        self.weights = np.asarray(weights, dtype=float)
        self.tasks = {side: qp.task(f"hand[{config.hand_frames[side]}]") for side in SIDES}
        self.fid = {side: dyn.frame_id(config.hand_frames[side]) for side in SIDES}
        self.lin = {side: PositionPID(config.hand_linear, config.dt) for side in SIDES}
        self.ang = {side: OrientationPID(config.hand_angular, config.dt) for side in SIDES}
        self.active: set[str] = set()
        self._target = np.zeros(6)
        for task in self.tasks.values():
            task.weights = 0.0

    def set_references(self, refs: TaskReferences, fresh: bool) -> None:
        """Weights on for the hands with a target; a hand that gains one (or a fresh start) resets its PID."""
        sides = {h.side for h in refs.hands}
        for side in SIDES:
            on = side in sides
            if on and (fresh or side not in self.active):
                self.lin[side].reset()
                self.ang[side].reset()
            if on != (side in self.active) or fresh:
                self.tasks[side].weights = self.weights if on else 0.0
        self.active = sides

    def update(self, est, refs: TaskReferences, t: float, data) -> None:
        """Task targets of the hands with a target at time ``t``; ``data`` (pinocchio) holds the
        forward kinematics of ``est`` (the controller computes it once per tick for every frame task)."""
        model = self.dyn.model
        for hand in refs.hands:
            fid = self.fid[hand.side]
            pin.updateFramePlacement(model, data, fid)
            frame = data.oMf[fid]
            twist = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            p_r, v_r, a_r = hand.position.sample(t)
            R_r, w_r, dw_r = hand.orientation.sample(t)
            if hand.frame == "pelvis":      # the pelvis heading frame, carried with the body
                H = heading_rotation(quat_to_matrix(est.pelvis_quat))
                p_r, v_r, a_r = est.pelvis_position + H @ p_r, est.pelvis_linear_velocity + H @ v_r, H @ a_r
                R_r, w_r, dw_r = H @ R_r, H @ w_r, H @ dw_r
            self._target[:3] = self.lin[hand.side].update(p_r, v_r, a_r, frame.translation, twist.linear)
            self._target[3:] = self.ang[hand.side].update(R_r, w_r, dw_r, frame.rotation, twist.angular)
            self.tasks[hand.side].set_target(self._target)
