"""Upper-body Cartesian teleoperation (Sec. 6.4): an operator's hand pose target, checked and
rate-limited, becomes a :class:`~thor_wbc.references.HandTarget` of the references.

A target is a palm-site pose in the world frame, or in the pelvis heading frame (origin at the
pelvis, x along its heading, z up): such a target moves with the body, for carrying while walking.
An all-zero orientation keeps the hand's. It is refused when not finite, in an unknown frame,
or outside the ``workspace`` box (pelvis heading frame, relative to the pelvis). The hand moves to
it along a minimum-jerk path from where its reference is (from the measured hand pose for its
first target) whose duration keeps the peak speeds under ``max_speed`` / ``max_angular_speed``.
Targets persist through stand and walk; ``release_hands``, safe mode and a restart drop them (the
arms then follow their joint posture again, Eq. 21).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from thor_wbc.behavior.config import HandConfig
from thor_wbc.behavior.interface import BehaviorInput, ReferenceBoard, RequestResult
from thor_wbc.references import HAND_FRAMES as FRAMES, SIDES, HandTarget
from thor_wbc.robot import HAND_SITES
from thor_wbc.behavior.primitives import MIN_JERK_PEAK_SPEED
from thor_wbc.trajectories import MinJerkOrientation, MinJerkTrajectory, heading_rotation, matrix_to_quat, \
    quat_to_matrix

class HandTeleop:
    """Hand targets on the shared references (see the module docstring).

    Args:
        config: :class:`HandConfig`.
        board: the references (hands are published there).
        dynamics: robot dynamics for the measured hand pose (built from the MJCF when omitted).
    """

    def __init__(self, config: HandConfig, board: ReferenceBoard, dynamics=None) -> None:
        self.config, self.board = config, board
        self._dyn = dynamics

    def _measured(self, inp: BehaviorInput, side: str) -> tuple[np.ndarray, np.ndarray]:
        """Palm-site position and orientation (x, y, z, w) from the estimate (kinematics)."""
        if self._dyn is None:
            from thor_wbc.dynamics.model import RobotDynamics
            self._dyn = RobotDynamics.from_mjcf()
        dyn = self._dyn
        q = np.r_[inp.pelvis_position, inp.pelvis_quat, inp.joint_position]
        data = dyn.model.createData()
        pin.forwardKinematics(dyn.model, data, q)
        fid = dyn.frame_id(HAND_SITES[side])
        pin.updateFramePlacement(dyn.model, data, fid)
        frame = data.oMf[fid]
        return frame.translation.copy(), pin.Quaternion(frame.rotation).coeffs().copy()

    def request(self, side: str, frame: str, position, quat, inp: BehaviorInput) -> RequestResult:
        """A new target for hand ``side`` at ``inp.t`` (nothing changes when it is refused)."""
        what = f"hand target ({side}, {frame!r})"
        if side not in SIDES:
            return RequestResult(False, f"{what}: unknown hand (choose from {', '.join(SIDES)})")
        if frame not in FRAMES:
            return RequestResult(False, f"{what}: frame must be one of {', '.join(FRAMES)}")
        p, q = np.asarray(position, dtype=float), np.asarray(quat, dtype=float)
        if p.shape != (3,) or q.shape != (4,) or not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            return RequestResult(False, f"{what}: position and orientation must be finite")
        keep = not np.any(q)                        # (0, 0, 0, 0): keep the hand's orientation
        if not keep and not 0.5 < np.linalg.norm(q) < 1.5:
            return RequestResult(False, f"{what}: orientation is not a unit quaternion (norm {np.linalg.norm(q):.3g}; "
                                        "all zeros keeps the hand's orientation)")
        if inp.pelvis_position is None or not inp.valid:
            return RequestResult(False, f"{what}: no valid state estimate")
        H = heading_rotation(quat_to_matrix(inp.pelvis_quat))   # the pelvis heading frame
        origin = inp.pelvis_position

        def to_frame(p_w, R_w):                            # world → the target's frame
            return (H.T @ (p_w - origin), H.T @ R_w) if frame == "pelvis" else (p_w, R_w)

        def from_frame(p_f, R_f, f):                       # frame f → world
            return (origin + H @ p_f, H @ R_f) if f == "pelvis" else (p_f, R_f)

        rel = p if frame == "pelvis" else H.T @ (p - origin)
        box = np.array(self.config.workspace).reshape(3, 2)
        if np.any(rel < box[:, 0]) or np.any(rel > box[:, 1]):
            return RequestResult(False, f"{what}: ({rel[0]:.3f}, {rel[1]:.3f}, {rel[2]:.3f}) m from the pelvis is "
                                        f"outside the workspace {self.config.workspace}")
        t = inp.t
        old = self.board.refs.hand(side)
        if old is not None:                               # from where its reference is now
            p0, _, _ = old.position.sample(t)
            R0, _, _ = old.orientation.sample(t)
            p0, R0 = to_frame(*from_frame(p0, R0, old.frame))
        else:
            p_m, q_m = self._measured(inp, side)
            p0, R0 = to_frame(p_m, quat_to_matrix(q_m))
        R = R0 if keep else quat_to_matrix(q / np.linalg.norm(q))
        angle = float(np.linalg.norm(pin.log3(R @ R0.T)))
        cfg = self.config
        duration = max(cfg.min_duration, MIN_JERK_PEAK_SPEED * float(np.linalg.norm(p - p0)) / cfg.max_speed,
                       MIN_JERK_PEAK_SPEED * angle / cfg.max_angular_speed)
        target = HandTarget(side, MinJerkTrajectory.move(p0, p, t, duration),
                            MinJerkOrientation.move(matrix_to_quat(R0), matrix_to_quat(R), t, duration), frame)
        hands = tuple(h for h in self.board.refs.hands if h.side != side) + (target,)
        self.board.publish(hands=tuple(sorted(hands, key=lambda h: SIDES.index(h.side))))
        return RequestResult(True, f"{what}: to ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) in {duration:.2f} s")

    def release(self) -> RequestResult:
        """Both hands back to their joint posture."""
        if not self.board.refs.hands:
            return RequestResult(True, "no hand target to release")
        self.board.publish(hands=())
        return RequestResult(True, "hands released: the arms follow their joint posture")
