"""Leg joint mechanisms: actuator lengths ℓ(q) and mechanism Jacobians J_ℓ(q) (Sec. 5.1.3).

``J_ℓ = ∂ℓ/∂q`` maps joint velocities to linear actuator velocities, ``ℓ̇ = J_ℓ q̇``; by
virtual work the actuator forces ``f`` produce joint torques ``τ = J_ℓᵀ f`` and the
inverse statics of Eqs. (26)-(27) is ``f = J_ℓ^{-T} τ``.

- :class:`ParallelMechanism` — two-DOF universal joint (hip yaw-roll, ankle pitch-roll)
  driven by two linear SEAs. The joint rotation is ``R(q) = Rot(e₀, q₀) Rot(e₁, q₁)`` (first
  joint axis fixed in the parent, second carried by the first). SEA ``i`` runs from the
  parent attachment point ``a_i`` to the child attachment point ``p_i`` (both in the joint
  frame at ``q = 0``): ``ℓ_i(q) = ‖R(q) p_i − a_i‖`` and, with the unit vector
  ``u_i = (R p_i − a_i)/ℓ_i`` and the world joint axes ``ω₀ = e₀``, ``ω₁ = Rot(e₀, q₀) e₁``,
  ``J_ℓ[i, j] = u_i · (ω_j × R p_i)``.
- :class:`LinearMechanism` — one SEA through a Hoeken linkage (hip pitch, knee pitch),
  modelled with the constant effective moment arm ``r`` of the linkage's straight-line
  range: ``ℓ = r q``, ``J_ℓ = r``.

Lengths are returned relative to ``q = 0`` (``ℓ(0) = 0``), the SEAs' zero-force length.
Many mechanisms of one kind are evaluated together (leading axis = mechanism).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


class MechanismError(ValueError):
    """Bad geometry, or a configuration where J_ℓ is singular."""


def _rot(axis: NDArray, angle: NDArray) -> NDArray:
    """Rodrigues rotation matrices (M,3,3) for unit axes (M,3) and angles (M,)."""
    c, s = np.cos(angle)[:, None, None], np.sin(angle)[:, None, None]
    k = np.zeros((len(angle), 3, 3))
    k[:, 0, 1], k[:, 0, 2] = -axis[:, 2], axis[:, 1]
    k[:, 1, 0], k[:, 1, 2] = axis[:, 2], -axis[:, 0]
    k[:, 2, 0], k[:, 2, 1] = -axis[:, 1], axis[:, 0]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


class ParallelMechanism:
    """``M`` two-DOF universal joints with two SEAs each.

    Args:
        axes: joint axes (M,2,3) (first in the parent frame, second in the first's child).
        moving_points: SEA attachments on the child p_i (M,2,3) (m).
        base_points: SEA attachments on the parent a_i (M,2,3) (m).
    """

    def __init__(self, axes: ArrayLike, moving_points: ArrayLike, base_points: ArrayLike) -> None:
        self.axes = np.asarray(axes, dtype=float)
        self.p = np.asarray(moving_points, dtype=float)
        self.a = np.asarray(base_points, dtype=float)
        if self.axes.ndim != 3 or self.axes.shape[1:] != (2, 3) or self.p.shape != self.axes.shape \
                or self.a.shape != self.axes.shape:
            raise MechanismError(f"expected (M,2,3) geometry, got {self.axes.shape}, {self.p.shape}, {self.a.shape}")
        self.axes = self.axes / np.linalg.norm(self.axes, axis=2, keepdims=True)
        self.M = self.axes.shape[0]
        self.length0 = np.linalg.norm(self.p - self.a, axis=2)   # (M,2) rod lengths at q = 0 (m)
        if np.any(self.length0 <= 0.0):
            raise MechanismError("attachment points coincide")

    def kinematics(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """Actuator length changes ``ℓ(q) − ℓ(0)`` (M,2) (m) and Jacobians J_ℓ (M,2,2) (m/rad).

        Args:
            q: joint angles (M,2) (rad), columns ordered as ``axes``.
        """
        r0 = _rot(self.axes[:, 0], q[:, 0])
        r1 = _rot(self.axes[:, 1], q[:, 1])
        rot = r0 @ r1
        rp = np.einsum("mij,mkj->mki", rot, self.p)               # R p_i   (M,2,3)
        d = rp - self.a
        length = np.linalg.norm(d, axis=2)
        u = d / length[:, :, None]
        w0 = self.axes[:, 0]
        w1 = np.einsum("mij,mj->mi", r0, self.axes[:, 1])
        # u · (ω × Rp) = ω · (Rp × u): moment vector of each SEA's line of action.
        mom = np.empty_like(rp)
        mom[..., 0] = rp[..., 1] * u[..., 2] - rp[..., 2] * u[..., 1]
        mom[..., 1] = rp[..., 2] * u[..., 0] - rp[..., 0] * u[..., 2]
        mom[..., 2] = rp[..., 0] * u[..., 1] - rp[..., 1] * u[..., 0]
        jac = np.empty((self.M, 2, 2))
        jac[:, :, 0] = np.einsum("mki,mi->mk", mom, w0)
        jac[:, :, 1] = np.einsum("mki,mi->mk", mom, w1)
        return length - self.length0, jac


class LinearMechanism:
    """``M`` single-SEA joints with constant moment arms (Hoeken linkage model).

    Args:
        moment_arms: effective moment arms r (M,) (m).
    """

    def __init__(self, moment_arms: ArrayLike) -> None:
        self.r = np.asarray(moment_arms, dtype=float).reshape(-1)
        if np.any(self.r == 0.0) or not np.all(np.isfinite(self.r)):
            raise MechanismError(f"moment arms must be finite and non-zero, got {self.r}")
        self.M = len(self.r)

    def kinematics(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """``ℓ = r q`` (M,) (m) and ``J_ℓ = r`` (M,) (m/rad)."""
        return self.r * q, self.r


def inverse_statics(jac: NDArray, tau: NDArray) -> NDArray:
    """Actuator forces ``f = J_ℓ^{-T} τ`` for batched 2×2 Jacobians (M,2,2) and torques (M,2).

    Raises:
        MechanismError: a Jacobian is (near) singular.
    """
    det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
    if np.any(np.abs(det) < 1e-8):
        raise MechanismError(f"singular mechanism Jacobian (det = {det})")
    # Solve J^T f = tau with the explicit 2x2 inverse.
    f0 = (jac[:, 1, 1] * tau[:, 0] - jac[:, 1, 0] * tau[:, 1]) / det
    f1 = (-jac[:, 0, 1] * tau[:, 0] + jac[:, 0, 0] * tau[:, 1]) / det
    return np.stack([f0, f1], axis=1)
