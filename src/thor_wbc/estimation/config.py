"""Parameters of the state estimator (section ``state_estimator`` of ``params/state_estimator.yaml``)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from thor_wbc.estimation.errors import EstimatorConfigError
from thor_wbc.params import ParamDoc, doc, field_docs

KALMAN_GROUPS: tuple[str, ...] = ("base_linear", "base_angular", "leg_joints", "upper_body_joints")
"""Velocity-channel groups with their own (Q, R) in Eqs. (29)-(30)."""

JOINT_VELOCITY_SOURCES: tuple[str, ...] = ("message", "differentiate")


@dataclass(frozen=True)
class KalmanNoise:
    """Process noise Q and measurement noise R (variances) of one channel group, Eq. (30)."""

    process_noise: float
    measurement_noise: float


KALMAN_CHANNELS: dict[str, tuple[str, str]] = {
    "base_linear": ("pelvis linear velocity, measured as −(J_c q̇) averaged over the contacts", "(m/s)²"),
    "base_angular": ("pelvis angular velocity, measured by the gyro", "(rad/s)²"),
    "leg_joints": ("leg joint velocities, measured as encoder derivatives", "(rad/s)²"),
    "upper_body_joints": ("upper-body joint velocities, measured as encoder derivatives", "(rad/s)²"),
}
"""What each group of :data:`KALMAN_GROUPS` filters, and the unit of its variances."""


@dataclass(frozen=True)
class EstimatorConfig:
    """State-estimator parameters (see ``docs/state_estimation.md``); each field's meaning, unit
    and range is its :func:`~thor_wbc.params.doc` metadata (docs/parameters.md).

    Attributes:
        kalman: (Q, R) per group of :data:`KALMAN_GROUPS`.
    """

    dt: float = field(metadata=doc("sensor sample period = ΔT of Eq. (29)", "s", gt=0))
    gravity: float = field(metadata=doc("g for ω = sqrt(g / (z_com − z_support))", "m/s²", gt=0))
    omega: float = field(metadata=doc(
        "fixed DCM natural frequency ω of Eq. (4); 0 = from the CoM height", "1/s", ge=0))
    min_com_height: float = field(metadata=doc(
        "z_com − z_support below this: the estimate is invalid (robot down; DCM and ω NaN)", "m", gt=0))
    initial_pelvis_xy: tuple[float, float] = field(metadata=doc("pelvis x, y at start, world frame", "m"))
    initial_ground_height: float = field(metadata=doc("height of the lowest sole corner at start", "m"))
    joint_velocity_source: str = field(metadata=doc(
        "joint velocity measurement: message = JointState.velocity (the simulator's encoder backward "
        "differences), differentiate = backward difference of JointState.position here",
        "enum: " + "|".join(JOINT_VELOCITY_SOURCES)))
    contact_force_threshold: float = field(metadata=doc(
        "sole normal force at or above which a foot counts as loaded (~5 % of the weight)", "N", ge=0))
    gate_contacts_by_force: bool = field(metadata=doc(
        "a requested contact is used only while its foot is loaded", "bool"))
    input_timeout: float = field(metadata=doc(
        "a QP acceleration input u = q̈_a older than this (sensor stamp minus the stamp the QP answered) "
        "is ignored and u = 0 used", "s", ge=0))
    kalman: dict[str, KalmanNoise]
    imu_frozen_samples: int = field(default=10, metadata=doc(
        "the IMU's orientation and rates bit-identical for this many consecutive samples: frozen, the "
        "estimate invalid (a live IMU's noise never repeats); 0 = not checked (a noise-free simulated "
        "IMU on a fixed base repeats)", "samples", ge=0))
    encoders_frozen_samples: int = field(default=10, metadata=doc(
        "every joint encoder bit-identical for this many consecutive samples: frozen, the estimate "
        "invalid; 0 = not checked (a robot at rest on a fixed base repeats)", "samples", ge=0))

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
            frozen = {k: int(p.get(k, 10)) for k in ("imu_frozen_samples", "encoders_frozen_samples")}
            for key, value in frozen.items():
                if value < 0:
                    raise EstimatorConfigError(f"state_estimator.{key} must be >= 0, got {value}")
            kalman = {}
            for group in KALMAN_GROUPS:
                g = p["kalman"][group]
                kalman[group] = KalmanNoise(float(g["process_noise"]), float(g["measurement_noise"]))
            return cls(dt=positive("dt"), gravity=positive("gravity"), omega=omega,
                       min_com_height=positive("min_com_height"), initial_pelvis_xy=xy,  # type: ignore[arg-type]
                       initial_ground_height=finite("initial_ground_height"), joint_velocity_source=source,
                       contact_force_threshold=threshold, gate_contacts_by_force=bool(p["gate_contacts_by_force"]),
                       input_timeout=timeout, kalman=kalman, **frozen)
        except KeyError as exc:
            raise EstimatorConfigError(f"state_estimator parameter missing: {exc}") from None


PARAM_DOCS: dict[str, ParamDoc] = {**field_docs(EstimatorConfig)}
"""Description, unit and range of every parameter the estimator core reads (section ``state_estimator``)."""
for _group, (_what, _unit) in KALMAN_CHANNELS.items():
    PARAM_DOCS[f"kalman.{_group}.process_noise"] = ParamDoc(
        f"Q: process-noise variance per step of the {_what} (the steady-state P of Eq. (30) follows from Q and R)",
        _unit, gt=0)
    PARAM_DOCS[f"kalman.{_group}.measurement_noise"] = ParamDoc(
        f"R of Eq. (30): measurement-noise variance of the {_what}", _unit, gt=0)
