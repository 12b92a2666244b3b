"""The walk behaviour: the step state machine of Fig. 4 over the planner's footstep plan (Sec. 4.2).

States (:class:`WalkPhase`)::

    starting ──(plan)──▶ double_support ──(planned DS time)──▶ swing_<side> ──(heel strike: F/T)──┐
                  ▲      (toe_off_<side>: trailing leg at a soft limit)                           │
                  └──────────────────────────(replanned from the actual foothold)◀───────────────┘
    after the last step: final_transfer ──(plan end)──▶ SUCCEEDED (the supervisor stands)

Double support lasts the plan's duration with all eight contacts (the DCM follows the plan,
``dcm_mode`` ``follow_plan`` with the ``plan_id`` of the plan). Then single support: the swing
foot's contacts are removed and its sole follows :func:`~thor_wbc.behavior.primitives.apex_swing`
to the foothold (pressed ``touchdown_depth`` in) while its yaw turns to the target's; the
Table 2 swing-foot weights apply in the controller. Heel strike is the swing sole's F/T normal
force (:class:`~thor_wbc.behavior.primitives.SwingStep`: early touchdown taken when it comes,
late touchdown lowered further at a bounded speed, none at all a failure → safe mode). At every
touchdown the behaviour asks the planner for the rest of the plan from the measured DCM and the
actual foothold (:class:`~thor_wbc.planning.session.ReplanRequest`); until it arrives the old plan
is followed (in lockstep the behaviour node waits for it, so which plan a tick uses is exact).

Reactive toe-off (Sec. 4.2): when the trailing leg's knee or ankle pitch passes its soft limit in
double support (once ``toe_off_min_fraction`` of it has passed: the weight has left the trailing
heel), its contacts become the two toe points (the CoP is bounded there and the foot may pivot
about them; ``toe_off_side``), and the controller keeps the foot from pitching beyond
``toe_pitch_limit``. Step adjustment: when a push leaves the DCM more than ``adjust_dcm_error``
off its plan in single support, the part of the error the stance sole's CoP cannot take back
(``adjust_cop_*`` per sole axis; the DCM law, Eq. 19, handles the rest) is grown by e^{ω T_left}
(Eq. 6) to touchdown and moves the landing point by that much, within the reach of the stance
leg, and the planner re-plans from the moved foothold to the goal. ``stop`` ends the walk with the
next landing: a square-up step, then the final transfer.
"""
from __future__ import annotations

import math
import re

import numpy as np

from thor_wbc.behavior.config import BehaviorConfig
from thor_wbc.behavior.geometry import corners, foot_pose, mean_yaw, on_stance_plane, wrap, yaw_quat
from thor_wbc.behavior.interface import (Behavior, BehaviorInput, Outcome, Phase, ReferenceBoard, RequestResult,
                                         WalkProgress)
from thor_wbc.behavior.primitives import SwingResult, SwingStep, apex_swing, shifted
from thor_wbc.references import DCM_FOLLOW_PLAN
from thor_wbc.planning.footsteps import FootPose
from thor_wbc.planning.session import MeasuredState, ReplanRequest
from thor_wbc.robot import CONTACT_NAMES, CONTACT_SITES, JOINT_NAMES, OTHER
from thor_wbc.trajectories import MinJerkOrientation, matrix_to_quat

Vector = np.ndarray
WALK_REQUESTS = ("walk", "stop")
HEEL_STRIKE_MESSAGE = re.compile(
    r"heel strike of the (left|right) foot at \(([-\d.]+), ([-\d.]+)\), ([\d.]+) cm from its target")
"""The status message of a landing: side, landed x, y [m], distance from its target [cm]."""
WALK_DONE_MESSAGE = re.compile(r"walk done: (\d+) steps, stance centre ([\d.]+) cm and ([-+\d.]+) deg from the goal")
"""The status message of a finished walk: steps, stance centre's distance [cm] and heading [deg] from the goal."""
_KNEE = {s: JOINT_NAMES.index(f"{s[0]}_knee_pitch") for s in ("left", "right")}
_ANKLE = {s: JOINT_NAMES.index(f"{s[0]}_ankle_pitch") for s in ("left", "right")}


class WalkPhase(Phase):
    """States of the walk behaviour; ``{side}`` is the swing (or pivoting) foot."""

    STARTING = "starting"
    DOUBLE_SUPPORT = "double_support"
    TOE_OFF = "toe_off_{side}"
    SWING = "swing_{side}"
    FINAL_TRANSFER = "final_transfer"


def measured_feet(contact_positions: Vector) -> dict[str, FootPose]:
    """Sole-centre poses of both feet from the (latched or kinematic) corner points."""
    out = {}
    for side in ("left", "right"):
        c, yaw = foot_pose(contact_positions, side)
        out[side] = FootPose(float(c[0]), float(c[1]), yaw, float(c[2]))
    return out


def sole_quat(contact_positions: Vector, side: str) -> Vector:
    """Orientation (x, y, z, w) of a sole from its four corners (pitched in toe-off)."""
    c = corners(contact_positions, side)
    x = c[:2].mean(axis=0) - c[2:].mean(axis=0)
    y = (c[[0, 2]].mean(axis=0) - c[[1, 3]].mean(axis=0)) * (1.0 if side == "left" else -1.0)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    z /= np.linalg.norm(z)
    return matrix_to_quat(np.column_stack([x, np.cross(z, x), z]))


class WalkBehavior(Behavior):
    """Walks a footstep plan (see the module docstring).

    Args:
        config: :class:`BehaviorConfig` (its ``walk`` block).
        board: the shared references.
        budget: the supervisor's step budget (unused by walking; kept for one constructor shape).
    """

    name = "walk"
    requests = WALK_REQUESTS

    def __init__(self, config: BehaviorConfig, board: ReferenceBoard, budget=None) -> None:
        super().__init__(config, board)
        self.phase, self.side = WalkPhase.STARTING, ""
        self.plan = None
        self._goal_plan = None
        self._pending: ReplanRequest | None = None
        self._outbox: list[ReplanRequest] = []
        self._swing: SwingStep | None = None
        self._target: FootPose | None = None
        self._ds_end = self._final_end = math.inf
        self._toe_off_from = math.inf
        self._landed = ""
        self._stop = False
        self._abort = ""
        self._adjust_refused = False
        self._last: BehaviorInput | None = None
        self.landings: list[tuple[FootPose, FootPose]] = []
        """(commanded, landed) sole-centre pose of every step of this walk (since :meth:`start`)."""
        self.adjustments = 0
        """Landing points moved after a push in this walk."""
        self.toe_offs = 0
        """Double supports of this walk that ended in toe-off."""

    # ------------------------------------------------------------------ status
    @property
    def state(self) -> str:
        return self.phase.label(self.side)

    @property
    def progress(self) -> WalkProgress:
        if self.plan is None or self._last is None:
            return WalkProgress()
        goal = self.plan.footsteps.goal
        feet = measured_feet(self._last.contact_positions)
        cx, cy = 0.5 * (feet["left"].x + feet["right"].x), 0.5 * (feet["left"].y + feet["right"].y)
        done, left = self.plan.steps_done, len(self.plan.footsteps.steps)
        return WalkProgress(done + (1 if left else 0), done + left, math.hypot(goal.x - cx, goal.y - cy),
                            wrap(goal.yaw - mean_yaw(feet["left"].yaw, feet["right"].yaw)), self.plan.plan_id)

    # ------------------------------------------------------------------ plans
    def set_plan(self, plan) -> None:
        """The goal's plan to walk at the next :meth:`start`."""
        self._goal_plan = plan

    def take_replan_requests(self) -> list[ReplanRequest]:
        out, self._outbox = self._outbox, []
        return out

    @property
    def awaiting_plan(self) -> bool:
        return self._pending is not None

    def _request(self, inp: BehaviorInput, plan_id: int, next_step: int, time_left: float = 0.0,
                 target: FootPose | None = None) -> None:
        feet = measured_feet(inp.contact_positions)
        com = inp.com if inp.com is not None else inp.dcm
        req = ReplanRequest(inp.t, plan_id, next_step, MeasuredState(feet["left"], feet["right"],
                                                                     np.array(inp.dcm, dtype=float),
                                                                     np.array(com, dtype=float)),
                            swing_time_left=time_left, target=target, stop=self._stop)
        self._pending = req
        self._outbox.append(req)

    def on_plan_rejected(self, stamp: float | None, reason: str) -> None:
        """The pending request was refused (or not answered: ``stamp`` None). In the air the swing
        goes on to its target; otherwise the walk ends and the robot stands where it is."""
        if self._pending is None or (stamp is not None and abs(stamp - self._pending.stamp) > 1e-6):
            return
        self._pending = None
        if self._swing is None:
            self._abort = f"replan refused ({reason}): walk stopped"
        else:
            self._adjust_refused = True
            self.message = f"replan refused ({reason}): landing as planned"

    def on_plan(self, plan) -> None:
        """Adopt the plan that answers the pending request (others are stale and ignored)."""
        if self._pending is None or abs(plan.request_stamp - self._pending.stamp) > 1e-6:
            return
        self._pending = None
        self.plan = plan
        t = self.t
        steps = plan.footsteps.steps
        self.board.publish(dcm_mode=DCM_FOLLOW_PLAN, plan_id=plan.plan_id)
        if self._swing is not None:             # re-planned in the air (adjusted step): keep swinging
            return
        if steps:
            step = steps[0]
            self._ds_end = plan.start_time + step.double_support_duration
            self._toe_off_from = plan.start_time + self.config.walk.toe_off_min_fraction * step.double_support_duration
            stance = plan.footsteps.right_start if step.side == "left" else plan.footsteps.left_start
            yaw, duration = mean_yaw(stance.yaw, step.yaw), step.duration
            if self.phase is not WalkPhase.TOE_OFF:
                self._enter_phase(WalkPhase.DOUBLE_SUPPORT, "", f"{self._landed_prefix()}step {plan.steps_done + 1} "
                                  f"of {plan.steps_done + len(steps)}: double support (plan {plan.plan_id})")
        else:
            left, right = plan.footsteps.left_start, plan.footsteps.right_start
            yaw, duration = mean_yaw(left.yaw, right.yaw), plan.footsteps.final_double_support_duration
            self._final_end = plan.start_time + duration + 0.5
            self._enter_phase(WalkPhase.FINAL_TRANSFER, "", f"{self._landed_prefix()}last step landed: final "
                                                            f"transfer (plan {plan.plan_id})")
        R, _, _ = self.refs.pelvis_orientation.sample(t)
        self.board.publish(pelvis_orientation=MinJerkOrientation.move(matrix_to_quat(R), yaw_quat(yaw), t,
                                                                      max(duration, 0.1)))

    # ------------------------------------------------------------------ start and requests
    def _landed_prefix(self) -> str:
        """The last heel strike's report, once, ahead of the message of the plan that answers it."""
        text, self._landed = (f"{self._landed}; " if self._landed else ""), ""
        return text

    def start(self, inp: BehaviorInput) -> None:
        """Begin the goal plan given by :meth:`set_plan`: ask for it again from the state now."""
        if self._goal_plan is None:
            raise RuntimeError("WalkBehavior.start needs a plan (set_plan)")
        self.t, self._last = inp.t, inp
        self.plan, self._swing, self._stop, self._abort = self._goal_plan, None, False, ""
        self._goal_plan = None
        self._ds_end = self._final_end = self._toe_off_from = math.inf
        self._landed = ""
        self.landings, self.adjustments, self.toe_offs = [], 0, 0
        self._enter_phase(WalkPhase.STARTING, "", f"walking plan {self.plan.plan_id}: replanning from the "
                                                  "measured state")
        self._request(inp, self.plan.plan_id, 0)

    def request(self, name: str) -> RequestResult:
        """``stop``: end the walk at the next landing with the feet squared."""
        if name == "walk":
            return RequestResult(True, "already walking")
        if self._stop:
            return RequestResult(True, "already stopping")
        if self.phase is WalkPhase.FINAL_TRANSFER:
            return RequestResult(True, "the last step has landed: already ending")
        self._stop = True
        if self._last is not None and self._pending is None:
            if self._swing is not None:
                self._request(self._last, self.plan.plan_id, 0, max(self._swing.end - self.t, 1e-3), self._target)
            else:
                self._request(self._last, self.plan.plan_id, 0)
        return RequestResult(True, "stopping: squaring the feet up at the next landing")

    def _enter_phase(self, phase: WalkPhase, side: str, message: str) -> None:
        self.phase, self.side = phase, side
        self._enter(message)

    # ------------------------------------------------------------------ the tick
    def step(self, inp: BehaviorInput) -> Outcome:
        self.t, self._last = inp.t, inp
        if self._abort:
            self.message = self._abort
            return Outcome.SUCCEEDED
        if self._pending is not None and self._swing is None:
            return Outcome.RUNNING                      # waiting for the plan (lockstep: same tick)
        phase = self.phase
        if phase in (WalkPhase.DOUBLE_SUPPORT, WalkPhase.TOE_OFF):
            step = self.plan.footsteps.steps[0]
            if (phase is WalkPhase.DOUBLE_SUPPORT and self.config.walk.toe_off and self.t >= self._toe_off_from
                    and self._at_soft_limit(inp, step.side)):
                self._toe_off(step.side)
            if self.t >= self._ds_end:
                self._lift(inp, step)
        elif phase is WalkPhase.SWING:
            return self._step_swing(inp)
        elif phase is WalkPhase.FINAL_TRANSFER and self.t >= self._final_end:
            pr = self.progress
            self.message = (f"walk done: {len(self.landings)} steps, stance centre {pr.distance_left * 100:.1f} cm "
                            f"and {math.degrees(pr.yaw_left):+.1f} deg from the goal")
            return Outcome.SUCCEEDED
        return Outcome.RUNNING

    def _at_soft_limit(self, inp: BehaviorInput, side: str) -> bool:
        w = self.config.walk
        q = inp.joint_position
        return bool(q[_KNEE[side]] < w.knee_soft_limit or q[_ANKLE[side]] < w.ankle_soft_limit)

    def _toe_off(self, side: str) -> None:
        toes = {c for c in CONTACT_SITES[side] if "_toe_" in c}
        contacts = tuple(c for c in CONTACT_NAMES if c in self.refs.contacts and (c in toes or c not in CONTACT_SITES[side]))
        self.board.publish(contacts=contacts, toe_off_side=side, toe_pitch_limit=self.config.walk.toe_pitch_limit)
        self.toe_offs += 1
        self._enter_phase(WalkPhase.TOE_OFF, side, f"toe-off of the {side} foot: its knee or ankle reached a "
                                                   "soft limit")

    def _lift(self, inp: BehaviorInput, step) -> None:
        cfg, t = self.config, self.t
        side = step.side
        start, yaw = foot_pose(inp.contact_positions, side)
        z, landing = step.z, yaw_quat(step.yaw)
        if cfg.walk.ground_from_stance:
            z, landing = on_stance_plane(inp.contact_positions, OTHER[side], step.x, step.y, step.yaw,
                                         cfg.walk.max_ground_tilt)
        target = np.array([step.x, step.y, z - cfg.touchdown_depth])
        duration = step.single_support_duration
        quat = sole_quat(inp.contact_positions, side) if self.refs.toe_off_side == side else yaw_quat(yaw)
        self._target = step.pose
        path = apex_swing(start, target, t, duration, step.swing_apex_height, cfg.walk.swing_horizontal_fraction)
        self._swing = SwingStep(self.board, cfg, side, path, MinJerkOrientation.move(quat, landing, t, duration),
                                cfg.walk.touchdown_min_fraction)
        self._swing.begin(toe_off_side="", toe_pitch_limit=0.0)
        self._adjust_refused = False
        self._enter_phase(WalkPhase.SWING, side, f"step {self.plan.steps_done + 1}: {side} foot swinging to "
                                                 f"({step.x:.3f}, {step.y:.3f})")

    def _step_swing(self, inp: BehaviorInput) -> Outcome:
        swing = self._swing
        result = swing.update(inp)
        if result is SwingResult.TOUCHDOWN:
            self._land(inp)
        elif result is SwingResult.NO_TOUCHDOWN:
            self.message = (f"no touchdown of the {swing.side} foot in step {self.plan.steps_done + 1} "
                            f"({swing.force(inp):.0f} N < {self.config.touchdown_force} N)")
            return Outcome.FAILED
        elif self._pending is None:
            self._adjust(inp)
        return Outcome.RUNNING

    def _land(self, inp: BehaviorInput) -> None:
        side = self._swing.side
        landed = measured_feet(inp.contact_positions)[side]
        self.landings.append((self._target, landed))
        self._swing.land()
        self._swing = None
        error = math.hypot(landed.x - self._target.x, landed.y - self._target.y)
        self._landed = (f"heel strike of the {side} foot at ({landed.x:.3f}, {landed.y:.3f}), {error * 100:.1f} cm "
                        "from its target")
        self._enter_phase(WalkPhase.DOUBLE_SUPPORT, "", f"{self._landed}: replanning from the actual foothold")
        self._request(inp, self.plan.plan_id, 1)

    def _adjust(self, inp: BehaviorInput) -> None:
        """Step adjustment: move the landing point by the DCM offset beyond the stance sole's CoP
        reach, predicted at touchdown (Eq. 6)."""
        w, t = self.config.walk, self.t
        time_left = self._swing.end - t
        if self._swing.lowered_late or time_left < w.adjust_min_time_left or self._adjust_refused:
            return
        ref = self.plan.dcm.sample(t)
        error = np.asarray(inp.dcm[:2]) - ref.xi[:2]
        if float(np.linalg.norm(error)) <= w.adjust_dcm_error:
            return
        side = self._swing.side
        excess = self._beyond_cop_reach(inp, OTHER[side], error)
        if not excess.any():
            return
        move = w.adjust_gain * excess * math.exp(ref.omega * time_left)
        norm = float(np.linalg.norm(move))
        if norm > w.max_adjustment:
            move *= w.max_adjustment / norm
        planned = self._target
        landing = self._reachable(inp, side, planned.x + move[0], planned.y + move[1])
        delta = np.array([landing[0] - planned.x, landing[1] - planned.y, 0.0])
        if float(np.linalg.norm(delta)) < 0.005:
            return
        self._swing.retarget(t, shifted(self._swing.position, t, delta))
        self._target = FootPose(float(landing[0]), float(landing[1]), planned.yaw, planned.z)
        self.adjustments += 1
        self.message = (f"step {self.plan.steps_done + 1}: DCM {np.linalg.norm(error):.3f} m off its plan, landing "
                        f"point moved by ({delta[0]:+.3f}, {delta[1]:+.3f}) m")
        self._request(inp, self.plan.plan_id, 0, time_left, self._target)

    def _beyond_cop_reach(self, inp: BehaviorInput, stance: str, error: Vector) -> Vector:
        """The DCM error (world xy) less what the stance sole's CoP can take back, per sole axis:
        the offset that keeps growing as exp(omega t) and only a moved foothold catches."""
        w = self.config.walk
        yaw = foot_pose(inp.contact_positions, stance)[1]
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.array([c * error[0] + s * error[1], -s * error[0] + c * error[1]])
        reach = np.array([w.adjust_cop_forward, w.adjust_cop_lateral])
        local = np.sign(local) * np.maximum(np.abs(local) - reach, 0.0)
        return np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])

    def _reachable(self, inp: BehaviorInput, side: str, x: float, y: float) -> tuple[float, float]:
        """(x, y) clamped to where the swing foot may land beside the stance sole."""
        w = self.config.walk
        centre, yaw = foot_pose(inp.contact_positions, OTHER[side])
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = x - centre[0], y - centre[1]
        fwd, lat = c * dx + s * dy, -s * dx + c * dy
        sign = 1.0 if side == "left" else -1.0
        fwd = min(max(fwd, -w.adjust_backward), w.adjust_forward)
        lat = sign * min(max(sign * lat, w.adjust_min_width), w.adjust_max_width)
        return centre[0] + c * fwd - s * lat, centre[1] + s * fwd + c * lat

    def __repr__(self) -> str:
        return f"WalkBehavior(state={self.state!r}, plan={self.plan.plan_id if self.plan else 0})"
