"""Behaviour settings read from ``params/behavior.yaml`` (section ``behavior``): the stand
behaviour's timings and thresholds, its ``capture`` block and the walk behaviour's ``walk`` block."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

from thor_wbc.behavior.capture import CaptureConfig
from thor_wbc.params import ParamDoc, doc, field_docs, load_params


class BehaviorConfigError(ValueError):
    """A behaviour parameter is missing, not finite or out of range."""


@dataclass(frozen=True)
class HandConfig:
    """Hand-target settings (the ``hands`` block of ``params/behavior.yaml``)."""

    max_speed: float = field(metadata=doc("peak palm speed on the way to a new target", "m/s", gt=0))
    max_angular_speed: float = field(metadata=doc("peak palm angular speed on the way to a new target", "rad/s", gt=0))
    min_duration: float = field(metadata=doc("shortest move to a new target", "s", gt=0))
    workspace: tuple[float, ...] = field(metadata=doc(
        "x_min, x_max, y_min, y_max, z_min, z_max of accepted targets relative to the pelvis, in its heading "
        "frame (x forward, z up)", "m"))


@dataclass(frozen=True)
class WalkConfig:
    """Walk-behaviour settings (the ``walk`` block of ``params/behavior.yaml``); each field's
    meaning, unit and range is its :func:`~thor_wbc.params.doc` metadata (docs/parameters.md)."""

    walk_on_plan: bool = field(metadata=doc(
        "a plan for a new goal (/goal_pose -> planner) starts the walk from standing", "bool"))
    touchdown_min_fraction: float = field(metadata=doc(
        "heel strike (sole F/T load) is accepted only after this fraction of the single support", "-", ge=0, le=1))
    swing_horizontal_fraction: float = field(metadata=doc(
        "the swing foot's horizontal move ends at this fraction of the single support; it then comes "
        "down over its target", "-", gt=0, le=1))
    adjust_dcm_error: float = field(metadata=doc(
        "|ξ − ξ_r| in single support above this moves the landing point", "m", ge=0))
    adjust_gain: float = field(metadata=doc(
        "share of the predicted DCM offset at touchdown added to the landing point", "-", ge=0, le=1))
    adjust_cop_forward: float = field(metadata=doc(
        "part of the DCM error along the stance sole that its CoP takes back (Eq. 19) and that moves no "
        "landing point (sole half-length 0.125 m)", "m", ge=0))
    adjust_cop_lateral: float = field(metadata=doc(
        "part of the DCM error across the stance sole that its CoP takes back and that moves no landing point "
        "(sole half-width 0.0625 m)", "m", ge=0))
    adjust_min_time_left: float = field(metadata=doc(
        "no adjustment when the swing foot lands in less than this", "s", ge=0))
    max_adjustment: float = field(metadata=doc("largest move of a landing point from its plan", "m", ge=0))
    adjust_forward: float = field(metadata=doc(
        "a moved landing point stays at most this far ahead of the stance sole", "m", ge=0))
    adjust_backward: float = field(metadata=doc(
        "a moved landing point stays at most this far behind the stance sole", "m", ge=0))
    adjust_min_width: float = field(metadata=doc(
        "smallest lateral distance of a moved landing point from the stance sole (the planner's step "
        "limits, so it can continue the walk); at most adjust_max_width", "m", gt=0))
    adjust_max_width: float = field(metadata=doc(
        "largest lateral distance of a moved landing point from the stance sole", "m", gt=0))
    toe_off: bool = field(metadata=doc(
        "reactive toe-off (Sec. 4.2) of the trailing foot in double support", "bool"))
    toe_off_min_fraction: float = field(metadata=doc(
        "toe-off not before this fraction of the double support (before, the trailing heel carries the "
        "weight)", "-", ge=0, le=1))
    knee_soft_limit: float = field(metadata=doc(
        "trailing knee pitch below this in double support starts toe-off (the knee's limit is 0: straight)",
        "rad"))
    ankle_soft_limit: float = field(metadata=doc(
        "trailing ankle pitch below this in double support starts toe-off (the ankle's limit is -0.35)", "rad"))
    toe_pitch_limit: float = field(metadata=doc(
        "the pivoting foot is kept from pitching further than this", "rad", ge=0))
    ground_from_stance: bool = field(metadata=doc(
        "a foothold's height and the swing sole's tilt come from the stance sole's plane, extended (the "
        "ground goes on as under the stance foot: slopes, inclines); false: the plan's height, a level sole",
        "bool"))
    max_ground_tilt: float = field(metadata=doc(
        "the swing sole is tilted at most this far to match the stance sole's plane", "rad", ge=0, le=0.5))


@dataclass(frozen=True)
class BehaviorConfig:
    """Timings and thresholds of the stand behaviour (section ``behavior``); each field's meaning,
    unit and range is its :func:`~thor_wbc.params.doc` metadata (docs/parameters.md)."""

    com_height: float = field(metadata=doc(
        "DCM height above the support; 0 keeps the height measured at start", "m", ge=0))
    weight_shift_duration: float = field(metadata=doc(
        "min-jerk DCM move between the support centre and the stance foot", "s", gt=0))
    settle_duration: float = field(metadata=doc(
        "wait after a DCM move before the contacts switch", "s", ge=0))
    settle_timeout: float = field(metadata=doc(
        "DCM not within max_dcm_error this long after settling: the shift is aborted", "s", gt=0))
    stance_offset_x: float
    stance_offset_y: float
    lift_duration: float = field(metadata=doc("min-jerk lift of the swing foot to its hover pose", "s", gt=0))
    hover_height: float = field(metadata=doc("swing-foot hover height above its ground pose", "m", gt=0))
    lower_duration: float = field(metadata=doc("min-jerk lowering of the swing foot to its ground pose", "s", gt=0))
    touchdown_depth: float = field(metadata=doc(
        "the lowering (and a walking step's landing) targets this far below the ground pose, so the foot "
        "presses on", "m", ge=0))
    touchdown_force: float = field(metadata=doc(
        "sole F/T normal force that counts as touchdown (~10 % of the weight)", "N", gt=0))
    touchdown_min_fraction: float = field(metadata=doc(
        "touchdown is accepted only after this fraction of lower_duration", "-", ge=0, le=1))
    touchdown_timeout: float = field(metadata=doc(
        "no touchdown this long after the planned touchdown: safe mode", "s", gt=0))
    late_touchdown_speed: float = field(metadata=doc(
        "a swing foot at its target without touchdown is lowered further at this peak speed", "m/s", gt=0))
    late_touchdown_depth: float = field(metadata=doc(
        "largest extra lowering of such a foot (then it waits for touchdown_timeout)", "m", ge=0))
    max_dcm_error: float = field(metadata=doc("|ξ − ξ_r| above this: support switches are rejected", "m", gt=0))
    invalid_estimate_ticks: int = field(metadata=doc(
        "consecutive invalid estimates before the behaviour goes safe", "-", ge=1))
    recover_max_tilt: float = field(metadata=doc(
        "stand_double leaves safe mode only with the pelvis tilted at most this", "rad", gt=0))
    capture: CaptureConfig
    walk: WalkConfig
    hands: HandConfig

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
            h = dict(p.pop("hands"))
            hands = HandConfig(workspace=tuple(float(v) for v in h.pop("workspace")),
                               **{f.name: float(h[f.name]) for f in fields(HandConfig) if f.name != "workspace"})
            if len(hands.workspace) != 6 or any(lo >= hi for lo, hi in zip(hands.workspace[::2], hands.workspace[1::2])):
                raise BehaviorConfigError(f"behavior.hands.workspace must be 3 (min, max) pairs, got {hands.workspace}")
            values = {f.name: p[f.name] for f in fields(cls)
                      if not f.name.startswith("stance_offset") and f.name not in ("capture", "walk", "hands")}
        except KeyError as exc:
            raise BehaviorConfigError(f"behavior params: missing key {exc}") from None
        cfg = cls(stance_offset_x=offset[0], stance_offset_y=offset[1], capture=capture, walk=walk, hands=hands,
                  **{k: (int(v) if k == "invalid_estimate_ticks" else float(v)) for k, v in values.items()})
        cfg._validate()
        return cfg

    def _validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name not in ("capture", "walk", "hands") and not math.isfinite(v):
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


PARAM_DOCS: dict[str, ParamDoc] = {
    **field_docs(BehaviorConfig),
    "stance_offset": ParamDoc("DCM target on the stance sole in the sole frame: x forward, y towards the body "
                              "(stance_offset_x, stance_offset_y)", "m"),
    **field_docs(CaptureConfig, "capture."),
    **field_docs(WalkConfig, "walk."),
    **field_docs(HandConfig, "hands."),
}
"""Description, unit and range of every parameter of section ``behavior``."""
