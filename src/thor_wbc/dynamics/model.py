"""Floating-base rigid-body dynamics of the robot on pinocchio: Eqs. (1), (3) and (10).

Notation (Hopkins et al. 2015, Sec. 2):
  q = [q_0; q_n]   configuration, q_0 the floating base (pelvis), q_n the n = 30 joint angles;
                   stored in pinocchio's convention, see :mod:`thor_wbc.dynamics.conventions`;
  q̇ (here ``v``)   generalized velocity, base twist in the LOCAL pelvis frame then joint rates;
  H(q)             joint-space inertia matrix of Eq. (1);
  C(q, q̇)          centrifugal, Coriolis and gravity torques of Eq. (1);
  A(q)             centroidal momentum matrix (CMM) of Eq. (3), h = [l; k] = A q̇ about the CoM x;
  J_c, J̇_c q̇       point Jacobian and its drift of a contact point, Eq. (10): v̇_c = J̇_c q̇ + J_c q̈.

:meth:`RobotDynamics.update` runs one ``pinocchio.computeAllTerms`` pass per control tick
(forward kinematics, crba, nle, joint Jacobians, CoM and its velocity, A and Ȧ, and the
zero-acceleration body accelerations used for J̇q̇); frame quantities are then read from that
pass on request and cached until the next update.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from thor_wbc.dynamics.conventions import QUAT_NORM_TOLERANCE, StateError
from thor_wbc.finite import is_finite, why_not_finite
from thor_wbc.robot import JOINT_NAMES, MODEL_PATH, STAND_KEYFRAME

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


class ModelError(ValueError):
    """The model file does not describe the robot the stack expects."""


class UnknownFrameError(KeyError):
    """A frame/site/body name that the model does not have."""


class NotUpdatedError(RuntimeError):
    """A state-dependent quantity was read before the first :meth:`RobotDynamics.update`."""


_LWA = pin.LOCAL_WORLD_ALIGNED
_FRAME_JACOBIAN, _FRAME_ACCELERATION = pin.getFrameJacobian, pin.getFrameClassicalAcceleration


def _readonly(array: NDArray[np.float64]) -> NDArray[np.float64]:
    array.flags.writeable = False
    return array


class RobotDynamics:
    """Per-tick rigid-body quantities of the floating-base robot (pinocchio conventions).

    Returned arrays are read-only and valid until the next :meth:`update`; copy them to keep
    or modify them. Frame names may be sites, bodies or joints of the MJCF; a name that is both
    a site and a body (``l_hand``, ``r_hand``) refers to the site.

    Attributes:
        model, data: the pinocchio model and the data of the last update.
        nq, nv, n: configuration size (37), velocity size (36), actuated joints (30).
        mass: total mass [kg].
        joint_names: the n actuated joints, in vector order.
        q_lower, q_upper: (n,) joint position limits [rad].
        tau_max: (n,) symmetric peak joint torque limits [Nm].
        q_nominal: (nq,) nominal standing configuration (keyframe ``stand``).
    """

    def __init__(self, model: pin.Model, joint_names: tuple[str, ...] = JOINT_NAMES,
                 nominal_key: str = STAND_KEYFRAME) -> None:
        """Wrap a pinocchio model whose joint 1 is a free flyer and joints 2.. are 1-DOF hinges.

        Raises:
            ModelError: wrong root joint, joints that differ from ``joint_names``, missing torque
                limits or missing nominal configuration.
        """
        if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ModelError("the first joint must be the free-flyer floating base")
        names = tuple(model.names[2:])
        if names != tuple(joint_names):
            raise ModelError(f"model joints {names} differ from the expected {tuple(joint_names)}")
        self.model = model
        self.data = model.createData()
        self._rnea_data = model.createData()
        self.nq, self.nv = model.nq, model.nv
        self.n = model.nv - 6
        if model.nq != self.n + 7:
            raise ModelError(f"expected 1-DOF joints after the base, got nq = {model.nq}, nv = {model.nv}")
        self.joint_names = names
        self.mass = float(pin.computeTotalMass(model))
        self.q_lower = _readonly(np.array(model.lowerPositionLimit[7:]))
        self.q_upper = _readonly(np.array(model.upperPositionLimit[7:]))
        self.tau_max = _readonly(np.array(model.effortLimit[6:]))
        if not np.all(np.isfinite(self.tau_max) & (self.tau_max > 0)):
            raise ModelError("every joint needs a finite torque limit (MJCF actuatorfrcrange)")
        configs = model.referenceConfigurations
        if nominal_key not in configs:
            have = sorted(entry.key() for entry in configs)
            raise ModelError(f"no keyframe '{nominal_key}' in the model (have {have})")
        self.q_nominal = _readonly(np.array(configs[nominal_key]))
        self._frame_ids: dict[str, int] = {}
        self._jacobians: dict[int, Matrix] = {}
        self._drifts: dict[int, Vector] = {}
        self._updated = False
        self._H = self._C = self._A = self._Adot_v = self._com = self._com_velocity = np.empty(0)

    @classmethod
    def from_mjcf(cls, path: str | Path = MODEL_PATH) -> RobotDynamics:
        """Build from an MJCF file (default: the THOR-like model ``thor_wbc.robot.MODEL_PATH``)."""
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"MJCF file not found: {path}")
        return cls(pin.buildModelFromMJCF(str(path)))

    def __repr__(self) -> str:
        return (f"RobotDynamics(nq={self.nq}, nv={self.nv}, n={self.n}, mass={self.mass:.2f} kg, "
                f"updated={self._updated})")

    # ------------------------------------------------------------------ input checks
    def _check_q(self, q: ArrayLike, what: str) -> Vector:
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.nq,):
            raise StateError(f"{what}: q must have shape ({self.nq},), got {q.shape}")
        if not is_finite(q):
            raise StateError(f"{what}: {why_not_finite('q', q)}")
        quat = q[3:7]
        norm = math.sqrt(quat.dot(quat))
        if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
            raise StateError(f"{what}: base quaternion (x,y,z,w) norm {norm:.6g} is not 1")
        return q

    def _check_v(self, v: ArrayLike, what: str, name: str = "v") -> Vector:
        v = np.asarray(v, dtype=np.float64)
        if v.shape != (self.nv,):
            raise StateError(f"{what}: {name} must have shape ({self.nv},), got {v.shape}")
        if not is_finite(v):
            raise StateError(f"{what}: {why_not_finite(name, v)}")
        return v

    # ------------------------------------------------------------------ per-tick update
    def update(self, q: ArrayLike, v: ArrayLike) -> None:
        """Compute every state-dependent quantity for configuration q and velocity v.

        Args:
            q: (nq,) [x, y, z (m, world), qx, qy, qz, qw, 30 joint angles (rad)].
            v: (nv,) [base linear (m/s) and angular (rad/s) velocity in the LOCAL pelvis frame,
               30 joint rates (rad/s)].

        Raises:
            StateError: wrong shape, NaN/inf, or a quaternion norm far from 1.
        """
        q = self._check_q(q, "update")
        v = self._check_v(v, "update")
        d = self.data
        # One recursive pass: oMi, v and the zero-q̈ accelerations a (used for J̇q̇), the joint
        # Jacobians, H (full, symmetric), C = nle, CoM and its velocity, A = Ag and Ȧ = dAg.
        pin.computeAllTerms(self.model, d, q, v)
        pin.updateFramePlacements(self.model, d)
        self._H = _readonly(d.M)
        self._C = _readonly(d.nle)
        self._A = _readonly(d.Ag)
        self._Adot_v = _readonly(d.dAg @ v)
        self._com = _readonly(d.com[0].copy())
        self._com_velocity = _readonly(d.vcom[0].copy())
        self._jacobians.clear()
        self._drifts.clear()
        self._updated = True

    def _require_update(self) -> None:
        if not self._updated:
            raise NotUpdatedError("call RobotDynamics.update(q, v) before reading state-dependent terms")

    @property
    def H(self) -> Matrix:
        """(nv, nv) joint-space inertia matrix H(q) of Eq. (1), joint armature included."""
        self._require_update()
        return self._H

    @property
    def C(self) -> Vector:
        """(nv,) centrifugal, Coriolis and gravity torques C(q, q̇) of Eq. (1) (pinocchio nle)."""
        self._require_update()
        return self._C

    @property
    def A(self) -> Matrix:
        """(6, nv) centroidal momentum matrix of Eq. (3): [l; k] = A q̇, about the CoM, world axes."""
        self._require_update()
        return self._A

    @property
    def Adot_v(self) -> Vector:
        """(6,) Ȧ q̇ of Eq. (3): the momentum rate of change when q̈ = 0 (N; Nm)."""
        self._require_update()
        return self._Adot_v

    @property
    def com(self) -> Vector:
        """(3,) centre of mass x in the world frame [m]."""
        self._require_update()
        return self._com

    @property
    def com_velocity(self) -> Vector:
        """(3,) centre-of-mass velocity ẋ in the world frame [m/s]."""
        self._require_update()
        return self._com_velocity

    # ------------------------------------------------------------------ frames
    def frame_id(self, frame: str) -> int:
        """Pinocchio frame index of a site (preferred), body, or other frame name.

        Raises:
            UnknownFrameError: the model has no frame of that name.
        """
        fid = self._frame_ids.get(frame)
        if fid is not None:
            return fid
        model = self.model
        for kind in (pin.FrameType.OP_FRAME, pin.FrameType.BODY, pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT):
            if model.existFrame(frame, kind):
                fid = model.getFrameId(frame, kind)
                break
        else:
            raise UnknownFrameError(f"no frame '{frame}' in the model")
        self._frame_ids[frame] = fid
        return fid

    def frame_jacobian(self, frame: str) -> Matrix:
        """(6, nv) Jacobian [linear; angular] of a frame, LOCAL_WORLD_ALIGNED: [ṗ; ω] = J q̇ (world axes)."""
        self._require_update()
        fid = self.frame_id(frame)
        jac = self._jacobians.get(fid)
        if jac is None:
            jac = _readonly(pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED))
            self._jacobians[fid] = jac
        return jac

    def point_jacobian(self, frame: str) -> Matrix:
        """(3, nv) point Jacobian J_c of Eq. (1)/(10): world velocity of the frame origin = J_c q̇."""
        return self.frame_jacobian(frame)[:3]

    def frame_jdot_v(self, frame: str) -> Vector:
        """(6,) J̇ q̇ of :meth:`frame_jacobian` (Eq. 10): classical [p̈; ω̇] in world axes when q̈ = 0."""
        self._require_update()
        fid = self.frame_id(frame)
        drift = self._drifts.get(fid)
        if drift is None:
            acc = pin.getFrameClassicalAcceleration(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
            drift = _readonly(np.array(acc.vector))  # own the memory: acc is a temporary
            self._drifts[fid] = drift
        return drift

    def point_jdot_v(self, frame: str) -> Vector:
        """(3,) J̇_c q̇ of Eq. (10): world acceleration of the frame origin when q̈ = 0 [m/s^2]."""
        return self.frame_jdot_v(frame)[:3]

    def point_kinematics(self, frame_ids: Sequence[int], J_out: Matrix, jdot_v_out: Vector,
                         r_out: Matrix) -> None:
        """Stacked point quantities of several frames in one call (the QP's contact set).

        Row block ``i`` of the outputs holds :meth:`point_jacobian`, :meth:`point_jdot_v` and
        :meth:`position` of ``frame_ids[i]`` (from :meth:`frame_id`), equal to those calls but
        without their per-call caching and copies.

        Args:
            frame_ids: N pinocchio frame indices.
            J_out: (3N, nv) stacked J_c (Eq. 1), written in place.
            jdot_v_out: (3N,) stacked J̇_c q̇ (Eq. 10) [m/s^2], written in place.
            r_out: (N, 3) world positions [m], written in place.
        """
        self._require_update()
        model, data, oMf = self.model, self.data, self.data.oMf
        for i, fid in enumerate(frame_ids):
            rows = slice(3 * i, 3 * i + 3)
            J_out[rows] = _FRAME_JACOBIAN(model, data, fid, _LWA)[:3]
            jdot_v_out[rows] = _FRAME_ACCELERATION(model, data, fid, _LWA).linear
            r_out[i] = oMf[fid].translation

    def position(self, frame: str) -> Vector:
        """(3,) world position of the frame origin [m], a copy."""
        self._require_update()
        return np.array(self.data.oMf[self.frame_id(frame)].translation)

    def placement(self, frame: str) -> pin.SE3:
        """World placement (rotation, translation) of the frame, a copy."""
        self._require_update()
        return pin.SE3(self.data.oMf[self.frame_id(frame)])

    # ------------------------------------------------------------------ inverse dynamics
    def rnea(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> Vector:
        """(nv,) H(q) a + C(q, v) of Eq. (1) without contacts (recursive Newton-Euler).

        Uses its own pinocchio data, so the quantities of the last :meth:`update` stay valid.

        Raises:
            StateError: wrong shape, NaN/inf, or a quaternion norm far from 1.
        """
        q = self._check_q(q, "rnea")
        v = self._check_v(v, "rnea")
        a = self._check_v(a, "rnea", "a")
        return pin.rnea(self.model, self._rnea_data, q, v, a).copy()
