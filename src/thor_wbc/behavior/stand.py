"""The stand behaviour (Sec. 4.1) in double and single support, with weight shifts and capture steps.

States (:class:`StandPhase`, labels as in ``BehaviorStatus.state``)::

    double_support ──stand_left──▶ shifting_to_left ──(DCM settled)──▶ lifting_right
          ▲                                                               │ (lift done)
          │ (DCM back)                                                    ▼
    shifting_to_center ◀──(touchdown: F/T force)── lowering_right ◀──stand_double── single_support_left

(and mirrored for ``stand_right``). Capture steps (:mod:`thor_wbc.behavior.capture`), from any
state::

    (DCM > capture.trigger_margin outside the support polygon, and a step helps) ──▶ capture_step_<swing>
        ──(touchdown: F/T force, after touchdown_fraction of the swing)──▶ shifting_to_center

In double support the swing foot is the one whose step leaves the predicted DCM closest to the
new support; in single support the lifted foot. Its contacts are removed at once, the DCM runs
free about the VRP on the stance sole (``dcm_mode`` ``free``) while the foot is lifted straight
up and then moved in one minimum-jerk piece to where the DCM will be at touchdown, re-planned
when the lift ends from the DCM measured then. Weight shift: the DCM reference moves with a
minimum-jerk profile from the support-polygon centre onto the stance sole; once the DCM has
settled the swing foot's four contacts are removed (8 → 4 QP contacts) and the foot is lifted to
a hover pose; back: the foot is lowered (target slightly below its ground pose) until the sole
F/T normal force exceeds ``touchdown_force`` (the paper's heel-strike detection), then its
contacts are added and the DCM moves back to the centre. The lift, the lowering and the capture
step are :class:`~thor_wbc.behavior.primitives.SwingStep` s.

Requests that arrive during a transition, skip a state (left ↔ right) or would switch support
while |ξ − ξ_r| > ``max_dcm_error`` are rejected with a reason and change nothing. Safe mode, its
recovery and the limit on capture steps in a row belong to the
:class:`~thor_wbc.behavior.supervisor.Supervisor`.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from thor_wbc.behavior.capture import (landing_point, nearest_support_point, predicted_dcm, stance_vrp,
                                       step_target, support_distance)
from thor_wbc.behavior.config import BehaviorConfig
from thor_wbc.behavior.geometry import corners, foot_pose, mean_yaw, sole_half_size, yaw_quat
from thor_wbc.behavior.interface import Behavior, BehaviorInput, Outcome, Phase, ReferenceBoard, RequestResult
from thor_wbc.behavior.primitives import SwingResult, SwingStep, lift_then_move, shift_dcm
from thor_wbc.references import DCM_FREE, DCM_HOLD, UPPER_BODY_JOINTS, TaskReferences
from thor_wbc.dynamics.dcm import GRAVITY
from thor_wbc.robot import CONTACT_NAMES, JOINT_NAMES, OTHER, SIDES
from thor_wbc.trajectories import MinJerkOrientation, MinJerkTrajectory, matrix_to_quat, yaw_rotation

Vector = np.ndarray
STAND_REQUESTS = ("stand_double", "stand_left", "stand_right")
_UPPER = np.array([JOINT_NAMES.index(j) for j in UPPER_BODY_JOINTS])


class StandPhase(Phase):
    """States of the stand behaviour; ``{side}`` is the swing foot, in single support the stance foot."""

    INIT = "init"
    DOUBLE_SUPPORT = "double_support"
    SHIFTING = "shifting_to_{side}"
    LIFTING = "lifting_{side}"
    SINGLE_SUPPORT = "single_support_{side}"
    LOWERING = "lowering_{side}"
    CAPTURE_STEP = "capture_step_{side}"
    SHIFTING_TO_CENTER = "shifting_to_center"


SETTLED = (StandPhase.DOUBLE_SUPPORT, StandPhase.SINGLE_SUPPORT)
"""Standing still: reaching one of these ends a run of capture steps (``capture.max_steps``)."""
SETTLED_STATES = (StandPhase.DOUBLE_SUPPORT.label(""), *(StandPhase.SINGLE_SUPPORT.label(s) for s in SIDES))
"""The labels of :data:`SETTLED` (``BehaviorStatus.state``)."""


class StandBehavior(Behavior):
    """State machine of the stand behaviour (see the module docstring).

    Args:
        config: :class:`BehaviorConfig`.
        board: the shared references (a new board when not given).
        upper_body_posture: (18,) joint targets of :data:`UPPER_BODY_JOINTS` [rad]
            (default: the current joint angles at start).
        budget: the supervisor's capture-step budget (a callable that returns False once
            ``capture.max_steps`` steps in a row have been taken); default: unlimited.
    """

    name = "stand"
    requests = STAND_REQUESTS

    def __init__(self, config: BehaviorConfig, board: ReferenceBoard | None = None,
                 upper_body_posture: Sequence[float] | None = None, budget=None) -> None:
        super().__init__(config, board if board is not None else ReferenceBoard())
        self._posture = None if upper_body_posture is None else np.asarray(upper_body_posture, dtype=float)
        if self._posture is not None and self._posture.shape != (len(UPPER_BODY_JOINTS),):
            raise ValueError(f"upper_body_posture must have {len(UPPER_BODY_JOINTS)} entries")
        self._budget = budget if budget is not None else (lambda: True)
        self.phase, self.side = StandPhase.INIT, ""
        self._stance = ""
        self._ground: dict[str, tuple[Vector, float]] = {}
        self._dcm_above_support: float | None = None
        self._dcm_height = 0.0
        self._last: BehaviorInput | None = None
        self._swing: SwingStep | None = None
        self._capture_replanned = False
        self._replan_targets: list[Vector] = []
        self.capture_steps = 0
        """Capture steps taken since start."""

    # ------------------------------------------------------------------ status
    @property
    def state(self) -> str:
        return self.phase.label(self.side)

    @property
    def settled(self) -> bool:
        return self.phase in SETTLED

    def dcm_error(self) -> float:
        """|ξ − ξ_r| at the last input [m] (inf before the first input)."""
        if self._last is None or self.refs is None:
            return math.inf
        xi_r, _, _ = self.refs.dcm.sample(self._last.t)
        return float(np.linalg.norm(self._last.dcm - xi_r))

    def _enter_phase(self, phase: StandPhase, side: str, message: str) -> None:
        self.phase, self.side = phase, side
        self._enter(message)

    # ------------------------------------------------------------------ helpers
    def _dcm_target(self, stance: str) -> Vector:
        """DCM target: support-polygon centre (stance "") or the stance sole (+ offset)."""
        if stance:
            centre, yaw = self._ground[stance]
            inward = -1.0 if stance == "left" else 1.0
            target = centre + yaw_rotation(yaw) @ np.array([self.config.stance_offset_x,
                                                            inward * self.config.stance_offset_y, 0.0])
        else:
            target = 0.5 * (self._ground["left"][0] + self._ground["right"][0])
        return np.array([target[0], target[1], self._dcm_height])

    def _move_dcm(self, stance: str, start: Vector | None = None) -> None:
        if start is None:
            start, _, _ = self.refs.dcm.sample(self.t)
        shift_dcm(self.board, start, self._dcm_target(stance), self.t, self.config.weight_shift_duration)

    def _foot_quat(self, side: str) -> Vector:
        return yaw_quat(self._ground[side][1])

    # ------------------------------------------------------------------ start
    def start(self, inp: BehaviorInput) -> None:
        """Stand in double support from ``inp``: the first references, or taking over the current
        ones (after a walk, or when leaving safe mode: then afresh from the estimate)."""
        if not inp.valid:
            raise ValueError("the stand behaviour must start from a valid estimate")
        self.t, self._last = inp.t, inp
        for side in SIDES:
            self._ground[side] = foot_pose(inp.contact_positions, side)
        cfg = self.config
        if self._dcm_above_support is None:
            self._dcm_above_support = cfg.com_height if cfg.com_height > 0.0 else float(inp.dcm[2]) - inp.support_height
        self._dcm_height = inp.support_height + self._dcm_above_support
        yaw = mean_yaw(self._ground["left"][1], self._ground["right"][1])
        old = self.refs
        if old is None or old.safe:
            posture = self._posture if self._posture is not None else inp.joint_position[_UPPER].copy()
            start = np.array([inp.dcm[0], inp.dcm[1], self._dcm_height])
            self.board.set(TaskReferences(
                revision=1, contacts=CONTACT_NAMES, dcm_mode=DCM_HOLD,
                dcm=MinJerkTrajectory.move(start, self._dcm_target(""), inp.t, cfg.weight_shift_duration),
                pelvis_orientation=MinJerkOrientation.move(inp.pelvis_quat, yaw_quat(yaw), inp.t,
                                                           cfg.weight_shift_duration),
                upper_body=MinJerkTrajectory.hold(posture, inp.t)))
            message = "started in double support" if old is None else "standing in double support again"
        else:                                  # take over (a walk ended): hold the DCM where it is going
            start = np.array([inp.dcm[0], inp.dcm[1], self._dcm_height])
            R, _, _ = old.pelvis_orientation.sample(inp.t)
            self.board.publish(contacts=CONTACT_NAMES, dcm_mode=DCM_HOLD, plan_id=0, swing_side="",
                               swing_position=None, swing_orientation=None,
                               dcm=MinJerkTrajectory.move(start, self._dcm_target(""), inp.t,
                                                          cfg.weight_shift_duration),
                               pelvis_orientation=MinJerkOrientation.move(matrix_to_quat(R), yaw_quat(yaw), inp.t,
                                                                          cfg.weight_shift_duration))
            message = "standing in double support"
        self._stance, self._swing = "", None
        self._enter_phase(StandPhase.DOUBLE_SUPPORT, "", message)

    # ------------------------------------------------------------------ requests
    def request(self, name: str) -> RequestResult:
        """``stand_double`` / ``stand_left`` / ``stand_right`` (nothing changes when rejected)."""
        stance = name.removeprefix("stand_")
        if self.phase is StandPhase.DOUBLE_SUPPORT:
            if stance == "double":
                return RequestResult(True, "already in double support")
            err = self.dcm_error()
            if err > self.config.max_dcm_error:
                return self._reject(name, f"DCM error {err:.3f} m > max_dcm_error {self.config.max_dcm_error} m: "
                                          "not switching support now")
            self._stance = stance
            self._move_dcm(stance)
            self._enter_phase(StandPhase.SHIFTING, stance, f"{name}: shifting the DCM onto the {stance} foot")
            return RequestResult(True, f"shifting the weight onto the {stance} foot, then lifting the "
                                       f"{OTHER[stance]} foot")
        if self.phase is StandPhase.SINGLE_SUPPORT:
            if stance == self._stance:
                return RequestResult(True, f"already standing on the {stance} foot")
            if stance != "double":
                return self._reject(name, f"standing on the {self._stance} foot: request stand_double first")
            err = self.dcm_error()
            if err > self.config.max_dcm_error:
                return self._reject(name, f"DCM error {err:.3f} m > max_dcm_error {self.config.max_dcm_error} m: "
                                          "not lowering the foot now")
            self._start_lowering()
            return RequestResult(True, f"lowering the {OTHER[self._stance]} foot, then shifting back")
        return self._reject(name, f"transition '{self.state}' in progress")

    def _reject(self, name: str, why: str) -> RequestResult:
        self.message = f"rejected {name!r}: {why}"
        return RequestResult(False, why)

    # ------------------------------------------------------------------ transitions
    def _lift(self, inp: BehaviorInput) -> None:
        cfg, swing = self.config, OTHER[self._stance]
        self._ground[swing] = foot_pose(inp.contact_positions, swing)
        ground, _ = self._ground[swing]
        hover = ground + np.array([0.0, 0.0, cfg.hover_height])
        self._swing = SwingStep(self.board, cfg, swing, MinJerkTrajectory.move(ground, hover, self.t, cfg.lift_duration),
                                MinJerkOrientation.hold(self._foot_quat(swing), self.t), 1.0, touchdown=False)
        self._swing.begin()
        self._enter_phase(StandPhase.LIFTING, swing, f"contacts of the {swing} foot removed, lifting it")

    def _start_lowering(self) -> None:
        cfg, swing = self.config, OTHER[self._stance]
        start, _, _ = self.refs.swing_position.sample(self.t)
        ground, _ = self._ground[swing]
        position = MinJerkTrajectory.move(start, ground - np.array([0.0, 0.0, cfg.touchdown_depth]), self.t,
                                          cfg.lower_duration)
        self._swing = SwingStep(self.board, cfg, swing, position, self.refs.swing_orientation,
                                cfg.touchdown_min_fraction)
        self.board.publish(swing_position=position)
        self._enter_phase(StandPhase.LOWERING, swing, f"lowering the {swing} foot until touchdown")

    def _touchdown(self, inp: BehaviorInput) -> None:
        swing = self._swing.side
        self._ground[swing] = foot_pose(inp.contact_positions, swing)
        start = None
        if self.refs.dcm_mode == DCM_FREE:              # from the free DCM, at the step's lowered height
            start = np.array([inp.dcm[0], inp.dcm[1], self.refs.dcm.final[2]])
        self._swing.land(dcm_mode=DCM_HOLD)
        self._swing = None
        self._stance = ""
        self._move_dcm("", start)
        self._enter_phase(StandPhase.SHIFTING_TO_CENTER, "", "touchdown detected: contacts added, DCM back to the centre")

    # ------------------------------------------------------------------ capture steps
    def _support_points(self, inp: BehaviorInput) -> Vector:
        if self.refs.swing_side:
            return corners(inp.contact_positions, OTHER[self.refs.swing_side])
        return inp.contact_positions

    def _needs_capture(self, inp: BehaviorInput) -> bool:
        cap, single = self.config.capture, bool(self.refs.swing_side)
        if not (cap.in_single_support if single else cap.in_double_support):
            return False
        if self.phase in (StandPhase.INIT, StandPhase.CAPTURE_STEP):
            return False
        margin = cap.trigger_margin_single if single else cap.trigger_margin_double
        return support_distance(self._support_points(inp), inp.dcm) > margin

    def _capture_plan(self, inp: BehaviorInput, swing: str, horizon: float) -> tuple[Vector, Vector, Vector]:
        """VRP reference (at the lowered DCM height), swing-sole touchdown target and the predicted
        DCM at touchdown, ``horizon`` s ahead."""
        cap, stance = self.config.capture, OTHER[swing]
        centre, yaw = foot_pose(inp.contact_positions, stance)
        half_length, half_width = sole_half_size(inp.contact_positions, stance)
        vrp = stance_vrp(inp.dcm, centre, yaw, half_length, half_width, cap)
        height = self._dcm_height - cap.com_drop
        omega = math.sqrt(GRAVITY / (height - inp.support_height))
        capture_point = predicted_dcm(inp.dcm, vrp, omega, horizon)
        target = step_target(landing_point(inp.dcm, capture_point, cap.landing_offset), centre, yaw, swing, cap)
        return np.array([vrp[0], vrp[1], height]), target, capture_point

    def _landed_distance(self, inp: BehaviorInput, swing: str, target: Vector, capture_point: Vector) -> float:
        """:func:`support_distance` of the predicted DCM from the stance sole plus the swing sole at ``target``."""
        stance = corners(inp.contact_positions, OTHER[swing])
        centre, _ = foot_pose(inp.contact_positions, OTHER[swing])
        return support_distance(np.vstack([stance, stance - centre + target]), capture_point)

    def _choose_capture(self, inp: BehaviorInput) -> tuple[str, Vector, Vector] | None:
        """(swing side, VRP reference, touchdown target) of the most useful capture step, or None
        when no step would leave the predicted DCM closer to the support than staying (with the VRP
        on the current support's edge): e.g. a step that would have to cross the stance leg."""
        cap = self.config.capture
        support = self._support_points(inp)
        vrp = nearest_support_point(support, inp.dcm, cap.vrp_margin_across)
        omega = math.sqrt(GRAVITY / (self._dcm_height - cap.com_drop - inp.support_height))
        best, best_d = None, support_distance(support, predicted_dcm(inp.dcm, vrp, omega, cap.swing_duration))
        for swing in ((self.refs.swing_side,) if self.refs.swing_side else SIDES):
            vrp_ref, target, capture_point = self._capture_plan(inp, swing, cap.swing_duration)
            d = self._landed_distance(inp, swing, target, capture_point)
            if d < best_d:
                best, best_d = (swing, vrp_ref, target), d
        return best

    def _start_capture(self, inp: BehaviorInput) -> Outcome | None:
        """Start the most useful capture step (RUNNING), FAILED when the budget is spent, None when
        no step helps (nothing changes)."""
        cap = self.config.capture
        choice = self._choose_capture(inp)
        if choice is None:
            return None
        if not self._budget():
            self.message = (f"{cap.max_steps} capture steps in a row did not bring the DCM back into the support: "
                            "falling, drives to safe damping")
            return Outcome.FAILED
        swing, vrp, target = choice
        outside = support_distance(self._support_points(inp), inp.dcm)
        if self.refs.swing_side:
            start, _, _ = self.refs.swing_position.sample(self.t)
            quat = matrix_to_quat(self.refs.swing_orientation.sample(self.t)[0])
        else:
            start, swing_yaw = foot_pose(inp.contact_positions, swing)
            quat = yaw_quat(swing_yaw)
        self._stance = OTHER[swing]
        touchdown = target - np.array([0.0, 0.0, self.config.touchdown_depth])
        position = lift_then_move(start, touchdown, self.t, cap.swing_duration, cap.lift_fraction, cap.step_height)
        self._swing = SwingStep(self.board, self.config, swing, position, MinJerkOrientation.hold(quat, self.t),
                                cap.touchdown_fraction)
        self._swing.begin(dcm_mode=DCM_FREE, dcm=MinJerkTrajectory.hold(vrp, self.t))
        self._capture_replanned = False
        self._replan_targets = []
        self.capture_steps += 1
        self._enter_phase(StandPhase.CAPTURE_STEP, swing, f"capture step {self.capture_steps} with the {swing} foot: "
                                                          f"DCM {outside:.3f} m outside the support")
        return Outcome.RUNNING

    def _replan_capture(self, inp: BehaviorInput) -> None:
        """When the lift ends: the touchdown target again, the mean of the plans made over the last
        ``capture.replan_window`` s from the DCM measured then (one sample can be off by
        centimetres while the stance foot rocks); the VRP from the newest."""
        cap, swing = self.config.capture, self._swing.side
        remaining = (1.0 - cap.lift_fraction) * cap.swing_duration
        vrp, _, _ = self._capture_plan(inp, swing, remaining)
        target = np.mean(self._replan_targets, axis=0)
        lifted, _, _ = self.refs.swing_position.sample(self.t)
        touchdown = target - np.array([0.0, 0.0, self.config.touchdown_depth])
        self.board.publish(dcm=MinJerkTrajectory.hold(vrp, self.t))
        self._swing.retarget(self.t, MinJerkTrajectory.move(lifted, touchdown, self.t, remaining))
        self._capture_replanned = True

    def _step_capture(self, inp: BehaviorInput, elapsed: float) -> Outcome:
        cap = self.config.capture
        lift_end = cap.lift_fraction * cap.swing_duration
        if not self._capture_replanned and elapsed >= lift_end - cap.replan_window:
            _, target, _ = self._capture_plan(inp, self._swing.side, cap.swing_duration - elapsed)
            self._replan_targets.append(target)
            if elapsed >= lift_end:
                self._replan_capture(inp)
        return self._await_touchdown(inp, " after a capture step")

    def _await_touchdown(self, inp: BehaviorInput, what: str) -> Outcome:
        result = self._swing.update(inp)
        if result is SwingResult.TOUCHDOWN:
            self._touchdown(inp)
        elif result is SwingResult.NO_TOUCHDOWN:
            self.message = (f"no touchdown of the {self._swing.side} foot{what} ({self._swing.force(inp):.0f} N < "
                            f"{self.config.touchdown_force} N)")
            return Outcome.FAILED
        return Outcome.RUNNING

    # ------------------------------------------------------------------ the tick
    def step(self, inp: BehaviorInput) -> Outcome:
        """Advance the state machine by one (valid) state sample."""
        if self.refs is None:
            raise RuntimeError("call start() first")
        self.t, self._last = inp.t, inp
        cfg = self.config
        if self._needs_capture(inp):
            outcome = self._start_capture(inp)
            if outcome is not None:
                return outcome
        elapsed = self.t - self.entered
        phase = self.phase
        if phase is StandPhase.CAPTURE_STEP:
            return self._step_capture(inp, elapsed)
        if phase is StandPhase.SHIFTING:
            settled_at = cfg.weight_shift_duration + cfg.settle_duration
            if elapsed >= settled_at:
                if self.dcm_error() <= cfg.max_dcm_error:
                    self._lift(inp)
                elif elapsed >= settled_at + cfg.settle_timeout:
                    self._stance = ""
                    self._move_dcm("")
                    self._enter_phase(StandPhase.SHIFTING_TO_CENTER, "", f"DCM did not settle within "
                                      f"{cfg.max_dcm_error} m of the stance foot: shift aborted")
        elif phase is StandPhase.LIFTING:
            if elapsed >= cfg.lift_duration:
                self._enter_phase(StandPhase.SINGLE_SUPPORT, self._stance, f"standing on the {self._stance} foot")
        elif phase is StandPhase.LOWERING:
            return self._await_touchdown(inp, "")
        elif phase is StandPhase.SHIFTING_TO_CENTER:
            if elapsed >= cfg.weight_shift_duration:
                for side in SIDES:
                    self._ground[side] = foot_pose(inp.contact_positions, side)
                self._enter_phase(StandPhase.DOUBLE_SUPPORT, "", "back in double support")
        return Outcome.RUNNING

    def __repr__(self) -> str:
        return f"StandBehavior(state={self.state!r}, revision={self.refs.revision if self.refs else 0})"
