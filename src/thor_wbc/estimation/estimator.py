"""The state estimator of Sec. 5.2: Eq. (28) pelvis pose, Eqs. (29)-(30) velocities, Eqs. (3)-(4).

Per sensor sample (:meth:`StateEstimator.step`), from sensors only (never ground truth):

1. orientation ⁰R_p of the pelvis = the AHRS (IMU) orientation (through the fixed IMU mounting);
2. joint positions q_n = the encoders (not filtered, as in the paper);
3. Kalman filters, Eq. (29), on the base angular velocity (gyro) and the joint rates
   (encoder derivatives), input u = the admissible accelerations q̈_a of the whole-body QP;
4. pelvis position, Eq. (28): mean over the active contact points c of ⁰p_c − ⁰R_p ᵖr_c with
   ⁰p_c latched at touchdown and ᵖr_c from forward kinematics (:class:`ContactLatch`);
5. base linear velocity: the stationary-contact condition J_c q̇ = 0 solved for the pelvis
   velocity, ⁰ṗ_p = −(J_c q̇)|_{ṗ_p = 0}, averaged over the active points, filtered by Eq. (29);
6. CoM x, ẋ, centroidal momentum h = [l; k] = A q̇ (Eq. 3) with the centroidal momentum matrix
   A of the model, and the DCM ξ = x + ẋ/ω (Eq. 4) with ω = sqrt(g / (z_com − z_support)) or a
   fixed ω.

Conventions: q, q̇ are pinocchio's (base linear velocity in the pelvis frame), so the Kalman
channels are the 36 components of q̇ and u_k = q̈_a maps one to one.

Cost: a step evaluates only what it uses, on the estimator's own pinocchio data: one forward
kinematics pass with velocity (contact offsets and point velocities) and one centroidal-map pass
(A and x), not the full :meth:`RobotDynamics.update`.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from thor_wbc.dynamics.conventions import QUAT_NORM_TOLERANCE
from thor_wbc.dynamics.dcm import dcm_from_com
from thor_wbc.dynamics.model import RobotDynamics
from thor_wbc.estimation.frozen import FrozenStream
from thor_wbc.estimation.config import EstimatorConfig
from thor_wbc.estimation.contacts import FOOT_OF_CONTACT, ContactLatch, requested_mask
from thor_wbc.robot import CONTACT_NAMES, support_phase
from thor_wbc.estimation.errors import JointNameError
from thor_wbc.estimation.kalman import KinematicKalmanBank
from thor_wbc.finite import is_finite, why_not_finite
from thor_wbc.robot import IMU_SITE, JOINT_NAMES, SEA_JOINTS

Vector = NDArray[np.float64]
_SENSOR_FIELDS = ("joint_position", "joint_velocity", "imu_quat", "imu_gyro", "ft_left", "ft_right")


class AccelerationInputError(ValueError):
    """The QP acceleration input q̈_a has the wrong length or non-finite entries."""


def joint_index(names: Sequence[str], expected: Sequence[str] = JOINT_NAMES) -> NDArray[np.int_]:
    """Index array ``idx`` with ``values[idx]`` in ``expected`` order for a message's ``names``.

    Raises:
        JointNameError: names missing, unknown or repeated (the message lists them).
    """
    names = list(names)
    missing = [n for n in expected if n not in names]
    unknown = [n for n in names if n not in expected]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if missing or unknown or repeated:
        raise JointNameError(f"joint names do not match the robot: missing {missing}, unknown {unknown}, "
                             f"repeated {repeated} (expected {len(expected)} joints: {list(expected)})")
    return np.array([names.index(n) for n in expected])


@dataclass
class SensorInput:
    """One synchronised sensor sample, joints already in :data:`JOINT_NAMES` order.

    Attributes:
        stamp_ns: sim time of the sample [ns].
        joint_position: (n,) encoder positions [rad].
        joint_velocity: (n,) joint rates [rad/s] (used when ``joint_velocity_source: message``).
        imu_quat: (4,) AHRS orientation of the IMU frame in the world, (x, y, z, w).
        imu_gyro: (3,) angular velocity in the IMU frame [rad/s].
        ft_left, ft_right: (6,) sole wrench on the foot in the F/T frame, force [N] then torque [Nm].
    """

    stamp_ns: int
    joint_position: Vector
    joint_velocity: Vector
    imu_quat: Vector
    imu_gyro: Vector
    ft_left: Vector
    ft_right: Vector

    @classmethod
    def zeros(cls, n: int = len(JOINT_NAMES)) -> "SensorInput":
        quat = np.array([0.0, 0.0, 0.0, 1.0])
        return cls(0, np.zeros(n), np.zeros(n), quat, np.zeros(3), np.zeros(6), np.zeros(6))


@dataclass
class StateEstimate:
    """The estimator output, overwritten in place by every :meth:`StateEstimator.step`.

    Attributes:
        stamp_ns: sensor stamp the estimate belongs to [ns].
        valid: False when the sample was rejected (``reason`` says why); the other fields then
            keep the last valid estimate.
        q, v: (nq,), (nv,) pinocchio configuration and filtered generalized velocity.
        pelvis_position (3,) [m], pelvis_quat (4, x y z w), pelvis_linear_velocity (3,) [m/s] and
            pelvis_angular_velocity (3,) [rad/s]: pelvis pose and twist, world axes.
        joint_position, joint_velocity: (n,) q_n [rad] and filtered q̇_n [rad/s].
        com, com_velocity, dcm: (3,) x [m], ẋ [m/s], ξ (Eq. 4) [m], world frame.
        omega: ω used for ``dcm`` [1/s]; support_height: z_support [m].
        linear_momentum, angular_momentum: (3,) l [kg m/s], k about the CoM [kg m²/s] (Eq. 3).
        foot_normal_force: (2,) left, right sole normal force from the F/T sensors [N].
        contact_names: the 8 contact points; contact_active (8,); contact_positions (8, 3):
            latched position of active points, current kinematic position of the others [m].
        phase: ContactState.PHASE_* of the active set.
        kinematic: True when the pelvis position came from leg kinematics (False: propagated).
        acceleration_input: True when u = q̈_a of the QP was used (False: u = 0).
        down: the CoM is less than ``min_com_height`` above the support (the robot is down):
            ``valid`` is False, ``omega`` and ``dcm`` are NaN (no DCM exists), every other field
            is estimated.
    """

    stamp_ns: int = 0
    valid: bool = False
    reason: str = "no sample yet"
    q: Vector = field(default_factory=lambda: np.zeros(7 + len(JOINT_NAMES)))
    v: Vector = field(default_factory=lambda: np.zeros(6 + len(JOINT_NAMES)))
    pelvis_position: Vector = field(default_factory=lambda: np.zeros(3))
    pelvis_quat: Vector = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    pelvis_linear_velocity: Vector = field(default_factory=lambda: np.zeros(3))
    pelvis_angular_velocity: Vector = field(default_factory=lambda: np.zeros(3))
    joint_position: Vector = field(default_factory=lambda: np.zeros(len(JOINT_NAMES)))
    joint_velocity: Vector = field(default_factory=lambda: np.zeros(len(JOINT_NAMES)))
    com: Vector = field(default_factory=lambda: np.zeros(3))
    com_velocity: Vector = field(default_factory=lambda: np.zeros(3))
    dcm: Vector = field(default_factory=lambda: np.zeros(3))
    omega: float = 0.0
    support_height: float = 0.0
    linear_momentum: Vector = field(default_factory=lambda: np.zeros(3))
    angular_momentum: Vector = field(default_factory=lambda: np.zeros(3))
    foot_normal_force: Vector = field(default_factory=lambda: np.zeros(2))
    contact_names: tuple[str, ...] = CONTACT_NAMES
    contact_active: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(len(CONTACT_NAMES), dtype=bool))
    contact_positions: Vector = field(default_factory=lambda: np.zeros((len(CONTACT_NAMES), 3)))
    phase: int = 3
    kinematic: bool = False
    acceleration_input: bool = False
    down: bool = False


class StateEstimator:
    """Pelvis, joint and centroidal state from encoders, AHRS, F/T and the contact set (Sec. 5.2).

    Args:
        config: :class:`EstimatorConfig` (``EstimatorConfig.from_params(load_params("state_estimator"))``).
        dynamics: the robot model (default: ``RobotDynamics.from_mjcf()``). Only its model,
            frames and mass are used: :meth:`step` evaluates the kinematics on the estimator's own
            pinocchio data and does not update ``dynamics``.

    Use :meth:`set_contacts` when the behaviour's contact set changes, :meth:`set_acceleration_input`
    with every QP answer, and :meth:`step` once per sensor sample.
    """

    def __init__(self, config: EstimatorConfig, dynamics: RobotDynamics | None = None) -> None:
        self.config = config
        self.dynamics = dynamics if dynamics is not None else RobotDynamics.from_mjcf()
        dyn = self.dynamics
        if tuple(dyn.joint_names) != JOINT_NAMES:
            raise JointNameError(f"model joints {dyn.joint_names} differ from the stack's {JOINT_NAMES}")
        self.n, self.nv = dyn.n, dyn.nv
        imu = dyn.model.frames[dyn.frame_id(IMU_SITE)]
        if imu.parentJoint != 1:
            raise JointNameError(f"IMU site '{IMU_SITE}' must be on the floating-base (pelvis) body")
        self._imu_frozen = FrozenStream(7, config.imu_frozen_samples)
        self._encoders_frozen = FrozenStream(self.n, config.encoders_frozen_samples)
        self._R_pelvis_imu = np.array(imu.placement.rotation)        # ᵖR_imu
        self._R_imu_pelvis = self._R_pelvis_imu.T.copy()
        self._model, self._mass = dyn.model, dyn.mass
        self._contact_fids = [dyn.frame_id(name) for name in CONTACT_NAMES]
        data = self._data = dyn.model.createData()
        # Views into ``data`` (pinocchio returns these by reference, refreshed by every pass):
        # contact-frame origins, CoM x and the centroidal momentum matrix A.
        self._contact_origins = [data.oMf[fid].translation for fid in self._contact_fids]
        self._com, self._A = data.com[0], data.Ag
        # Kalman channels = the nv components of q̇: base linear, base angular, legs, upper body.
        groups = np.empty(self.nv, dtype=object)
        groups[0:3], groups[3:6] = "base_linear", "base_angular"
        for j, name in enumerate(JOINT_NAMES):
            groups[6 + j] = "leg_joints" if name in SEA_JOINTS else "upper_body_joints"
        noise = config.kalman
        self.kalman = KinematicKalmanBank(
            config.dt, [noise[g].process_noise for g in groups], [noise[g].measurement_noise for g in groups])
        self.contacts = ContactLatch()
        self.estimate = StateEstimate()
        # preallocated work arrays
        self._requested: NDArray[np.bool_] | None = None
        self._friction = 0.0
        self._effective = np.zeros(len(CONTACT_NAMES), dtype=bool)
        self._offsets = np.zeros((len(CONTACT_NAMES), 3))
        self._offsets_flat = self._offsets.reshape(-1)                # a view, for np.concatenate
        self._R = np.zeros((3, 3))
        self._h = np.zeros(6)
        self._q_fk = np.zeros(dyn.nq)
        self._q_prev = np.zeros(self.n)
        self._u = np.zeros(self.nv)
        self._u_zero = np.zeros(self.nv)
        self._u_stamp_ns: int | None = None
        self._y = np.zeros(self.nv)
        self._v_tmp = np.zeros(self.nv)
        self._pelvis_predicted = np.zeros(3)
        self._pelvis_velocity_meas = np.zeros(3)
        self._initialised = False

    # ------------------------------------------------------------------ inputs
    def set_contacts(self, names: Sequence[str], active: Sequence[bool], friction_coefficient: float = 0.0) -> None:
        """The behaviour's requested contact set (``ContactState`` names/active).

        Raises:
            ContactNameError: unknown point names or mismatched lengths.
        """
        self._requested = requested_mask(names, active)
        self._friction = float(friction_coefficient)

    @property
    def friction_coefficient(self) -> float:
        """μ of the last contact request (echoed in the estimate's contact state)."""
        return self._friction

    def set_acceleration_input(self, qdd: ArrayLike, answered_stamp_ns: int) -> None:
        """The admissible accelerations q̈_a (nv,) of the QP tick that answered ``answered_stamp_ns``.

        Raises:
            AccelerationInputError: wrong length or non-finite entries.
        """
        qdd = np.asarray(qdd, dtype=np.float64)
        if qdd.shape != (self.nv,):
            raise AccelerationInputError(f"qdd_admissible must have {self.nv} entries (base 6, joints "
                                         f"{self.n}), got shape {qdd.shape}")
        if not is_finite(qdd):
            raise AccelerationInputError(f"qdd_admissible: {why_not_finite('qdd_admissible', qdd)}")
        np.copyto(self._u, qdd)
        self._u_stamp_ns = int(answered_stamp_ns)

    def reset(self) -> None:
        """Forget the latched contacts and filter states: the next sample re-initialises."""
        self._initialised = False
        self._u_stamp_ns = None
        self._imu_frozen.reset()
        self._encoders_frozen.reset()
        self.estimate.valid = False
        self.estimate.reason = "reset"

    # ------------------------------------------------------------------ helpers
    def _reject(self, s: SensorInput, quat_norm: float) -> str | None:
        """Why the sample is unusable (NaN/inf, IMU quaternion norm ``quat_norm`` not 1, the IMU
        frozen: :mod:`thor_wbc.estimation.frozen`), or None."""
        for name in _SENSOR_FIELDS:
            x = getattr(s, name)
            if not is_finite(x):
                return why_not_finite(name, x)
        if abs(quat_norm - 1.0) > QUAT_NORM_TOLERANCE:
            return f"IMU quaternion norm {quat_norm:.6g} is not 1"
        if self._imu_frozen.update(s.imu_quat, s.imu_gyro):
            return (f"IMU frozen: orientation and rates bit-identical for {self._imu_frozen.repeats} samples "
                    f"(imu_frozen_samples {self._imu_frozen.limit})")
        if self._encoders_frozen.update(s.joint_position):
            return (f"joint encoders frozen: every position bit-identical for {self._encoders_frozen.repeats} "
                    f"samples (encoders_frozen_samples {self._encoders_frozen.limit})")
        return None

    def _input(self, stamp_ns: int) -> Vector:
        if self._u_stamp_ns is None:
            return self._u_zero
        age = (stamp_ns - self._u_stamp_ns) * 1e-9
        return self._u if 0.0 <= age <= self.config.input_timeout else self._u_zero

    # ------------------------------------------------------------------ the estimator
    def step(self, s: SensorInput) -> StateEstimate:
        """Estimate the state at one sensor sample; returns :attr:`estimate` (overwritten in place).

        A sample with NaN/inf or a non-unit quaternion leaves the filters untouched and returns
        the estimate with ``valid = False`` and the ``reason``.

        Raises:
            JointNameError: joint vectors of the wrong length.
        """
        e, cfg, model, data = self.estimate, self.config, self._model, self._data
        for name, value in (("joint_position", s.joint_position), ("joint_velocity", s.joint_velocity)):
            if value.shape != (self.n,):
                raise JointNameError(f"{name} must have {self.n} entries in the order {list(JOINT_NAMES)}, "
                                     f"got shape {value.shape}")
        e.stamp_ns = s.stamp_ns
        e.down = False
        quat_norm = math.sqrt(s.imu_quat.dot(s.imu_quat))
        reason = self._reject(s, quat_norm)
        if reason is not None:
            e.valid, e.reason = False, reason
            return e
        dt = cfg.dt
        u = self._input(s.stamp_ns)
        e.acceleration_input = u is self._u

        # 1-2. orientation from the AHRS, joint positions from the encoders
        R_imu = pin.Quaternion(s.imu_quat / quat_norm).toRotationMatrix()
        R = self._R
        R_imu.dot(self._R_imu_pelvis, out=R)                       # ⁰R_p = ⁰R_imu ᵖR_imuᵀ
        np.copyto(e.pelvis_quat, pin.Quaternion(R).coeffs())
        q_n = s.joint_position

        # 3. Kalman filters on base angular (gyro, pelvis frame) and joint velocity channels
        y = self._y
        self._R_pelvis_imu.dot(s.imu_gyro, out=y[3:6])
        if cfg.joint_velocity_source == "message":
            np.copyto(y[6:], s.joint_velocity)
        elif self._initialised:
            np.subtract(q_n, self._q_prev, out=y[6:])
            y[6:] /= dt
        else:
            y[6:] = 0.0
        np.copyto(self._q_prev, q_n)
        rest = slice(3, self.nv)
        if self._initialised:
            self.kalman.step(u[rest], y[rest], rest)
        else:
            self.kalman.reset(y[rest], u[rest], rest)

        # 4. Eq. (28): forward kinematics at zero pelvis translation gives ⁰R_p ᵖr_c directly. The
        #    same pass carries q̇ with zero pelvis linear velocity for step 5 (neither the offsets
        #    nor those point velocities depend on the pelvis translation).
        q_fk, v_tmp = self._q_fk, self._v_tmp
        q_fk[3:7] = e.pelvis_quat
        q_fk[7:] = q_n
        v_tmp[0:3] = 0.0
        v_tmp[3:] = self.kalman.output[3:]
        pin.forwardKinematics(model, data, q_fk, v_tmp)
        pin.updateFramePlacements(model, data)
        np.concatenate(self._contact_origins, out=self._offsets_flat)
        e.foot_normal_force[0] = s.ft_left[2]                     # +z of the F/T frame: ground on foot
        e.foot_normal_force[1] = s.ft_right[2]
        if not self._initialised:
            start = self._requested if self._requested is not None else np.ones(len(CONTACT_NAMES), dtype=bool)
            e.pelvis_position[:2] = cfg.initial_pelvis_xy
            e.pelvis_position[2] = cfg.initial_ground_height - self._offsets[:, 2].min()
            self.contacts.reset(start, e.pelvis_position, self._offsets)
            e.kinematic = True
        else:
            eff = self._effective
            if self._requested is None:
                eff[:] = True
            else:
                np.copyto(eff, self._requested)
            if cfg.gate_contacts_by_force:
                eff &= (e.foot_normal_force >= cfg.contact_force_threshold)[FOOT_OF_CONTACT]
            np.multiply(e.pelvis_linear_velocity, dt, out=self._pelvis_predicted)
            self._pelvis_predicted += e.pelvis_position
            e.kinematic = self.contacts.update(eff, self._offsets, self._pelvis_predicted, e.pelvis_position)
        active = self.contacts.active
        n_active = np.count_nonzero(active)

        # 5. pelvis linear velocity from J_c q̇ = 0 at the active points, filtered (pelvis frame):
        #    the LOCAL_WORLD_ALIGNED linear frame velocity of the pass above is (J_c q̇)|_{ṗ_p = 0}
        base = slice(0, 3)
        if n_active:
            total = pin.Motion.Zero()
            for fid, on in zip(self._contact_fids, active.tolist()):
                if on:
                    total += pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            meas = self._pelvis_velocity_meas
            np.divide(total.linear, -n_active, out=meas)
            meas.dot(R, out=y[base])                               # ⁰R_pᵀ meas, pelvis axes
            if self._initialised:
                self.kalman.step(u[base], y[base], base)
            else:
                self.kalman.reset(y[base], u[base], base)
        elif self._initialised:
            self.kalman.step(u[base], None, base)                  # flight: prediction only
        else:
            self.kalman.reset(np.zeros(3), u[base], base)
        np.copyto(e.v, self.kalman.output)

        # 6. centroidal quantities at the estimate: A and x from one centroidal-map pass,
        #    h = A q̇ (Eq. 3), ẋ = l / m, ξ = x + ẋ/ω (Eq. 4)
        q = e.q
        q[0:3], q[3:7], q[7:] = e.pelvis_position, e.pelvis_quat, q_n
        pin.computeCentroidalMap(model, data, q)
        R.dot(e.v[0:3], out=e.pelvis_linear_velocity)
        R.dot(e.v[3:6], out=e.pelvis_angular_velocity)
        np.copyto(e.joint_position, q_n)
        np.copyto(e.joint_velocity, e.v[6:])
        h = self._h
        self._A.dot(e.v, out=h)
        np.copyto(e.linear_momentum, h[:3])
        np.copyto(e.angular_momentum, h[3:])
        np.copyto(e.com, self._com)
        np.divide(h[:3], self._mass, out=e.com_velocity)
        if n_active:
            e.support_height = float(np.add.reduce(self.contacts.latched[:, 2], where=active)) / n_active
        self._initialised = True
        height = e.com[2] - e.support_height
        e.down = cfg.omega <= 0.0 and height < cfg.min_com_height
        if cfg.omega > 0.0:
            e.omega = cfg.omega
        else:
            e.omega = math.nan if e.down else math.sqrt(cfg.gravity / height)
        e.dcm[:] = math.nan if e.down else dcm_from_com(e.com, e.com_velocity, e.omega)

        np.copyto(e.contact_active, active)
        np.add(e.pelvis_position, self._offsets, out=e.contact_positions)
        np.copyto(e.contact_positions, self.contacts.latched, where=active[:, None])
        e.phase = support_phase(active)
        if e.down:
            e.valid, e.reason = False, (f"CoM {height:.3f} m above the support, below min_com_height "
                                        f"{cfg.min_com_height} m: no DCM (robot down)")
            return e
        e.valid, e.reason = True, ""
        return e

    def __repr__(self) -> str:
        e = self.estimate
        return (f"StateEstimator(dt={self.config.dt:g}, valid={e.valid}, pelvis={e.pelvis_position.round(4).tolist()}, "
                f"active={int(e.contact_active.sum())}/8)")
