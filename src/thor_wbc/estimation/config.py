"""Parameters of the state estimator (section ``state_estimator`` of ``params/state_estimator.yaml``)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from thor_wbc.estimation.errors import EstimatorConfigError

KALMAN_GROUPS: tuple[str, ...] = ("base_linear", "base_angular", "leg_joints", "upper_body_joints")
"""Velocity-channel groups with their own (Q, R) in Eqs. (29)-(30)."""

JOINT_VELOCITY_SOURCES: tuple[str, ...] = ("message", "differentiate")


@dataclass(frozen=True)
class KalmanNoise:
    """Process noise Q and measurement noise R (variances) of one channel group, Eq. (30)."""

    process_noise: float
    measurement_noise: float


@dataclass(frozen=True)
class EstimatorConfig:
    """State-estimator parameters (all SI units; see ``docs/state_estimation.md``).

    Attributes:
        dt: ΔT of Eq. (29), the sensor sample period [s].
        gravity: g [m/s²] for ω = sqrt(g / (z_com - z_support)).
        omega: fixed DCM natural frequency ω [1/s] for Eq. (4); 0 = from the CoM height.
        min_com_height: smallest accepted z_com - z_support [m]; below it the estimate is invalid.
        initial_pelvis_xy: pelvis x, y at start [m] (world frame).
        initial_ground_height: height of the lowest sole corner at start [m].
        joint_velocity_source: ``message`` (JointState velocity field, encoder backward
            differences in the simulator) or ``differentiate`` (backward difference of positions here).
        contact_force_threshold: sole normal force [N] at or above which a foot counts as loaded.
        gate_contacts_by_force: use a requested contact only while its foot is loaded.
        input_timeout: a QP acceleration input older than this (sensor stamp minus the stamp
            the QP answered) is ignored and u = 0 is used [s].
        kalman: (Q, R) per group of :data:`KALMAN_GROUPS`.
    """

    dt: float
    gravity: float
    omega: float
    min_com_height: float
    initial_pelvis_xy: tuple[float, float]
    initial_ground_height: float
    joint_velocity_source: str
    contact_force_threshold: float
    gate_contacts_by_force: bool
    input_timeout: float
    kalman: dict[str, KalmanNoise]

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> "EstimatorConfig":
        """Build from the ``state_estimator`` parameters (nested mapping as in the YAML file).

        Raises:
            EstimatorConfigError: a key is missing or a value is out of range.
        """
        try:
            def positive(key: str) -> float:
                value = float(p[key])
                if not (math.isfinite(value) and value > 0.0):
                    raise EstimatorConfigError(f"state_estimator.{key} must be finite and > 0, got {value}")
                return value

            def finite(key: str) -> float:
                value = float(p[key])
                if not math.isfinite(value):
                    raise EstimatorConfigError(f"state_estimator.{key} must be finite, got {value}")
                return value

            xy = tuple(float(v) for v in p["initial_pelvis_xy"])
            if len(xy) != 2 or not all(math.isfinite(v) for v in xy):
                raise EstimatorConfigError(f"state_estimator.initial_pelvis_xy must be 2 finite numbers, got {xy}")
            source = str(p["joint_velocity_source"])
            if source not in JOINT_VELOCITY_SOURCES:
                raise EstimatorConfigError(
                    f"state_estimator.joint_velocity_source must be one of {JOINT_VELOCITY_SOURCES}, got '{source}'")
            omega = finite("omega")
            if omega < 0.0:
                raise EstimatorConfigError(f"state_estimator.omega must be >= 0 (0 = from CoM height), got {omega}")
            threshold = finite("contact_force_threshold")
            timeout = finite("input_timeout")
            if threshold < 0.0 or timeout < 0.0:
                raise EstimatorConfigError("state_estimator.contact_force_threshold and input_timeout must be >= 0")
            kalman = {}
            for group in KALMAN_GROUPS:
                g = p["kalman"][group]
                kalman[group] = KalmanNoise(float(g["process_noise"]), float(g["measurement_noise"]))
            return cls(dt=positive("dt"), gravity=positive("gravity"), omega=omega,
                       min_com_height=positive("min_com_height"), initial_pelvis_xy=xy,  # type: ignore[arg-type]
                       initial_ground_height=finite("initial_ground_height"), joint_velocity_source=source,
                       contact_force_threshold=threshold, gate_contacts_by_force=bool(p["gate_contacts_by_force"]),
                       input_timeout=timeout, kalman=kalman)
        except KeyError as exc:
            raise EstimatorConfigError(f"state_estimator parameter missing: {exc}") from None
