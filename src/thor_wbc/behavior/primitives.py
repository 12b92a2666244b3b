"""Motions every behaviour builds on: a weight shift and a swing step with touchdown (Sec. 4.2).

- :func:`shift_dcm`: the DCM reference moves in one minimum-jerk piece to a target (a weight
  shift onto a sole or back to the centre).
- :class:`SwingStep`: a foot's contacts are removed, its sole follows a minimum-jerk trajectory
  to a target pressed ``touchdown_depth`` into the ground, and touchdown is the swing sole's F/T
  normal force reaching ``touchdown_force`` (the paper's heel-strike detection) after a minimum
  fraction of the swing: an early touchdown (debris, a step up) is taken when it comes. A late
  one (the trajectory ended, no load yet) keeps lowering at ``late_touchdown_speed`` for at most
  ``late_touchdown_depth`` more; no load ``touchdown_timeout`` after the planned end is a failure.

Trajectory shapes (:func:`apex_swing` for walking, :func:`lift_then_move` for capture steps,
:meth:`MinJerkTrajectory.move` for a straight lift or lowering) are piecewise fifth-order
minimum-jerk polynomials (Sec. 4.1, "Lower body control").
"""
from __future__ import annotations

import enum

import numpy as np
from numpy.typing import NDArray

from thor_wbc.behavior.config import BehaviorConfig
from thor_wbc.behavior.interface import BehaviorInput, ReferenceBoard
from thor_wbc.robot import CONTACT_NAMES
from thor_wbc.robot import CONTACT_SITES
from thor_wbc.trajectories import MinJerkOrientation, MinJerkTrajectory, min_jerk_scaling

Vector = NDArray[np.float64]
MIN_JERK_PEAK_SPEED = 1.875
"""Peak velocity of a rest-to-rest minimum-jerk move, in units of distance / duration."""


def shift_dcm(board: ReferenceBoard, start: Vector, target: Vector, t: float, duration: float) -> None:
    """Weight shift: the DCM reference from ``start`` to ``target`` [m] over ``duration`` [s] from ``t``."""
    board.publish(dcm=MinJerkTrajectory.move(start, target, t, duration))


def apex_swing(start: Vector, target: Vector, t0: float, duration: float, apex: float,
               horizontal_fraction: float = 1.0) -> MinJerkTrajectory:
    """Swing-foot sole path of a walking step: horizontally one minimum-jerk move over the first
    ``horizontal_fraction`` of ``duration`` (the rest lets the foot settle over its target before
    it lands), vertically up to ``apex`` [m] above the higher of ``start`` and ``target`` half-way
    through the horizontal move and then one minimum-jerk move down to ``target``."""
    start, target = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    t_h = horizontal_fraction * duration
    t_apex = 0.5 * t_h
    mid = 0.5 * (start + target)
    mid[2] = max(start[2], target[2]) + apex
    v_mid = np.zeros(3)
    v_mid[:2] = MIN_JERK_PEAK_SPEED * (target[:2] - start[:2]) / t_h
    times, points, vels = [t0, t0 + t_apex], [start, mid], [np.zeros(3), v_mid]
    if horizontal_fraction < 1.0:          # the horizontal move ends on the way down
        descent = MinJerkTrajectory.move([mid[2]], [target[2]], t0 + t_apex, duration - t_apex)
        z, vz, _ = descent.sample(t0 + t_h)
        times.append(t0 + t_h)
        points.append(np.array([target[0], target[1], z[0]]))
        vels.append(np.array([0.0, 0.0, vz[0]]))
    times.append(t0 + duration)
    points.append(target)
    vels.append(np.zeros(3))
    return MinJerkTrajectory(np.array(times), np.stack(points), velocities=np.stack(vels))


def lift_then_move(start: Vector, target: Vector, t0: float, duration: float, lift_fraction: float,
                   height: float) -> MinJerkTrajectory:
    """Capture-step sole path: straight up ``height`` [m] above the higher of ``start`` and ``target``
    over ``lift_fraction`` of ``duration``, then one minimum-jerk piece to ``target``."""
    start, target = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    lifted = start + np.array([0.0, 0.0, max(target[2] - start[2], 0.0) + height])
    return MinJerkTrajectory(np.array([t0, t0 + lift_fraction * duration, t0 + duration]),
                             np.stack([start, lifted, target]))


def shifted(traj: MinJerkTrajectory, t: float, delta: Vector) -> MinJerkTrajectory:
    """``traj`` from ``t`` on plus an offset that blends from 0 at ``t`` to ``delta`` at its end
    (minimum-jerk): a swing retargeted mid-way without a jump in position or velocity."""
    end = traj.end_time
    if t >= end:
        raise ValueError(f"cannot shift a trajectory that ended at {end} s from t = {t} s")
    t = max(t, traj.start_time)
    times, points, vels = [traj.start_time], [traj.points[0]], [np.zeros(traj.dim)]
    if t > traj.start_time:
        p_t, v_t, _ = traj.sample(t)
        times.append(t)
        points.append(p_t)
        vels.append(v_t)
    span = end - t
    for k in range(traj.times.size):
        tk = float(traj.times[k])
        if tk <= t:
            continue
        s, ds, _ = min_jerk_scaling((tk - t) / span)
        _, vk, _ = traj.sample(tk)
        times.append(tk)
        points.append(traj.points[k] + s * delta)
        vels.append(vk + (ds / span) * delta if tk < end else np.zeros(traj.dim))
    return MinJerkTrajectory(np.array(times), np.stack(points), velocities=np.stack(vels))


class SwingResult(enum.Enum):
    """What a :class:`SwingStep` saw this tick."""

    IN_AIR = "in_air"
    TOUCHDOWN = "touchdown"
    NO_TOUCHDOWN = "no_touchdown"


class SwingStep:
    """One foot in the air until its touchdown; see the module docstring.

    Args:
        board: the references (contacts and swing trajectories are published there).
        config: the behaviour parameters (touchdown thresholds and the late-touchdown limits).
        side: the swing foot.
        position: its sole-centre trajectory (ending at the touchdown target, pressed in).
        orientation: its sole orientation trajectory.
        min_fraction: touchdown is accepted only after this fraction of the trajectory.
        touchdown: False for a lift to a hover pose (no touchdown is looked for).
    """

    def __init__(self, board: ReferenceBoard, config: BehaviorConfig, side: str, position: MinJerkTrajectory,
                 orientation: MinJerkOrientation, min_fraction: float, touchdown: bool = True) -> None:
        self.board, self.config, self.side = board, config, side
        self.position, self.orientation = position, orientation
        self.min_fraction, self.touchdown = min_fraction, touchdown
        self.t0 = position.start_time
        self.end = position.end_time
        """When the trajectory ends (the touchdown target is reached) [s]."""
        self.planned_end = self.end
        """The planned touchdown time, without any late lowering [s]."""
        self.lowered_late = False

    @property
    def duration(self) -> float:
        """Planned lift-off to touchdown [s]."""
        return self.planned_end - self.t0

    @property
    def force_index(self) -> int:
        return 0 if self.side == "left" else 1

    def begin(self, **changes) -> None:
        """Remove the swing foot's contacts and publish its trajectories (and ``changes``)."""
        stance = tuple(c for c in CONTACT_NAMES if c not in CONTACT_SITES[self.side])
        contacts = tuple(c for c in self.board.refs.contacts if c in stance)
        self.board.publish(contacts=contacts, swing_side=self.side, swing_position=self.position,
                           swing_orientation=self.orientation, **changes)

    def retarget(self, t: float, position: MinJerkTrajectory) -> None:
        """A new position trajectory from ``t`` on (its end is the new touchdown time)."""
        self.position, self.end = position, position.end_time
        self.planned_end = self.end
        self.lowered_late = False
        self.board.publish(swing_position=position)

    def update(self, inp: BehaviorInput) -> SwingResult:
        """Touchdown detection (and the late lowering) for this tick."""
        if not self.touchdown:
            return SwingResult.IN_AIR
        elapsed = inp.t - self.t0
        cfg = self.config
        if elapsed >= self.min_fraction * self.duration and inp.foot_normal_force[self.force_index] >= cfg.touchdown_force:
            return SwingResult.TOUCHDOWN
        if inp.t >= self.end and not self.lowered_late and cfg.late_touchdown_depth > 0.0:
            self._lower_further(inp.t)
        if inp.t >= self.planned_end + cfg.touchdown_timeout:
            return SwingResult.NO_TOUCHDOWN
        return SwingResult.IN_AIR

    def _lower_further(self, t: float) -> None:
        cfg = self.config
        duration = MIN_JERK_PEAK_SPEED * cfg.late_touchdown_depth / cfg.late_touchdown_speed
        final = self.position.final
        self.position = MinJerkTrajectory.move(final, final - np.array([0.0, 0.0, cfg.late_touchdown_depth]), t,
                                               duration)
        self.end = self.position.end_time
        self.lowered_late = True
        self.board.publish(swing_position=self.position)

    def force(self, inp: BehaviorInput) -> float:
        """The swing sole's normal force now [N]."""
        return float(inp.foot_normal_force[self.force_index])

    def land(self, **changes) -> None:
        """Touchdown: the swing foot's contacts are added back, its trajectories dropped."""
        stance = set(self.board.refs.contacts) | set(CONTACT_SITES[self.side])
        self.board.publish(contacts=tuple(c for c in CONTACT_NAMES if c in stance), swing_side="",
                           swing_position=None, swing_orientation=None, **changes)
