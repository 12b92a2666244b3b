"""Controller settings read from ``params/wbc_controller.yaml`` (section ``wbc_controller``).

The QP's own settings (weights, solver) are read by :class:`thor_wbc.wbc.WbcConfig`; this
module reads the groups the controller core adds: ``dt``, ``dcm_tracker``, ``pelvis``,
``swing_foot``, ``joints``, ``output_filters``, ``command``, ``fallback``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from thor_wbc.drives.bank import DriveConfigError, per_joint
from thor_wbc.dynamics.dcm import DCMTrackerGains
from thor_wbc.params import ParamDoc, doc, field_docs, load_params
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
    """Everything the controller core needs besides the QP; the meaning, unit and range of each
    parameter is in :data:`PARAM_DOCS` (field metadata where one field holds one parameter).

    Attributes:
        dcm: mapping for :meth:`thor_wbc.dynamics.dcm.DCMTrackerGains.from_params`.
        pelvis: gains of the pelvis orientation (Eq. 22 angular, Table 2).
        swing_frames: {"left": frame, "right": frame} of the swing-foot task.
        swing_linear, swing_angular: gains of Eq. (22) for the swing foot.
        hand_frames: {"left": frame, "right": frame} of the hand tasks (palm sites).
        hand_linear, hand_angular: gains of Eq. (22) for a hand with a Cartesian target (Sec. 6.4).
        joint_kp, joint_kd: {"waist"|"arms"|"neck": gain} of Eq. (21) [1/s², 1/s].
        damping: (n,) b_q of the command per joint [Nm s/rad]; stiffness: (n,) k_q [Nm/rad].
        contact_inset: (along, across) the foot [m]: virtual contact points inside the sole corners.
    """

    dt: float = field(metadata=doc("control period (sim_bridge control_rate_hz: 500 Hz)", "s", gt=0))
    dcm: dict[str, Any]
    pelvis_frame: str = field(metadata=doc("frame of the pelvis orientation task", "string", name="pelvis.frame"))
    pelvis: PIDGains
    swing_frames: dict[str, str]
    swing_linear: PIDGains
    swing_angular: PIDGains
    hand_frames: dict[str, str]
    hand_linear: PIDGains
    hand_angular: PIDGains
    joint_kp: dict[str, float]
    joint_kd: dict[str, float]
    notch_hz: float = field(metadata=doc(
        "ω_n / 2π of the notch Eq. (23) on τ_a (paper: 20 Hz)", "Hz", gt=0, name="output_filters.torque_notch_hz"))
    notch_q: float = field(metadata=doc(
        "Q of the notch Eq. (23) (paper: 10)", "-", gt=0, name="output_filters.torque_notch_q"))
    leak_lower: float = field(metadata=doc(
        "leaking rate α of Eq. (24) for the SEA (leg) joints (paper: 75)", "1/s", ge=0,
        name="output_filters.leak_rate_lower_body"))
    leak_upper: float = field(metadata=doc(
        "leaking rate α of Eq. (24) for the stiff (upper-body) joints (paper: 0)", "1/s", ge=0,
        name="output_filters.leak_rate_upper_body"))
    damping: np.ndarray
    stiffness: np.ndarray = field(metadata=doc(
        "joint stiffness k_q sent with every command, its position setpoint the estimated joint position; "
        "0: position loop off (Sec. 5.1)", "N m/rad", ge=0, name="command.stiffness"))
    hold_ticks: int = field(metadata=doc(
        "a tick whose QP is not OK (after the exact re-solve) repeats the last good command for at most this "
        "many ticks, then the drives' safe damping (MODE_DAMPING) until a tick solves again", "-", ge=0,
        name="fallback.hold_ticks"))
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
            hd = p["hands"]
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
            hand_lin = PIDGains(_axes(hd, "kp_linear", "hands"), _axes(hd, "ki_linear", "hands"),
                                _axes(hd, "kd_linear", "hands"), _axes(hd, "integral_limit_linear", "hands"))
            hand_ang = PIDGains(_axes(hd, "kp_angular", "hands"), _axes(hd, "ki_angular", "hands"),
                                _axes(hd, "kd_angular", "hands"), _axes(hd, "integral_limit_angular", "hands"))
            try:
                damping = per_joint(dict(cmd["damping"]), JOINT_NAMES, "command damping")
            except DriveConfigError as exc:
                raise ControllerConfigError(f"wbc_controller.command.damping: {exc}") from None
            stiffness = np.broadcast_to(np.asarray(cmd["stiffness"], dtype=float), (len(JOINT_NAMES),)).copy()
            cfg = cls(
                dt=dt, dcm=dcm, pelvis_frame=str(pel["frame"]), pelvis=pelvis,
                swing_frames={"left": str(sw["frames"]["left"]), "right": str(sw["frames"]["right"])},
                swing_linear=lin, swing_angular=ang,
                hand_frames={"left": str(hd["frames"]["left"]), "right": str(hd["frames"]["right"])},
                hand_linear=hand_lin, hand_angular=hand_ang,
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


def _pid_docs(prefix: str, suffix: str, task: str, k: str, b: str, unit: str, paper: tuple[str, str, str]) -> dict:
    return {
        f"{prefix}kp{suffix}": ParamDoc(f"{k} of Eq. (22), {task}, per axis (Table 2 P: {paper[0]})", "1/s²", ge=0),
        f"{prefix}ki{suffix}": ParamDoc(f"integral gain, {task}, per axis (Table 2 I: {paper[1]})", "1/s³", ge=0),
        f"{prefix}kd{suffix}": ParamDoc(f"{b} of Eq. (22), {task}, per axis (Table 2 D: {paper[2]})", "1/s", ge=0),
        f"{prefix}integral_limit{suffix}": ParamDoc(f"anti-windup bound on |∫e dt| per axis, {task}", unit, ge=0),
    }


PARAM_DOCS: dict[str, ParamDoc] = {
    **field_docs(ControllerConfig),
    **field_docs(DCMTrackerGains, "dcm_tracker."),
    **_pid_docs("pelvis.", "", "pelvis orientation", "K_R", "B_R", "rad s", ("70, 70, 30", "50, 50, 30", "30, 30, 15")),
    **_pid_docs("swing_foot.", "_linear", "swing-foot position", "K_r", "B_r", "m s",
                ("150, 150, 200", "100, 100, 100", "20, 20, 20")),
    **_pid_docs("swing_foot.", "_angular", "swing-foot orientation", "K_R", "B_R", "rad s",
                ("100, 100, 100", "100, 100, 100", "10, 10, 20")),
    **_pid_docs("hands.", "_linear", "hand position (Sec. 6.4: not in Table 2)", "K_r", "B_r", "m s", ("-", "-", "-")),
    **_pid_docs("hands.", "_angular", "hand orientation (Sec. 6.4: not in Table 2)", "K_R", "B_R", "rad s",
                ("-", "-", "-")),
    "hands.frames.left": ParamDoc("frame of the left hand task (palm site)", "string"),
    "hands.frames.right": ParamDoc("frame of the right hand task (palm site)", "string"),
    "qp.weights.hand_linear": ParamDoc(
        "weight per axis of a hand's acceleration while it has a Cartesian target (Sec. 6.4: large upper-body "
        "weights for accurate aiming; not in Table 2)", "s⁴/m²", ge=0),
    "qp.weights.hand_angular": ParamDoc(
        "weight per axis of a hand's angular acceleration while it has a Cartesian target", "s⁴/rad²", ge=0),
    "swing_foot.frames.left": ParamDoc("frame of the left swing-foot task", "string"),
    "swing_foot.frames.right": ParamDoc("frame of the right swing-foot task", "string"),
    "command.damping.*": ParamDoc(
        "joint damping b_q sent per joint, looked up by the joint name without l_/r_, whole then its first "
        "word (as params/drives.yaml): applied by the ideal drive path as b_q (q̇* − q̇); the SEA drives "
        "ignore it (Eq. 27 with their own b_ℓ)", "N m s/rad", ge=0),
    "contact_points.inset_along": ParamDoc(
        "QP contact points = sole corners moved this far inwards along the foot (virtual toe and heel "
        "contacts, Sec. 6.1): CoP margin to the toe and heel edges", "m", ge=0, lt=0.1),
    "contact_points.inset_across": ParamDoc(
        "QP contact points moved this far inwards across the foot: CoP margin to the inner and outer edges",
        "m", ge=0, lt=0.05),
    "qp.weights.swing_foot_hover_linear": ParamDoc(
        "weight per axis of the swing-foot acceleration while its reference is at rest in the air (standing "
        "on one foot) instead of qp.weights.swing_foot_linear (not in Table 2)", "s⁴/m²", ge=0),
    "qp.weights.swing_foot_hover_angular": ParamDoc(
        "weight per axis of the swing-foot angular acceleration while its reference is at rest in the air, "
        "instead of qp.weights.swing_foot_angular (not in Table 2)", "s⁴/rad²", ge=0),
}
"""Description, unit and range of every parameter the controller core reads besides the QP's."""
for _group, (_joints, _kp, _kd) in {"waist": ("waist", "Table 2: 40", "Table 2: 20"),
                                    "arms": ("arm", "Table 2: 15", "Table 2: 10"),
                                    "neck": ("neck", "not in Table 2: like the arms", "like the arms")}.items():
    PARAM_DOCS[f"joints.{_group}.kp"] = ParamDoc(f"k_q of Eq. (21) for the {_joints} joints ({_kp})", "1/s²", ge=0)
    PARAM_DOCS[f"joints.{_group}.kd"] = ParamDoc(f"b_q of Eq. (21) for the {_joints} joints ({_kd})", "1/s", ge=0)
