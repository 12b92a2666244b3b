"""Whole-body QP settings read from ``params/wbc_controller.yaml`` (section ``qp``)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from thor_wbc.params import ParamDoc, doc, field_docs, load_params
from thor_wbc.wbc.errors import WbcInputError


@dataclass(frozen=True)
class AccuracyLimits:
    """Per-tick acceptance thresholds of a solution, in physical units (``qp.accuracy``); each
    field's meaning, unit and range is its :func:`~thor_wbc.params.doc` metadata."""

    centroidal_force: float = field(metadata=doc("largest |residual| of the force rows of Eq. (13)", "N", ge=0))
    centroidal_moment: float = field(metadata=doc("largest |residual| of the moment rows of Eq. (13)", "N m", ge=0))
    force_bound: float = field(metadata=doc("largest violation of ρ ≥ 0 (Eq. 16)", "N", ge=0))
    torque_limit: float = field(metadata=doc("largest violation of |τ| ≤ τ_max (Eq. 15)", "N m", ge=0))
    joint_limit: float = field(metadata=doc("largest violation of the q̈ bounds of Eq. (14)", "rad/s²", ge=0))
    dual_residual: float = field(metadata=doc(
        "largest relative stationarity residual ‖P x + q + Gᵀ y‖∞ / scale (optimality)", "-", ge=0))
    complementarity: float = field(metadata=doc(
        "largest relative max |y_i| · distance to its bound (optimality of the active set)", "-", ge=0))


@dataclass(frozen=True)
class WbcConfig:
    """Constants of the QP (Sec. 3) that are not tasks; each field's meaning, unit and range is
    its :func:`~thor_wbc.params.doc` metadata (docs/parameters.md).

    Attributes:
        osqp, daqp: solver settings passed to the backends (:data:`SOLVER_DOCS`).
        accuracy: acceptance thresholds.
    """

    gravity: float = field(metadata=doc("g of Eq. (2) (gravity wrench w_g)", "m/s²", gt=0))
    lambda_qdd: float = field(metadata=doc(
        "λ_q̈ of Eq. (12): weight on ‖q̈‖²", "s⁴/rad²", gt=0, name="qp.regularization.joint_acceleration"))
    lambda_rho: float = field(metadata=doc(
        "λ_ρ of Eq. (12): weight on ‖ρ‖²", "1/N²", gt=0, name="qp.regularization.contact_force"))
    mu: float = field(metadata=doc(
        "Coulomb friction coefficient μ of the friction pyramid, Eq. (11) (default of every contact)", "-", gt=0,
        name="qp.contact.friction_coefficient"))
    normal: tuple[float, float, float] = field(metadata=doc(
        "world contact normal of every contact (flat ground)", "-", name="qp.contact.normal"))
    horizon: float = field(metadata=doc(
        "T of Eq. (14): time constant of the approach to a joint limit (paper: ~0.15 s)", "s", gt=0,
        name="qp.joint_limit_horizon"))
    contact_weight: float = field(metadata=doc(
        "weight of the contact-point acceleration (no-slip) tasks, Table 2 r̈_contact points", "s⁴/m²", ge=0,
        name="qp.weights.contact_points"))
    backend: str = field(metadata=doc(
        "QP solver: daqp (exact dense dual active set, warm-started) or osqp (ADMM)", "enum: osqp|daqp",
        name="qp.backend"))
    fallback: str = field(default="", metadata=doc(
        "solver that re-solves a tick whose answer fails the accuracy check (\"\": none)", 'enum: osqp|daqp|""',
        name="qp.fallback"))
    osqp: dict[str, Any] = field(default_factory=dict)
    daqp: dict[str, Any] = field(default_factory=dict)
    accuracy: AccuracyLimits | None = None

    def __post_init__(self) -> None:
        for name in ("gravity", "lambda_qdd", "lambda_rho", "mu", "horizon"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise WbcInputError(f"wbc config: {name} must be finite and > 0, got {value}")
        if self.backend not in ("osqp", "daqp") or self.fallback not in ("", "osqp", "daqp"):
            raise WbcInputError(f"wbc config: backend/fallback must be 'osqp', 'daqp' (fallback "
                                f"also ''), got {self.backend!r}/{self.fallback!r}")

    @classmethod
    def from_params(cls, params: dict[str, Any] | None = None,
                    path: str | Path | None = None) -> "WbcConfig":
        """Build from the ``wbc_controller`` parameters (loaded from ``path`` if not given)."""
        p = params if params is not None else load_params("wbc_controller", path)
        try:
            qp = p["qp"]
            acc = qp["accuracy"]
            return cls(
                gravity=float(p["gravity"]),
                lambda_qdd=float(qp["regularization"]["joint_acceleration"]),
                lambda_rho=float(qp["regularization"]["contact_force"]),
                mu=float(qp["contact"]["friction_coefficient"]),
                normal=tuple(float(c) for c in qp["contact"]["normal"]),
                horizon=float(qp["joint_limit_horizon"]),
                contact_weight=float(qp["weights"]["contact_points"]),
                backend=str(qp["backend"]),
                fallback=str(qp["fallback"]),
                osqp=dict(qp["osqp"]),
                daqp=dict(qp["daqp"]),
                accuracy=AccuracyLimits(**{k: float(v) for k, v in acc.items()}),
            )
        except KeyError as exc:
            raise WbcInputError(f"wbc_controller params: missing key {exc}") from exc


SOLVER_DOCS: dict[str, ParamDoc] = {
    "qp.osqp.eps_abs": ParamDoc("OSQP absolute tolerance eps_abs", "-", ge=0),
    "qp.osqp.eps_rel": ParamDoc("OSQP relative tolerance eps_rel", "-", ge=0),
    "qp.osqp.polishing": ParamDoc("OSQP solution polishing (an active-set refinement after ADMM)", "bool"),
    "qp.osqp.polish_refine_iter": ParamDoc("OSQP iterative-refinement steps of the polishing", "-", ge=0),
    "qp.osqp.max_iter": ParamDoc("OSQP iteration limit (typical 20-65 warm-started); beyond it the fallback "
                                 "solves", "-", ge=1),
    "qp.osqp.warm_starting": ParamDoc("OSQP starts from the previous tick's solution", "bool"),
    "qp.osqp.adaptive_rho": ParamDoc("OSQP adapts its step size ρ", "bool"),
    "qp.osqp.check_termination": ParamDoc("OSQP checks its termination every this many iterations "
                                          "(0: never, runs max_iter)", "-", ge=0),
    "qp.osqp.scaling": ParamDoc("OSQP Ruiz equilibration iterations (0: no scaling)", "-", ge=0),
    "qp.daqp.primal_tol": ParamDoc("DAQP primal feasibility tolerance", "-", ge=0),
    "qp.daqp.iter_limit": ParamDoc("DAQP iteration limit", "-", ge=1),
}
"""The solver settings of section ``wbc_controller`` (``qp.osqp``, ``qp.daqp``), passed to the backends as given."""

PARAM_DOCS: dict[str, ParamDoc] = {**field_docs(WbcConfig), **field_docs(AccuracyLimits, "qp.accuracy."),
                                   **SOLVER_DOCS}
"""Description, unit and range of every parameter :meth:`WbcConfig.from_params` reads."""
