"""Whole-body QP settings read from ``params/wbc_controller.yaml`` (section ``qp``)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from thor_wbc.params import load_params
from thor_wbc.wbc.errors import WbcInputError


@dataclass(frozen=True)
class AccuracyLimits:
    """Per-tick acceptance thresholds of a solution, in physical units.

    Attributes:
        centroidal_force: max |residual| of the force rows of Eq. (13), N.
        centroidal_moment: max |residual| of the moment rows of Eq. (13), Nm.
        force_bound: max violation of ρ ≥ 0 (Eq. 16), N.
        torque_limit: max violation of |τ| ≤ τ_max (Eq. 15), Nm.
        joint_limit: max violation of the q̈ bounds of Eq. (14), rad/s².
        dual_residual: max relative stationarity residual ‖Px+q+Gᵀy‖∞ / scale (optimality).
        complementarity: max relative complementarity residual (optimality of the active set).
    """

    centroidal_force: float
    centroidal_moment: float
    force_bound: float
    torque_limit: float
    joint_limit: float
    dual_residual: float
    complementarity: float


@dataclass(frozen=True)
class WbcConfig:
    """Constants of the QP (Sec. 3) that are not tasks.

    Attributes:
        gravity: g in m/s² (w_g of Eq. 2).
        lambda_qdd: λ_q̈ of Eq. (12), weight on ‖q̈‖² (s⁴/rad²).
        lambda_rho: λ_ρ of Eq. (12), weight on ‖ρ‖² (1/N²).
        mu: default friction coefficient of Eq. (11).
        normal: default world contact normal.
        horizon: T of Eq. (14), s.
        contact_weight: weight of the contact-point acceleration task (Table 2).
        backend: "osqp" or "daqp".
        fallback: backend re-solving ticks that fail the accuracy check ("" for none).
        osqp, daqp: solver settings passed to the backends.
        accuracy: acceptance thresholds.
    """

    gravity: float
    lambda_qdd: float
    lambda_rho: float
    mu: float
    normal: tuple[float, float, float]
    horizon: float
    contact_weight: float
    backend: str
    fallback: str = ""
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
