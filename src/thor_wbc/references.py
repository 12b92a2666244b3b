"""Task references the behaviour hands to the whole-body controller (Sec. 4.1, Fig. 3).

One :class:`TaskReferences` describes everything the controller tracks until the next one:
it is immutable, carries a ``revision`` number, and holds *trajectories* (piecewise
minimum-jerk, :mod:`thor_wbc.trajectories`) rather than per-tick values, so the behaviour
publishes it only when something changes (one latched message) and the controller samples
it by time at every tick. See docs/controller.md for the message layout.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thor_wbc.robot import CONTACT_NAMES, CONTACT_SITES, SIDES, UPPER_BODY_JOINTS, support_phase
from thor_wbc.trajectories import MinJerkOrientation, MinJerkTrajectory

__all__ = ["DCM_FOLLOW_PLAN", "DCM_FREE", "DCM_HOLD", "DCM_MODES", "HAND_FRAMES", "HandTarget", "ReferenceError", "SIDES",
           "TaskReferences",
           "UPPER_BODY_JOINTS", "phase_of"]

DCM_HOLD = "hold"
"""DCM reference = :attr:`TaskReferences.dcm` (minimum-jerk transitions between held targets)."""
DCM_FOLLOW_PLAN = "follow_plan"
"""DCM reference = the planner's :class:`~thor_wbc.planning.DCMTrajectory` (sampled by time)."""
DCM_FREE = "free"
"""The horizontal DCM runs free about a VRP held on the stance foot (a capture step's swing):
:attr:`TaskReferences.dcm` is the VRP reference r_r, and the controller uses ξ_r = ξ,
ξ̇_r = ω (ξ − r_r) horizontally (Eq. 6 with the VRP at r_r), so Eq. (19) commands r_vrp = r_r
and no angular momentum is spent fighting a divergence the step will catch; vertically ξ_r is
r_r's height, tracked as in :data:`DCM_HOLD`."""
DCM_MODES = (DCM_HOLD, DCM_FOLLOW_PLAN, DCM_FREE)


HAND_FRAMES = ("world", "pelvis")
"""Frames a hand target is given in (:class:`HandTarget`)."""


class ReferenceError(ValueError):
    """Inconsistent task references (unknown contact or side, wrong sizes, missing trajectory)."""


@dataclass(frozen=True)
class HandTarget:
    """A hand tracked in Cartesian space (Eq. 22 at the palm site, Sec. 6.4: aiming a hose).

    Attributes:
        side: "left" or "right".
        position: (3,) palm-site position trajectory [m].
        orientation: palm-site orientation trajectory.
        frame: ``world``, or ``pelvis``: both trajectories are relative to the pelvis heading frame
            (origin at the pelvis, x along its heading, z up), so the target moves with the body
            (carrying while walking).
    """

    side: str
    position: MinJerkTrajectory
    orientation: MinJerkOrientation
    frame: str = "world"


def phase_of(contacts: tuple[str, ...]) -> int:
    """``ContactState.PHASE_*`` of an active contact set."""
    return support_phase(np.array([c in contacts for c in CONTACT_NAMES]))


@dataclass(frozen=True)
class TaskReferences:
    """What the controller tracks, by time (all trajectories on the sim/ROS clock, world frame).

    Attributes:
        revision: increases with every new reference set (message sequence number).
        contacts: active contact-point sites (QP contacts, Eq. 11), e.g. 8 in double support.
        dcm_mode: :data:`DCM_HOLD`, :data:`DCM_FOLLOW_PLAN` or :data:`DCM_FREE`.
        dcm: (3,) DCM reference ξ_r [m] as a minimum-jerk trajectory (hold mode; in free mode
            the VRP reference the free DCM runs about).
        pelvis_orientation: pelvis orientation reference (Eq. 22 angular part).
        swing_side: "left"/"right" when that foot is lifted and tracked (Eq. 22), else "".
        swing_position: (3,) sole-centre position reference of the swing foot [m].
        swing_orientation: sole orientation reference of the swing foot.
        upper_body: (18,) joint references for :data:`UPPER_BODY_JOINTS` [rad] (Eq. 21).
        safe: True: the controller sends safe damping (``JointCommand.MODE_DAMPING``).
        plan_id: the planner's DCM plan (``DCMTrajectory.plan_id``) that :data:`DCM_FOLLOW_PLAN`
            follows (0: none); the controller samples that plan and no other.
        toe_off_side: "left"/"right" while that foot pivots about its toe contacts (Sec. 4.2
            reactive toe-off: only its toe points are contacts), else "".
        toe_pitch_limit: the pivoting foot is kept from pitching further than this [rad].
        hands: the hands tracked in Cartesian space (:class:`HandTarget`, at most one per side);
            a hand not listed follows :attr:`upper_body` like the other joints.
    """

    revision: int
    contacts: tuple[str, ...]
    dcm_mode: str
    dcm: MinJerkTrajectory
    pelvis_orientation: MinJerkOrientation
    upper_body: MinJerkTrajectory
    swing_side: str = ""
    swing_position: MinJerkTrajectory | None = None
    swing_orientation: MinJerkOrientation | None = None
    safe: bool = False
    plan_id: int = 0
    toe_off_side: str = ""
    toe_pitch_limit: float = 0.0
    hands: tuple[HandTarget, ...] = ()

    def __post_init__(self) -> None:
        unknown = [c for c in self.contacts if c not in CONTACT_NAMES]
        if unknown or len(set(self.contacts)) != len(self.contacts):
            raise ReferenceError(f"contacts must be distinct names of {CONTACT_NAMES}, got {self.contacts}")
        if self.dcm_mode not in DCM_MODES:
            raise ReferenceError(f"dcm_mode must be one of {DCM_MODES}, got {self.dcm_mode!r}")
        if self.dcm.dim != 3:
            raise ReferenceError(f"dcm trajectory must be 3-D, got {self.dcm.dim}")
        if self.upper_body.dim != len(UPPER_BODY_JOINTS):
            raise ReferenceError(f"upper_body trajectory must have {len(UPPER_BODY_JOINTS)} joints, "
                                 f"got {self.upper_body.dim}")
        if self.swing_side:
            if self.swing_side not in SIDES:
                raise ReferenceError(f"swing_side must be '', 'left' or 'right', got {self.swing_side!r}")
            if self.swing_position is None or self.swing_orientation is None or self.swing_position.dim != 3:
                raise ReferenceError("a swing foot needs a 3-D position and an orientation trajectory")
            if any(c in CONTACT_SITES[self.swing_side] for c in self.contacts):
                raise ReferenceError(f"the {self.swing_side} foot cannot swing and be in contact")
        if self.dcm_mode == DCM_FOLLOW_PLAN and self.plan_id <= 0:
            raise ReferenceError("dcm_mode follow_plan needs the plan_id of the plan it follows")
        if self.toe_off_side:
            if self.toe_off_side not in SIDES or self.toe_off_side == self.swing_side:
                raise ReferenceError(f"toe_off_side must be '', or a foot in contact, got {self.toe_off_side!r}")
            toes = {c for c in CONTACT_SITES[self.toe_off_side] if "_toe_" in c}
            mine = {c for c in self.contacts if c in CONTACT_SITES[self.toe_off_side]}
            if mine != toes:
                raise ReferenceError(f"a foot in toe-off has exactly its toe contacts {sorted(toes)}, got {sorted(mine)}")

        sides = [h.side for h in self.hands]
        if any(side not in SIDES for side in sides) or len(set(sides)) != len(sides):
            raise ReferenceError(f"hands must be distinct sides of {SIDES}, got {sides}")
        if any(h.position.dim != 3 for h in self.hands):
            raise ReferenceError("a hand target needs a 3-D position trajectory")
        if any(h.frame not in HAND_FRAMES for h in self.hands):
            raise ReferenceError(f"a hand target's frame must be one of {HAND_FRAMES}")

    def hand(self, side: str) -> HandTarget | None:
        """The Cartesian target of hand ``side``, if it has one."""
        return next((h for h in self.hands if h.side == side), None)

    @property
    def phase(self) -> int:
        """``ContactState.PHASE_*`` of :attr:`contacts`."""
        return phase_of(self.contacts)

    def contact_mask(self) -> np.ndarray:
        """(8,) bool over :data:`CONTACT_NAMES` (for ``ContactState.active``)."""
        return np.array([c in self.contacts for c in CONTACT_NAMES])
