"""What every behaviour shares: its input, its status, its outcome, and the reference board.

A behaviour (stand, walk, a user's own) is one class behind :class:`Behavior`, in the spirit
of nav2's behaviours: :meth:`Behavior.start` takes over the references from whatever ran
before, :meth:`Behavior.step` advances it by one state sample and returns an :class:`Outcome`
(RUNNING / SUCCEEDED / FAILED), :meth:`Behavior.request` accepts or rejects an operator request
with a reason, :attr:`Behavior.state` names where it is. Safe mode, invalid estimates, recovery
and the capture-step budget are not the behaviours' business: the
:class:`~thor_wbc.behavior.supervisor.Supervisor` owns them for all of them.
"""
from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from thor_wbc.references import TaskReferences

if TYPE_CHECKING:
    from thor_wbc.behavior.config import BehaviorConfig
    from thor_wbc.planning.session import Plan, ReplanRequest

Vector = NDArray[np.float64]


class Phase(enum.Enum):
    """Base of a behaviour's state enum: values are labels, ``{side}`` filled in by :meth:`label`."""

    def label(self, side: str) -> str:
        """The ``BehaviorStatus.state`` string, e.g. ``swing_left``."""
        return self.value.format(side=side)


class Outcome(enum.Enum):
    """Result of one :meth:`Behavior.step`."""

    RUNNING = "running"
    SUCCEEDED = "succeeded"     # done: the supervisor hands over to the stand behaviour
    FAILED = "failed"           # the supervisor goes to safe mode with the behaviour's message


@dataclass
class BehaviorInput:
    """What a behaviour reads each tick (all from the state estimate; world frame, SI).

    Attributes:
        t: time [s]; valid: the estimate is usable.
        dcm: (3,) ξ [m]; com: (3,) CoM x [m] (None: not estimated); support_height: z of the support [m].
        foot_normal_force: (2,) left, right sole normal force [N] (F/T sensors).
        contact_positions: (8, 3) sole corners of :data:`~thor_wbc.estimation.CONTACT_NAMES` [m].
        pelvis_quat: (4,) x y z w; joint_position: (30,) [rad]; pelvis_position: (3,) [m] (None: not given).
        reason: why the estimate is not valid ("" when it is).
    """

    t: float
    valid: bool
    dcm: Vector
    support_height: float
    foot_normal_force: Vector
    contact_positions: Vector
    pelvis_quat: Vector
    joint_position: Vector
    com: Vector | None = None
    pelvis_position: Vector | None = None
    reason: str = ""

    @classmethod
    def from_estimate(cls, est, t: float | None = None) -> "BehaviorInput":
        """View of a :class:`~thor_wbc.estimation.StateEstimate` (arrays are not copied)."""
        return cls(est.stamp_ns * 1e-9 if t is None else float(t), bool(est.valid), est.dcm,
                   float(est.support_height), est.foot_normal_force, est.contact_positions,
                   est.pelvis_quat, est.joint_position, est.com, est.pelvis_position,
                   "" if est.valid else str(getattr(est, "reason", "")))


@dataclass(frozen=True)
class WalkProgress:
    """Where a walk stands: step ``step_index`` (1-based, 0: none) of ``step_count``, and what is
    left to the goal (stance-centre distance [m], yaw [rad])."""

    step_index: int = 0
    step_count: int = 0
    distance_left: float = 0.0
    yaw_left: float = 0.0
    plan_id: int = 0


@dataclass(frozen=True)
class BehaviorStatus:
    """``thor_msgs/BehaviorStatus`` content."""

    behavior: str
    state: str
    time_in_state: float
    ok: bool
    message: str
    progress: WalkProgress = WalkProgress()


@dataclass(frozen=True)
class RequestResult:
    """``SetBehavior`` response: accepted, and why not / what will happen."""

    accepted: bool
    reason: str


class ReferenceBoard:
    """The one :class:`TaskReferences` in force, shared by the behaviours (a new immutable object
    with the next revision on every change)."""

    def __init__(self) -> None:
        self.refs: TaskReferences | None = None

    def set(self, refs: TaskReferences) -> TaskReferences:
        """Replace the references (the revision continues from the old ones)."""
        revision = self.refs.revision + 1 if self.refs is not None else max(refs.revision, 1)
        self.refs = replace(refs, revision=revision)
        return self.refs

    def publish(self, **changes) -> TaskReferences:
        """The current references with ``changes`` (field=value), next revision."""
        self.refs = replace(self.refs, revision=self.refs.revision + 1, **changes)
        return self.refs


class Behavior(ABC):
    """One behaviour; see the module docstring. Subclasses set :attr:`name` and :attr:`requests`.

    Args:
        config: the behaviour parameters.
        board: the shared references.
    """

    name = "behavior"
    requests: tuple[str, ...] = ()
    """The ``SetBehavior`` names this behaviour handles while it is active."""

    def __init__(self, config: "BehaviorConfig", board: ReferenceBoard) -> None:
        self.config = config
        self.board = board
        self.message = "not started"
        self.entered = 0.0
        self.t = 0.0

    @property
    def refs(self) -> TaskReferences:
        return self.board.refs

    @property
    @abstractmethod
    def state(self) -> str:
        """The state label of ``BehaviorStatus.state``."""

    @abstractmethod
    def start(self, inp: BehaviorInput) -> None:
        """Take over from the current references (or make the first ones) at ``inp``."""

    @abstractmethod
    def step(self, inp: BehaviorInput) -> Outcome:
        """Advance by one state sample."""

    def request(self, name: str) -> RequestResult:
        """An operator request of :attr:`requests` (nothing changes when it is rejected)."""
        return RequestResult(False, f"{self.name} does not handle {name!r}")

    @property
    def settled(self) -> bool:
        """Standing still (ends a run of capture steps for the step budget)."""
        return False

    @property
    def progress(self) -> WalkProgress:
        return WalkProgress()

    # plans (behaviours that walk a footstep plan)
    def take_replan_requests(self) -> list["ReplanRequest"]:
        """Replan requests made since the last call (sent to the planner)."""
        return []

    @property
    def awaiting_plan(self) -> bool:
        """A replan was requested and its plan has not arrived yet."""
        return False

    def on_plan(self, plan: "Plan") -> None:
        """A plan that answers one of this behaviour's requests."""

    def _enter(self, message: str) -> None:
        self.entered, self.message = self.t, message
