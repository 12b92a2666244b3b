"""Behaviour settings read from ``params/behavior.yaml`` (section ``behavior``): the stand
behaviour's timings and thresholds, its ``capture`` block and the walk behaviour's ``walk`` block."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

from thor_wbc.behavior.capture import CaptureConfig
from thor_wbc.params import load_params


class BehaviorConfigError(ValueError):
    """A behaviour parameter is missing, not finite or out of range."""


@dataclass(frozen=True)
class WalkConfig:
    """Walk-behaviour settings (meanings: the ``walk`` block of ``params/behavior.yaml``).

    Attributes:
        walk_on_plan: start walking when the planner publishes a plan for a new goal.
        touchdown_min_fraction: heel strike accepted only after this fraction of the single support.
        swing_horizontal_fraction: the swing foot's horizontal move ends at this fraction of the
            single support; it then comes down over its target.
        adjust_dcm_error: |ξ − ξ_r| during single support above which the landing point is moved [m].
        adjust_gain: share of the predicted DCM offset at touchdown added to the landing point.
        adjust_cop_forward, adjust_cop_lateral: the part of the DCM error (stance-sole frame) that
            the stance foot's CoP can take back (eq. 19) and that therefore moves no landing point [m].
        adjust_min_time_left: no adjustment when the swing lands in less than this [s].
        max_adjustment: largest move of a landing point from its plan [m].
        adjust_forward, adjust_backward: the moved landing point stays at most this far ahead of /
            behind the stance sole [m]; adjust_min_width, adjust_max_width: between these beside it [m]
            (the region the planner can continue a walk from).
        toe_off: the reactive toe-off of Sec. 4.2 is enabled.
        toe_off_min_fraction: toe-off only after this fraction of the double support.
        knee_soft_limit, ankle_soft_limit: the trailing leg's knee pitch below / ankle pitch below
            these in double support starts toe-off [rad].
        toe_pitch_limit: the pivoting foot is kept from pitching further than this [rad].
    """

    walk_on_plan: bool
    touchdown_min_fraction: float
    swing_horizontal_fraction: float
    adjust_dcm_error: float
    adjust_gain: float
    adjust_cop_forward: float
    adjust_cop_lateral: float
    adjust_min_time_left: float
    max_adjustment: float
    adjust_forward: float
    adjust_backward: float
    adjust_min_width: float
    adjust_max_width: float
    toe_off: bool
    toe_off_min_fraction: float
    knee_soft_limit: float
    ankle_soft_limit: float
    toe_pitch_limit: float


@dataclass(frozen=True)
class BehaviorConfig:
    """Timings and thresholds of the stand behaviour (meanings: ``params/behavior.yaml``).

    Attributes:
        com_height: DCM height above the support [m]; 0 keeps the height measured at start.
        weight_shift_duration, settle_duration, settle_timeout: DCM moves and settling [s].
        stance_offset_x, stance_offset_y: DCM target on the stance sole (forward, inward) [m].
        lift_duration, lower_duration: swing-foot moves [s]; hover_height, touchdown_depth [m].
        touchdown_force: sole normal force of a touchdown [N];
        touchdown_min_fraction: fraction of ``lower_duration`` before touchdown is accepted;
        touchdown_timeout: time after the lowering without touchdown before going safe [s].
        late_touchdown_speed, late_touchdown_depth: a swing foot that has reached its target
            without touchdown is lowered further at this speed [m/s], by at most this much [m].
        max_dcm_error: largest |ξ − ξ_r| for a support switch [m].
        invalid_estimate_ticks: consecutive invalid estimates before going safe.
        recover_max_tilt: largest pelvis tilt [rad] at which ``stand_double`` leaves safe mode.
        capture: capture-step settings (``capture`` block).
        walk: walk-behaviour settings (``walk`` block).
    """

    com_height: float
    weight_shift_duration: float
    settle_duration: float
    settle_timeout: float
    stance_offset_x: float
    stance_offset_y: float
    lift_duration: float
    hover_height: float
    lower_duration: float
    touchdown_depth: float
    touchdown_force: float
    touchdown_min_fraction: float
    touchdown_timeout: float
    late_touchdown_speed: float
    late_touchdown_depth: float
    max_dcm_error: float
    invalid_estimate_ticks: int
    recover_max_tilt: float
    capture: CaptureConfig
    walk: WalkConfig

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None = None,
                    path: str | Path | None = None) -> "BehaviorConfig":
        """Build from the ``behavior`` parameters (loaded from ``path`` if not given).

        Raises:
            BehaviorConfigError: missing, non-finite or out-of-range values.
        """
        p = dict(params if params is not None else load_params("behavior", path))
        try:
            offset = [float(v) for v in p.pop("stance_offset")]
            if len(offset) != 2:
                raise BehaviorConfigError(f"behavior.stance_offset must have 2 entries, got {offset}")
            c = dict(p.pop("capture"))
            switches = {name: bool(c.pop(name)) for name in ("in_single_support", "in_double_support")}
            capture = CaptureConfig(**switches, **{f.name: (int if f.name == "max_steps" else float)(c[f.name])
                                                   for f in fields(CaptureConfig) if f.name not in switches})
            w = dict(p.pop("walk"))
            flags = {name: bool(w.pop(name)) for name in ("walk_on_plan", "toe_off")}
            walk = WalkConfig(**flags, **{f.name: float(w[f.name]) for f in fields(WalkConfig) if f.name not in flags})
            values = {f.name: p[f.name] for f in fields(cls)
                      if not f.name.startswith("stance_offset") and f.name not in ("capture", "walk")}
        except KeyError as exc:
            raise BehaviorConfigError(f"behavior params: missing key {exc}") from None
        cfg = cls(stance_offset_x=offset[0], stance_offset_y=offset[1], capture=capture, walk=walk,
                  **{k: (int(v) if k == "invalid_estimate_ticks" else float(v)) for k, v in values.items()})
        cfg._validate()
        return cfg

    def _validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name not in ("capture", "walk") and not math.isfinite(v):
                raise BehaviorConfigError(f"behavior.{f.name} must be finite, got {v}")
        positive = ("weight_shift_duration", "lift_duration", "lower_duration", "touchdown_force",
                    "max_dcm_error", "hover_height", "settle_timeout", "touchdown_timeout", "recover_max_tilt",
                    "late_touchdown_speed")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise BehaviorConfigError(f"behavior.{name} must be > 0, got {getattr(self, name)}")
        for name in ("com_height", "settle_duration", "touchdown_depth", "late_touchdown_depth"):
            if getattr(self, name) < 0.0:
                raise BehaviorConfigError(f"behavior.{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.touchdown_min_fraction <= 1.0:
            raise BehaviorConfigError(f"behavior.touchdown_min_fraction must be in [0, 1], got "
                                      f"{self.touchdown_min_fraction}")
        if self.invalid_estimate_ticks < 1:
            raise BehaviorConfigError("behavior.invalid_estimate_ticks must be >= 1")
        c = self.capture
        for f in fields(c):
            v = getattr(c, f.name)
            if not isinstance(v, bool) and not (math.isfinite(v) and v >= 0.0):
                raise BehaviorConfigError(f"behavior.capture.{f.name} must be finite and >= 0, got {v}")
        for name in ("swing_duration", "reach"):
            if getattr(c, name) <= 0.0:
                raise BehaviorConfigError(f"behavior.capture.{name} must be > 0, got {getattr(c, name)}")
        if not 0.0 < c.lift_fraction < 1.0:
            raise BehaviorConfigError(f"behavior.capture.lift_fraction must be in (0, 1), got {c.lift_fraction}")
        if c.max_steps < 1:
            raise BehaviorConfigError(f"behavior.capture.max_steps must be >= 1, got {c.max_steps}")
        if c.touchdown_fraction > 1.0:
            raise BehaviorConfigError(f"behavior.capture.touchdown_fraction must be in [0, 1], got "
                                      f"{c.touchdown_fraction}")
        w = self.walk
        for f in fields(w):
            v = getattr(w, f.name)
            if not isinstance(v, bool) and not math.isfinite(v):
                raise BehaviorConfigError(f"behavior.walk.{f.name} must be finite, got {v}")
        if not 0.0 < w.swing_horizontal_fraction <= 1.0:
            raise BehaviorConfigError(f"behavior.walk.swing_horizontal_fraction must be in (0, 1], got "
                                      f"{w.swing_horizontal_fraction}")
        for name in ("touchdown_min_fraction", "adjust_gain", "toe_off_min_fraction"):
            if not 0.0 <= getattr(w, name) <= 1.0:
                raise BehaviorConfigError(f"behavior.walk.{name} must be in [0, 1], got {getattr(w, name)}")
        if not 0.0 < w.adjust_min_width <= w.adjust_max_width:
            raise BehaviorConfigError("behavior.walk: need 0 < adjust_min_width <= adjust_max_width")
        for name in ("adjust_dcm_error", "adjust_min_time_left", "max_adjustment", "toe_pitch_limit",
                     "adjust_forward", "adjust_backward", "adjust_cop_forward", "adjust_cop_lateral"):
            if getattr(w, name) < 0.0:
                raise BehaviorConfigError(f"behavior.walk.{name} must be >= 0, got {getattr(w, name)}")
        if self.late_touchdown_depth / self.late_touchdown_speed * 1.875 > self.touchdown_timeout:
            raise BehaviorConfigError("behavior: lowering late_touchdown_depth at late_touchdown_speed must end "
                                      "within touchdown_timeout")
