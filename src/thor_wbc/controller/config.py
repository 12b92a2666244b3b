"""Controller settings read from ``params/wbc_controller.yaml`` (section ``wbc_controller``).

The QP's own settings (weights, solver) are read by :class:`thor_wbc.wbc.WbcConfig`; this
module reads the groups the controller core adds: ``dt``, ``dcm_tracker``, ``pelvis``,
``swing_foot``, ``joints``, ``output_filters``, ``command``, ``fallback``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from thor_wbc.drives.bank import DriveConfigError, per_joint
from thor_wbc.params import load_params
from thor_wbc.robot import JOINT_NAMES


class ControllerConfigError(ValueError):
    """A controller parameter is missing, not finite or out of range."""


def _axes(p: Mapping[str, Any], key: str, what: str) -> np.ndarray:
    try:
        v = np.broadcast_to(np.asarray(p[key], dtype=float), (3,)).copy()
    except KeyError:
        raise ControllerConfigError(f"wbc_controller.{what}: missing key '{key}'") from None
    except ValueError:
        raise ControllerConfigError(f"wbc_controller.{what}.{key}: expected a scalar or 3 numbers") from None
    if not np.all(np.isfinite(v)) or np.any(v < 0.0):
        raise ControllerConfigError(f"wbc_controller.{what}.{key} must be finite and >= 0, got {v}")
    return v


@dataclass(frozen=True)
class PIDGains:
    """Diagonal PID gains of a 3-axis task of Eq. (22) (world axes).

    Attributes:
        kp: stiffness [1/s²]; ki: integral [1/s³]; kd: damping [1/s];
        integral_limit: anti-windup bound on |∫e dt| per axis [unit s].
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    integral_limit: np.ndarray


@dataclass(frozen=True)
class ControllerConfig:
    """Everything the controller core needs besides the QP.

    Attributes:
        dt: control period [s].
        dcm: mapping for :meth:`thor_wbc.dynamics.dcm.DCMTrackerGains.from_params`.
        pelvis_frame: frame of the pelvis orientation task.
        pelvis: gains of the pelvis orientation (Eq. 22 angular, Table 2).
        swing_frames: {"left": frame, "right": frame} of the swing-foot task.
        swing_linear, swing_angular: gains of Eq. (22) for the swing foot.
        joint_kp, joint_kd: {"waist"|"arms"|"neck": gain} of Eq. (21) [1/s², 1/s].
        notch_hz, notch_q: Eq. (23) on τ_a.
        leak_lower, leak_upper: Eq. (24) α for SEA / stiff joints [1/s].
        damping: (n,) b_q of the command per joint [Nm s/rad]; stiffness: (n,) k_q [Nm/rad].
        hold_ticks: failed ticks that repeat the last good command before safe damping.
        contact_inset: (along, across) the foot [m]: virtual contact points inside the sole corners.
    """

    dt: float
    dcm: dict[str, Any]
    pelvis_frame: str
    pelvis: PIDGains
    swing_frames: dict[str, str]
    swing_linear: PIDGains
    swing_angular: PIDGains
    joint_kp: dict[str, float]
    joint_kd: dict[str, float]
    notch_hz: float
    notch_q: float
    leak_lower: float
    leak_upper: float
    damping: np.ndarray
    stiffness: np.ndarray
    hold_ticks: int
    contact_inset: tuple[float, float] = (0.0, 0.0)

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None = None,
                    path: str | Path | None = None) -> "ControllerConfig":
        """Build from the ``wbc_controller`` parameters (loaded from ``path`` if not given).

        Raises:
            ControllerConfigError: missing or invalid values.
        """
        p = params if params is not None else load_params("wbc_controller", path)
        try:
            dt = float(p["dt"])
            dcm = dict(p["dcm_tracker"])
            dcm["dt"] = dt
            pel = p["pelvis"]
            sw = p["swing_foot"]
            joints = p["joints"]
            of = p["output_filters"]
            cmd = p["command"]
            fb = p["fallback"]
            pelvis = PIDGains(_axes(pel, "kp", "pelvis"), _axes(pel, "ki", "pelvis"),
                              _axes(pel, "kd", "pelvis"), _axes(pel, "integral_limit", "pelvis"))
            lin = PIDGains(_axes(sw, "kp_linear", "swing_foot"), _axes(sw, "ki_linear", "swing_foot"),
                           _axes(sw, "kd_linear", "swing_foot"), _axes(sw, "integral_limit_linear", "swing_foot"))
            ang = PIDGains(_axes(sw, "kp_angular", "swing_foot"), _axes(sw, "ki_angular", "swing_foot"),
                           _axes(sw, "kd_angular", "swing_foot"), _axes(sw, "integral_limit_angular", "swing_foot"))
            try:
                damping = per_joint(dict(cmd["damping"]), JOINT_NAMES, "command damping")
            except DriveConfigError as exc:
                raise ControllerConfigError(f"wbc_controller.command.damping: {exc}") from None
            stiffness = np.broadcast_to(np.asarray(cmd["stiffness"], dtype=float), (len(JOINT_NAMES),)).copy()
            cfg = cls(
                dt=dt, dcm=dcm, pelvis_frame=str(pel["frame"]), pelvis=pelvis,
                swing_frames={"left": str(sw["frames"]["left"]), "right": str(sw["frames"]["right"])},
                swing_linear=lin, swing_angular=ang,
                joint_kp={g: float(joints[g]["kp"]) for g in ("waist", "arms", "neck")},
                joint_kd={g: float(joints[g]["kd"]) for g in ("waist", "arms", "neck")},
                notch_hz=float(of["torque_notch_hz"]), notch_q=float(of["torque_notch_q"]),
                leak_lower=float(of["leak_rate_lower_body"]), leak_upper=float(of["leak_rate_upper_body"]),
                damping=damping, stiffness=stiffness, hold_ticks=int(fb["hold_ticks"]),
                contact_inset=(float(p["contact_points"]["inset_along"]), float(p["contact_points"]["inset_across"])))
        except KeyError as exc:
            raise ControllerConfigError(f"wbc_controller params: missing key {exc}") from None
        cfg._validate()
        return cfg

    def _validate(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0.0):
            raise ControllerConfigError(f"dt must be > 0, got {self.dt}")
        gains = [*self.joint_kp.values(), *self.joint_kd.values(), self.leak_lower, self.leak_upper]
        if not all(np.isfinite(g) and g >= 0.0 for g in gains):
            raise ControllerConfigError(f"joint gains and leak rates must be finite and >= 0, got {gains}")
        if not (np.all(np.isfinite(self.damping)) and np.all(self.damping >= 0.0)
                and np.all(np.isfinite(self.stiffness)) and np.all(self.stiffness >= 0.0)):
            raise ControllerConfigError("command damping/stiffness must be finite and >= 0")
        if self.hold_ticks < 0:
            raise ControllerConfigError(f"fallback.hold_ticks must be >= 0, got {self.hold_ticks}")
