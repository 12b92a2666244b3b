"""External pushes: a world-frame force held for a duration at a point of a body.

MuJoCo's ``xfrc_applied`` is a wrench at the body's centre of mass, so a force ``F`` at the
point ``p`` becomes ``[F, (p - c) x F]`` with ``c`` the CoM (``xipos``), recomputed at every
physics step while the body moves. The duration is rounded to whole physics steps; the
impulse actually delivered is ``F * steps * dt`` (:attr:`Push.impulse`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim_bridge.errors import SimRequestError
from thor_wbc.params import doc


@dataclass
class Push:
    """An accepted push.

    Attributes:
        body_id: MuJoCo body.
        point: (3,) application point in the body frame [m].
        force: (3,) force in the world frame [N].
        steps_left: physics steps it still acts.
        impulse: (3,) F * steps * dt [N s].
        delay_steps: physics steps before it starts (a push scheduled for a later sim time).
    """

    body_id: int
    point: NDArray[np.float64]
    force: NDArray[np.float64]
    steps_left: int
    impulse: NDArray[np.float64]
    delay_steps: int = 0


@dataclass(frozen=True)
class PushLimits:
    """Largest accepted push request (params ``push``); each field's doc is its metadata."""

    max_force: float = field(metadata=doc("largest accepted push force |F|", "N", ge=0))
    max_duration: float = field(metadata=doc("longest accepted push duration", "s", ge=0))
    max_offset: float = field(metadata=doc(
        "largest accepted distance of the application point from the body origin", "m", ge=0))


def _vector(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,):
        raise SimRequestError(f"{name} must have 3 components, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SimRequestError(f"{name} must be finite, got {arr.tolist()}")
    return arr


class PushQueue:
    """The pushes acting now; :meth:`apply` is called before every physics step."""

    def __init__(self, model: mujoco.MjModel, limits: PushLimits) -> None:
        self.model = model
        self.limits = limits
        self.active: list[Push] = []
        self._offset = np.zeros(3)

    def request(self, body: str, point: ArrayLike, force: ArrayLike, duration: float, delay: float = 0.0) -> Push:
        """Validate and queue a push; it starts with the next physics step, or ``delay`` [s] later
        (rounded up to whole physics steps).

        Raises:
            SimRequestError: unknown body, non-finite values, duration <= 0 or above the limit,
                force or offset above the limits.
        """
        try:
            body_id = self.model.body(body).id
        except KeyError:
            raise SimRequestError(f"unknown body '{body}'") from None
        if body_id == 0:
            raise SimRequestError("cannot push the world body")
        p, f = _vector("point", point), _vector("force", force)
        duration = float(duration)
        lim = self.limits
        if not math.isfinite(duration) or duration <= 0.0:
            raise SimRequestError(f"duration must be a positive finite number of seconds, got {duration}")
        if duration > lim.max_duration:
            raise SimRequestError(f"duration {duration:g} s exceeds the limit {lim.max_duration:g} s")
        if np.linalg.norm(f) > lim.max_force:
            raise SimRequestError(f"|force| {np.linalg.norm(f):.4g} N exceeds the limit {lim.max_force:g} N")
        if np.linalg.norm(p) > lim.max_offset:
            raise SimRequestError(f"point offset {np.linalg.norm(p):.4g} m exceeds the limit {lim.max_offset:g} m")
        dt = self.model.opt.timestep
        steps = max(1, round(duration / dt))
        if not math.isfinite(delay) or delay < 0.0:
            raise SimRequestError(f"the push start must not be in the past (delay {delay:g} s)")
        push = Push(body_id, p, f, steps, f * steps * dt, math.ceil(delay / dt - 1e-6))
        self.active.append(push)
        return push

    def clear(self, data: mujoco.MjData) -> None:
        self.active.clear()
        data.xfrc_applied[:] = 0.0

    def apply(self, data: mujoco.MjData) -> None:
        """Write the wrenches of the active pushes for the coming physics step."""
        if not self.active:
            return
        data.xfrc_applied[:] = 0.0
        for push in self.active:
            if push.delay_steps > 0:
                push.delay_steps -= 1
                continue
            b = push.body_id
            # world point minus body CoM: R p + x_body - c_body
            np.matmul(data.xmat[b].reshape(3, 3), push.point, out=self._offset)
            self._offset += data.xpos[b]
            self._offset -= data.xipos[b]
            o, f = self._offset, push.force
            data.xfrc_applied[b, :3] += f
            data.xfrc_applied[b, 3] += o[1] * f[2] - o[2] * f[1]
            data.xfrc_applied[b, 4] += o[2] * f[0] - o[0] * f[2]
            data.xfrc_applied[b, 5] += o[0] * f[1] - o[1] * f[0]
            push.steps_left -= 1
        self.active = [p for p in self.active if p.steps_left > 0]

    def after_step(self, data: mujoco.MjData) -> None:
        """Remove the wrench of pushes that ended with the step just taken."""
        if not self.active and data.xfrc_applied.any():
            data.xfrc_applied[:] = 0.0
