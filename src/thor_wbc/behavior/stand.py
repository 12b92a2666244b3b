"""The stand behaviour (Sec. 4.1) in double and single support, with weight shifts (Sec. 4.2).

States (``BehaviorStatus.state``)::

    double_support ──stand_left──▶ shifting_to_left ──(DCM settled)──▶ lifting_right
          ▲                                                               │ (lift done)
          │ (DCM back)                                                    ▼
    shifting_to_center ◀──(touchdown: F/T force)── lowering_right ◀──stand_double── single_support_left

(and mirrored for ``stand_right``); ``safe`` from anywhere (request, invalid estimates, no
touchdown), and back to ``double_support`` only on a ``stand_double`` request once the robot
stands again (both soles loaded, upright, DCM inside the support: after ``/sim/reset`` and
``/state_estimator/reset``). Capture steps (:mod:`thor_wbc.behavior.capture`), from any state but ``safe``::

    (DCM > capture.trigger_margin outside the support polygon) ──▶ capture_step_<swing>
        ──(touchdown: F/T force, after touchdown_fraction of the swing)──▶ shifting_to_center

and ``safe`` instead of a further step once ``capture.max_steps`` steps in a row have not let the
robot stand settled again (it is falling: the drives go to safe damping, the status says why).

In double support the swing foot is the one on the side the DCM left towards; in single
support the lifted foot. The swing foot's contacts are removed at once, the DCM runs free
about the VRP on the stance sole (``dcm_mode`` ``free``) while the foot is lifted straight up and
then moved in one minimum-jerk piece to where the DCM will be at touchdown, re-planned when the
lift ends from the DCM measured then (a horizontal stop half-way would load the stance foot with
the swing leg's braking and rock it). Weight shift: the DCM reference moves with a minimum-jerk profile from the
support-polygon centre onto the stance sole; once the DCM has settled the swing foot's four
contacts are removed (8 → 4 QP contacts) and the foot is lifted to a hover pose; back: the
foot is lowered (target slightly below its ground pose) until the sole F/T normal force
exceeds ``touchdown_force`` (the paper's heel-strike detection), then its contacts are added
and the DCM moves back to the centre.

Requests that are unknown, arrive during a transition, skip a state (left ↔ right) or would
switch support while |ξ − ξ_r| > ``max_dcm_error`` are rejected with a reason and change
nothing. The behaviour's output is one immutable :class:`TaskReferences` (new object with a
higher revision only on change) and a :class:`BehaviorStatus`.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from thor_wbc.behavior.capture import (landing_point, nearest_support_point, predicted_dcm, stance_vrp,
                                       step_target, support_distance)
from thor_wbc.behavior.config import BehaviorConfig
from thor_wbc.controller.references import DCM_FREE, DCM_HOLD, UPPER_BODY_JOINTS, TaskReferences
from thor_wbc.dynamics.dcm import GRAVITY
from thor_wbc.estimation.contacts import CONTACT_NAMES
from thor_wbc.robot import CONTACT_SITES, JOINT_NAMES
from thor_wbc.trajectories import (MinJerkOrientation, MinJerkTrajectory, matrix_to_quat, quat_to_matrix,
                                   yaw_rotation)

Vector = NDArray[np.float64]

REQUESTS = ("stand_double", "stand_left", "stand_right", "safe")
SIDES = ("left", "right")
SETTLED_STATES = ("double_support", "single_support_left", "single_support_right")
"""Standing still: reaching one of these ends a run of capture steps (``capture.max_steps``)."""
OTHER = {"left": "right", "right": "left"}
_UPPER = np.array([JOINT_NAMES.index(j) for j in UPPER_BODY_JOINTS])


@dataclass
class BehaviorInput:
    """What the behaviour reads each tick (all from the state estimate; world frame, SI).

    Attributes:
        t: time [s]; valid: the estimate is usable.
        dcm: (3,) ξ [m]; support_height: z of the support [m].
        foot_normal_force: (2,) left, right sole normal force [N] (F/T sensors).
        contact_positions: (8, 3) sole corners of :data:`CONTACT_NAMES` [m].
        pelvis_quat: (4,) x y z w; joint_position: (30,) [rad].
    """

    t: float
    valid: bool
    dcm: Vector
    support_height: float
    foot_normal_force: Vector
    contact_positions: Vector
    pelvis_quat: Vector
    joint_position: Vector

    @classmethod
    def from_estimate(cls, est, t: float | None = None) -> "BehaviorInput":
        """View of a :class:`~thor_wbc.estimation.StateEstimate` (arrays are not copied)."""
        return cls(est.stamp_ns * 1e-9 if t is None else float(t), bool(est.valid), est.dcm,
                   float(est.support_height), est.foot_normal_force, est.contact_positions,
                   est.pelvis_quat, est.joint_position)


@dataclass(frozen=True)
class BehaviorStatus:
    """``thor_msgs/BehaviorStatus`` content."""

    behavior: str
    state: str
    time_in_state: float
    ok: bool
    message: str


@dataclass(frozen=True)
class RequestResult:
    """``SetBehavior`` response: accepted, and why not / what will happen."""

    accepted: bool
    reason: str


def foot_pose(contact_positions: Vector, side: str) -> tuple[Vector, float]:
    """Sole-centre position (mean of its 4 corners) and yaw of one foot from its corner points."""
    idx = [CONTACT_NAMES.index(c) for c in CONTACT_SITES[side]]
    corners = contact_positions[idx]                       # toe_outer, toe_inner, heel_outer, heel_inner
    forward = corners[:2].mean(axis=0) - corners[2:].mean(axis=0)
    return corners.mean(axis=0), float(math.atan2(forward[1], forward[0]))


def _yaw_of(quat: Vector) -> float:
    R = quat_to_matrix(quat)
    return float(math.atan2(R[1, 0], R[0, 0]))


def _corners(contact_positions: Vector, side: str) -> Vector:
    return contact_positions[[CONTACT_NAMES.index(c) for c in CONTACT_SITES[side]]]


def _sole_half_size(contact_positions: Vector, side: str) -> tuple[float, float]:
    """Half length and half width of a sole from its 4 corner points [m]."""
    centre, yaw = foot_pose(contact_positions, side)
    local = (_corners(contact_positions, side) - centre) @ yaw_rotation(yaw)
    return float(np.max(np.abs(local[:, 0]))), float(np.max(np.abs(local[:, 1])))


class StandBehavior:
    """State machine of the stand behaviour (see the module docstring).

    Args:
        config: :class:`BehaviorConfig`.
        upper_body_posture: (18,) joint targets of :data:`UPPER_BODY_JOINTS` [rad]
            (default: the current joint angles at start).
    """

    name = "stand"

    def __init__(self, config: BehaviorConfig, upper_body_posture: Sequence[float] | None = None) -> None:
        self.config = config
        self._posture = None if upper_body_posture is None else np.asarray(upper_body_posture, dtype=float)
        if self._posture is not None and self._posture.shape != (len(UPPER_BODY_JOINTS),):
            raise ValueError(f"upper_body_posture must have {len(UPPER_BODY_JOINTS)} entries")
        self.refs: TaskReferences | None = None
        self.state = "init"
        self._entered = 0.0
        self._t = 0.0
        self._ok = True
        self._message = "not started"
        self._invalid = 0
        self._dcm_height = 0.0
        self._stance = ""
        self._ground: dict[str, tuple[Vector, float]] = {}
        self._last: BehaviorInput | None = None
        self._capture_replanned = False
        self._replan_targets: list[Vector] = []
        self.capture_steps = 0
        """Capture steps taken since start."""
        self._steps_in_a_row = 0   # capture steps since the behaviour last stood settled

    # ------------------------------------------------------------------ outputs
    @property
    def status(self) -> BehaviorStatus:
        return BehaviorStatus(self.name, self.state, self._t - self._entered, self._ok, self._message)

    def dcm_error(self) -> float:
        """|ξ − ξ_r| at the last input [m] (inf before the first input)."""
        if self._last is None or self.refs is None:
            return math.inf
        xi_r, _, _ = self.refs.dcm.sample(self._last.t)
        return float(np.linalg.norm(self._last.dcm - xi_r))

    # ------------------------------------------------------------------ helpers
    def _enter(self, state: str, message: str) -> None:
        self.state, self._entered, self._message = state, self._t, message
        if state in SETTLED_STATES:
            self._steps_in_a_row = 0

    def _publish(self, **changes) -> None:
        self.refs = replace(self.refs, revision=self.refs.revision + 1, **changes)

    def _dcm_target(self, stance: str) -> Vector:
        """DCM target: support-polygon centre (stance "") or the stance sole (+ offset)."""
        if stance:
            centre, yaw = self._ground[stance]
            inward = -1.0 if stance == "left" else 1.0
            offset = yaw_rotation(yaw) @ np.array([self.config.stance_offset_x,
                                                   inward * self.config.stance_offset_y, 0.0])
            target = centre + offset
        else:
            target = 0.5 * (self._ground["left"][0] + self._ground["right"][0])
        return np.array([target[0], target[1], self._dcm_height])

    def _move_dcm(self, stance: str, start: Vector | None = None) -> None:
        if start is None:
            start, _, _ = self.refs.dcm.sample(self._t)
        self._publish(dcm=MinJerkTrajectory.move(start, self._dcm_target(stance), self._t,
                                                 self.config.weight_shift_duration))

    def _foot_quat(self, side: str) -> Vector:
        return matrix_to_quat(yaw_rotation(self._ground[side][1]))

    # ------------------------------------------------------------------ start
    def start(self, inp: BehaviorInput) -> TaskReferences:
        """Initialise in double support from the first valid estimate and return the references."""
        if not inp.valid:
            raise ValueError("the stand behaviour must start from a valid estimate")
        self._t = inp.t
        self._last = inp
        for side in ("left", "right"):
            self._ground[side] = foot_pose(inp.contact_positions, side)
        cfg = self.config
        self._dcm_height = (inp.support_height + cfg.com_height) if cfg.com_height > 0.0 else float(inp.dcm[2])
        posture = self._posture if self._posture is not None else inp.joint_position[_UPPER].copy()
        yaw = 0.5 * (self._ground["left"][1] + self._ground["right"][1])
        start = np.array([inp.dcm[0], inp.dcm[1], self._dcm_height])
        self.refs = TaskReferences(
            revision=1, contacts=CONTACT_NAMES, dcm_mode=DCM_HOLD,
            dcm=MinJerkTrajectory.move(start, self._dcm_target(""), inp.t, cfg.weight_shift_duration),
            pelvis_orientation=MinJerkOrientation.move(inp.pelvis_quat, matrix_to_quat(yaw_rotation(yaw)),
                                                       inp.t, cfg.weight_shift_duration),
            upper_body=MinJerkTrajectory.hold(posture, inp.t))
        self._ok = True
        self._enter("double_support", "started in double support")
        return self.refs

    # ------------------------------------------------------------------ requests
    def request(self, name: str) -> RequestResult:
        """Handle a ``SetBehavior`` request (nothing changes when it is rejected)."""
        if self.refs is None:
            return self._reject(name, "behaviour not started (no valid state estimate yet)")
        if name not in REQUESTS:
            return self._reject(name, f"unknown behaviour {name!r}; the stand behaviour accepts {list(REQUESTS)}")
        if name == "safe":
            self._go_safe("safe requested")
            return RequestResult(True, "safe damping")
        if self.state == "safe":
            if name == "stand_double":
                return self._recover(name)
            return self._reject(name, "in safe mode: only stand_double (once the robot stands again) leaves it")
        stance = name.removeprefix("stand_")
        if self.state == "double_support":
            if stance == "double":
                return RequestResult(True, "already in double support")
            err = self.dcm_error()
            if err > self.config.max_dcm_error:
                return self._reject(name, f"DCM error {err:.3f} m > max_dcm_error {self.config.max_dcm_error} m: "
                                          "not switching support now")
            self._stance = stance
            self._move_dcm(stance)
            self._enter(f"shifting_to_{stance}", f"{name}: shifting the DCM onto the {stance} foot")
            return RequestResult(True, f"shifting the weight onto the {stance} foot, then lifting the "
                                       f"{OTHER[stance]} foot")
        if self.state.startswith("single_support_"):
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

    def _recover(self, name: str) -> RequestResult:
        """``stand_double`` in safe mode: start again in double support if the robot stands.

        Standing: a valid estimate, both soles loaded (``touchdown_force`` each), the pelvis tilted
        at most ``recover_max_tilt`` and the DCM inside the support polygon of both soles, as
        after ``/sim/reset`` and ``/state_estimator/reset``. The references start afresh from the
        estimate (as :meth:`start`, with the next revision); otherwise nothing changes.
        """
        inp, cfg = self._last, self.config
        again = "put the robot back on its feet (/sim/reset, then /state_estimator/reset) and request stand_double"
        if inp is None or not inp.valid:
            return self._reject(name, f"in safe mode with no valid state estimate: {again}")
        left, right = (float(f) for f in inp.foot_normal_force)
        if min(left, right) < cfg.touchdown_force:
            return self._reject(name, f"in safe mode: the soles carry {left:.0f} N and {right:.0f} N, not "
                                      f"{cfg.touchdown_force:g} N each: {again}")
        tilt = math.acos(min(1.0, max(-1.0, float(quat_to_matrix(inp.pelvis_quat)[2, 2]))))
        if tilt > cfg.recover_max_tilt:
            return self._reject(name, f"in safe mode: the pelvis is tilted {tilt:.2f} rad > recover_max_tilt "
                                      f"{cfg.recover_max_tilt:g} rad: {again}")
        outside = support_distance(inp.contact_positions, inp.dcm)
        if outside > 0.0:
            return self._reject(name, f"in safe mode: the DCM is {outside:.3f} m outside the support polygon of "
                                      f"both soles: {again}")
        revision = self.refs.revision
        self.start(inp)
        self.refs = replace(self.refs, revision=revision + 1)
        self._invalid = 0
        self._enter("double_support", "left safe mode: standing in double support again")
        return RequestResult(True, "standing again: double support, references started afresh")

    def _reject(self, name: str, why: str) -> RequestResult:
        self._message = f"rejected {name!r}: {why}"
        return RequestResult(False, why)

    def _go_safe(self, why: str) -> None:
        if self.refs is not None and not self.refs.safe:
            self._publish(safe=True)
        self._ok = False
        self._enter("safe", why)

    # ------------------------------------------------------------------ transitions
    def _lift(self, inp: BehaviorInput) -> None:
        cfg, swing = self.config, OTHER[self._stance]
        self._ground[swing] = foot_pose(inp.contact_positions, swing)
        ground, _ = self._ground[swing]
        hover = ground + np.array([0.0, 0.0, cfg.hover_height])
        quat = self._foot_quat(swing)
        contacts = tuple(c for c in CONTACT_NAMES if c in CONTACT_SITES[self._stance])
        self._publish(contacts=contacts, swing_side=swing,
                      swing_position=MinJerkTrajectory.move(ground, hover, self._t, cfg.lift_duration),
                      swing_orientation=MinJerkOrientation.hold(quat, self._t))
        self._enter(f"lifting_{swing}", f"contacts of the {swing} foot removed, lifting it")

    def _start_lowering(self) -> None:
        cfg, swing = self.config, OTHER[self._stance]
        start, _, _ = self.refs.swing_position.sample(self._t)
        ground, _ = self._ground[swing]
        self._publish(swing_position=MinJerkTrajectory.move(
            start, ground - np.array([0.0, 0.0, cfg.touchdown_depth]), self._t, cfg.lower_duration))
        self._enter(f"lowering_{swing}", f"lowering the {swing} foot until touchdown")

    def _touchdown(self, inp: BehaviorInput) -> None:
        swing = OTHER[self._stance]
        self._ground[swing] = foot_pose(inp.contact_positions, swing)
        start = None
        if self.refs.dcm_mode == DCM_FREE:              # from the free DCM, at the step's lowered height
            start = np.array([inp.dcm[0], inp.dcm[1], self.refs.dcm.final[2]])
        self._publish(contacts=CONTACT_NAMES, swing_side="", swing_position=None, swing_orientation=None,
                      dcm_mode=DCM_HOLD)
        self._stance = ""
        self._move_dcm("", start)
        self._enter("shifting_to_center", "touchdown detected: contacts added, DCM back to the centre")

    # ------------------------------------------------------------------ capture steps
    def _support_points(self, inp: BehaviorInput) -> Vector:
        if self.refs.swing_side:
            return _corners(inp.contact_positions, OTHER[self.refs.swing_side])
        return inp.contact_positions

    def _needs_capture(self, inp: BehaviorInput) -> bool:
        cap, single = self.config.capture, bool(self.refs.swing_side)
        if not (cap.in_single_support if single else cap.in_double_support):
            return False
        if self.state in ("safe", "init") or self.state.startswith("capture_step_"):
            return False
        margin = cap.trigger_margin_single if single else cap.trigger_margin_double
        return support_distance(self._support_points(inp), inp.dcm) > margin

    def _capture_plan(self, inp: BehaviorInput, swing: str, horizon: float) -> tuple[Vector, Vector, Vector]:
        """VRP reference (at the lowered DCM height), swing-sole touchdown target and the predicted
        DCM at touchdown, ``horizon`` s ahead."""
        cap, stance = self.config.capture, OTHER[swing]
        centre, yaw = foot_pose(inp.contact_positions, stance)
        half_length, half_width = _sole_half_size(inp.contact_positions, stance)
        vrp = stance_vrp(inp.dcm, centre, yaw, half_length, half_width, cap)
        height = self._dcm_height - cap.com_drop
        omega = math.sqrt(GRAVITY / (height - inp.support_height))
        capture_point = predicted_dcm(inp.dcm, vrp, omega, horizon)
        target = step_target(landing_point(inp.dcm, capture_point, cap.landing_offset), centre, yaw, swing, cap)
        return np.array([vrp[0], vrp[1], height]), target, capture_point

    def _landed_distance(self, inp: BehaviorInput, swing: str, target: Vector, capture_point: Vector) -> float:
        """:func:`support_distance` of the predicted DCM from the stance sole plus the swing sole at ``target``."""
        stance = _corners(inp.contact_positions, OTHER[swing])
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

    def _start_capture(self, inp: BehaviorInput) -> bool:
        """Start the most useful capture step; False (nothing changes) when none helps."""
        cap = self.config.capture
        choice = self._choose_capture(inp)
        if choice is None:
            return False
        if self._steps_in_a_row >= cap.max_steps:
            self._go_safe(f"{self._steps_in_a_row} capture steps in a row did not bring the DCM back into the "
                          "support: falling, drives to safe damping")
            return True
        self._steps_in_a_row += 1
        swing, vrp, target = choice
        outside = support_distance(self._support_points(inp), inp.dcm)
        if self.refs.swing_side:
            start, _, _ = self.refs.swing_position.sample(self._t)
            quat = matrix_to_quat(self.refs.swing_orientation.sample(self._t)[0])
        else:
            start, swing_yaw = foot_pose(inp.contact_positions, swing)
            quat = matrix_to_quat(yaw_rotation(swing_yaw))
        self._stance = OTHER[swing]
        lifted = start + np.array([0.0, 0.0, max(target[2] - start[2], 0.0) + cap.step_height])
        touchdown = target - np.array([0.0, 0.0, self.config.touchdown_depth])
        T = cap.swing_duration
        self._publish(contacts=tuple(c for c in CONTACT_NAMES if c in CONTACT_SITES[self._stance]),
                      swing_side=swing, dcm_mode=DCM_FREE, dcm=MinJerkTrajectory.hold(vrp, self._t),
                      swing_position=MinJerkTrajectory(
                          np.array([self._t, self._t + cap.lift_fraction * T, self._t + T]),
                          np.stack([start, lifted, touchdown])),
                      swing_orientation=MinJerkOrientation.hold(quat, self._t))
        self._capture_replanned = False
        self._replan_targets = []
        self.capture_steps += 1
        self._enter(f"capture_step_{swing}", f"capture step {self.capture_steps} with the {swing} foot: DCM "
                                             f"{outside:.3f} m outside the support")
        return True

    def _replan_capture(self, inp: BehaviorInput) -> None:
        """When the lift ends: the touchdown target again, the mean of the plans made over the last
        ``capture.replan_window`` s from the DCM measured then (one sample can be off by
        centimetres while the stance foot rocks); the VRP from the newest."""
        cap, swing = self.config.capture, self.refs.swing_side
        remaining = (1.0 - cap.lift_fraction) * cap.swing_duration
        vrp, _, _ = self._capture_plan(inp, swing, remaining)
        target = np.mean(self._replan_targets, axis=0)
        lifted, _, _ = self.refs.swing_position.sample(self._t)
        touchdown = target - np.array([0.0, 0.0, self.config.touchdown_depth])
        self._publish(dcm=MinJerkTrajectory.hold(vrp, self._t),
                      swing_position=MinJerkTrajectory.move(lifted, touchdown, self._t, remaining))
        self._capture_replanned = True

    def _step_capture(self, inp: BehaviorInput, elapsed: float) -> None:
        cfg, cap = self.config, self.config.capture
        swing = self.refs.swing_side
        lift_end = cap.lift_fraction * cap.swing_duration
        if not self._capture_replanned and elapsed >= lift_end - cap.replan_window:
            _, target, _ = self._capture_plan(inp, swing, cap.swing_duration - elapsed)
            self._replan_targets.append(target)
            if elapsed >= lift_end:
                self._replan_capture(inp)
        force = inp.foot_normal_force[0 if swing == "left" else 1]
        if elapsed >= cap.touchdown_fraction * cap.swing_duration and force >= cfg.touchdown_force:
            self._touchdown(inp)
        elif elapsed >= cap.swing_duration + cfg.touchdown_timeout:
            self._go_safe(f"no touchdown of the {swing} foot after a capture step "
                          f"({force:.0f} N < {cfg.touchdown_force} N)")

    def step(self, inp: BehaviorInput) -> TaskReferences:
        """Advance the state machine by one tick; returns the (possibly new) references."""
        if self.refs is None:
            raise RuntimeError("call start() first")
        self._t, self._last = inp.t, inp
        cfg = self.config
        if not inp.valid:
            self._invalid += 1
            if self._invalid >= cfg.invalid_estimate_ticks and self.state != "safe":
                self._go_safe(f"{self._invalid} consecutive invalid state estimates")
            return self.refs
        self._invalid = 0
        if self._needs_capture(inp) and self._start_capture(inp):
            return self.refs
        elapsed = self._t - self._entered
        state = self.state
        if state.startswith("capture_step_"):
            self._step_capture(inp, elapsed)
        elif state.startswith("shifting_to_") and state != "shifting_to_center":
            settled_at = cfg.weight_shift_duration + cfg.settle_duration
            if elapsed >= settled_at:
                if self.dcm_error() <= cfg.max_dcm_error:
                    self._lift(inp)
                elif elapsed >= settled_at + cfg.settle_timeout:
                    self._stance = ""
                    self._move_dcm("")
                    self._enter("shifting_to_center", f"DCM did not settle within {cfg.max_dcm_error} m of "
                                                      "the stance foot: shift aborted")
        elif state.startswith("lifting_"):
            if elapsed >= cfg.lift_duration:
                self._enter(f"single_support_{self._stance}", f"standing on the {self._stance} foot")
        elif state.startswith("lowering_"):
            swing = OTHER[self._stance]
            force = inp.foot_normal_force[0 if swing == "left" else 1]
            if elapsed >= cfg.touchdown_min_fraction * cfg.lower_duration and force >= cfg.touchdown_force:
                self._touchdown(inp)
            elif elapsed >= cfg.lower_duration + cfg.touchdown_timeout:
                self._go_safe(f"no touchdown of the {swing} foot ({force:.0f} N < {cfg.touchdown_force} N)")
        elif state == "shifting_to_center":
            if elapsed >= cfg.weight_shift_duration:
                for side in ("left", "right"):
                    self._ground[side] = foot_pose(inp.contact_positions, side)
                self._enter("double_support", "back in double support")
        return self.refs

    def __repr__(self) -> str:
        return f"StandBehavior(state={self.state!r}, revision={self.refs.revision if self.refs else 0})"
