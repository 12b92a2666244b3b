"""The stack's standard task set with the weights of Table 2 (``params/wbc_controller.yaml``)."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from thor_wbc.params import ParamDoc, load_params
from thor_wbc.wbc.config import WbcConfig
from thor_wbc.wbc.errors import WbcInputError
from thor_wbc.wbc.qp import WholeBodyQP
from thor_wbc.wbc.tasks import FrameAccelerationTask, JointAccelerationTask, MomentumRateTask, Task

JOINT_GROUPS: dict[str, tuple[str, ...]] = {
    "arms": ("shoulder", "elbow", "wrist"),
    "waist": ("waist",),
    "neck": ("neck",),
}
"""Joint-acceleration tasks by joint-name fragment (one task per group, Table 2)."""

WEIGHT_DOCS: dict[str, ParamDoc] = {
    "qp.weights.linear_momentum": ParamDoc(
        "weight per axis of the linear momentum rate l̇ (Table 2 l: 10)", "1/N²", ge=0),
    "qp.weights.angular_momentum": ParamDoc(
        "weight per axis of the angular momentum rate k̇ (Table 2 k: 1)", "1/(N m)²", ge=0),
    "qp.weights.arms": ParamDoc("weight of the arm joint accelerations q̈_arms (Table 2: 6)", "s⁴/rad²", ge=0),
    "qp.weights.waist": ParamDoc("weight of the waist joint accelerations q̈_waist (Table 2: 100)", "s⁴/rad²", ge=0),
    "qp.weights.neck": ParamDoc("weight of the neck joint accelerations (not in Table 2: like the arms)",
                                "s⁴/rad²", ge=0),
    "qp.weights.swing_foot_linear": ParamDoc(
        "weight per axis of the swing-foot acceleration r̈ while its reference moves or presses it down "
        "(Table 2 r̈_swing foot: 1000)", "s⁴/m²", ge=0),
    "qp.weights.swing_foot_angular": ParamDoc(
        "weight per axis of the swing-foot angular acceleration ω̇ while its reference moves or presses it down "
        "(Table 2 ω̇_swing foot: 1000)",
        "s⁴/rad²", ge=0),
    "qp.weights.pelvis_linear": ParamDoc(
        "weight per axis of the pelvis linear acceleration (Table 2 has only the angular pelvis task)",
        "s⁴/m²", ge=0),
    "qp.weights.pelvis_angular": ParamDoc(
        "weight per axis of the pelvis angular acceleration ω̇_pelvis (Table 2: 30)", "s⁴/rad²", ge=0),
}
"""The task weights :func:`default_tasks` reads (the diagonal of Q_b of Eq. (12): the cost is Σ w e²
in the task's units)."""


def joint_indices(joint_names: Sequence[str], fragments: Sequence[str]) -> list[int]:
    """Indices of the actuated joints whose name contains any of ``fragments``."""
    idx = [i for i, name in enumerate(joint_names) if any(f in name for f in fragments)]
    if not idx:
        raise WbcInputError(f"no joint matches {fragments} in {joint_names}")
    return idx


def default_tasks(dyn, params: dict[str, Any], swing_feet: Sequence[str] = (),
                  pelvis: str = "pelvis", hands: Sequence[str] = ()) -> list[Task]:
    """Momentum rate, joint groups (arms, waist, neck), pelvis and optional swing-foot tasks.

    Args:
        dyn: robot dynamics (for joint names, frames and nv).
        params: ``wbc_controller`` parameters.
        swing_feet: frames that get a 6-row swing-foot acceleration task (named
            ``swing[<frame>]``), e.g. ``("l_sole_center",)`` in right single support.
        pelvis: pelvis frame for the pelvis task (named ``pelvis``).
        hands: frames that get a 6-row hand acceleration task (named ``hand[<frame>]``, weights
            ``qp.weights.hand_*``).
    """
    w = params["qp"]["weights"]
    tasks: list[Task] = [MomentumRateTask(np.r_[w["linear_momentum"], w["angular_momentum"]])]
    for group, fragments in JOINT_GROUPS.items():
        idx = joint_indices(dyn.joint_names, fragments)
        tasks.append(JointAccelerationTask(idx, float(w[group]), dyn.nv, name=group))
    tasks.append(FrameAccelerationTask(pelvis, np.r_[w["pelvis_linear"], w["pelvis_angular"]],
                                       name="pelvis"))
    for frame in swing_feet:
        tasks.append(FrameAccelerationTask(
            frame, np.r_[w["swing_foot_linear"], w["swing_foot_angular"]], name=f"swing[{frame}]"))
    for frame in hands:
        tasks.append(FrameAccelerationTask(frame, np.r_[w["hand_linear"], w["hand_angular"]], name=f"hand[{frame}]"))
    return tasks


def build_qp(dyn, path: str | Path | None = None, backend: str | None = None,
             swing_feet: Sequence[str] = ()) -> WholeBodyQP:
    """A :class:`WholeBodyQP` with :func:`default_tasks` and the parameters of ``path``."""
    params = load_params("wbc_controller", path)
    return WholeBodyQP(dyn, WbcConfig.from_params(params), default_tasks(dyn, params, swing_feet),
                       backend=backend)
