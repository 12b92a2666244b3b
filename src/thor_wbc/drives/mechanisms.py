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

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray


class MechanismError(ValueError):
    """Bad geometry, or a configuration where J_ℓ is singular."""


def _rodrigues_terms(axis: NDArray, v: NDArray) -> NDArray:
    """The three vectors of ``Rot(e, θ) v = v_∥ + v_⊥ cos θ + (e × v) sin θ`` (Rodrigues).

    Args:
        axis: unit axes e (..., 3); v: vectors (..., 3), broadcast against ``axis``.

    Returns:
        (..., 3, 3): ``[v_∥, v_⊥, e × v]`` along the second-to-last axis, so that
        ``Rot(e, θ) v = Σ_i (1, cos θ, sin θ)_i out[..., i, :]``.
    """
    v_par = axis * np.sum(axis * v, axis=-1, keepdims=True)
    return np.stack([v_par, v - v_par, np.cross(axis, v)], axis=-2)


@njit(cache=True, inline="always")
def parallel_kinematics(coef: NDArray, length0: NDArray, q: NDArray, ell: NDArray, jac: NDArray) -> None:
    """ℓ(q) − ℓ(0) into ``ell`` (M,2) and J_ℓ into ``jac`` (M,2,2) from the folded coefficients
    ``coef`` (M,10,9) of :class:`ParallelMechanism` (rows ℓ², J₀·ℓ, (J₁·ℓ)_l) and ``q`` (M,2)."""
    basis = np.empty(9)
    for m in range(q.shape[0]):
        c0, s0, c1, s1 = math.cos(q[m, 0]), math.sin(q[m, 0]), math.cos(q[m, 1]), math.sin(q[m, 1])
        u0 = (1.0, c0, s0)
        u1 = (1.0, c1, s1)
        for j in range(3):
            for k in range(3):
                basis[3 * j + k] = u0[j] * u1[k]
        for i in range(2):
            sq, j0, j10, j11, j12 = 0.0, 0.0, 0.0, 0.0, 0.0
            for b in range(9):
                sq += coef[m, i, b] * basis[b]
                j0 += coef[m, 2 + i, b] * basis[b]
                j10 += coef[m, 4 + 3 * i, b] * basis[b]
                j11 += coef[m, 5 + 3 * i, b] * basis[b]
                j12 += coef[m, 6 + 3 * i, b] * basis[b]
            length = math.sqrt(sq)
            ell[m, i] = length - length0[m, i]
            jac[m, i, 0] = j0 / length
            jac[m, i, 1] = (j10 + j11 * c0 + j12 * s0) / length


class ParallelMechanism:
    """``M`` two-DOF universal joints with two SEAs each.

    Args:
        axes: joint axes (M,2,3) (first in the parent frame, second in the first's child).
        moving_points: SEA attachments on the child p_i (M,2,3) (m).
        base_points: SEA attachments on the parent a_i (M,2,3) (m).

    Every quantity the drives need is a bilinear form in ``u₀ = (1, cos q₀, sin q₀)`` and
    ``u₁ = (1, cos q₁, sin q₁)`` (Rodrigues' formula applied twice), so the geometry is
    folded once into the coefficients :attr:`coefficients` (M,10,9) and each evaluation is one
    compiled pass of :func:`parallel_kinematics`:
    ``R p_i = Σ_{jk} u₀_j u₁_k C_{ijk}``;
    ``ℓ_i² = ‖R p_i − a_i‖² = ‖p_i‖² + ‖a_i‖² − 2 a_i·R p_i``;
    ``J_ℓ[i, j] = u_i · (ω_j × R p_i) = ω_j · (a_i × R p_i)/ℓ_i`` (because ``R p_i × (R p_i − a_i)
    = a_i × R p_i``), with ``ω₁ = Rot(e₀, q₀) e₁ = Σ_l u₀_l W_l``.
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
        if np.any(np.linalg.norm(self.p - self.a, axis=2) <= 0.0):
            raise MechanismError("attachment points coincide")
        e0, e1 = self.axes[:, None, 0], self.axes[:, None, 1]            # (M,1,3)
        # R p = Σ_jk u0_j u1_k C[j,k]: Rodrigues about e1 (inner), then about e0 (outer).
        inner = _rodrigues_terms(e1, self.p)                              # (M,2,k,3)
        c_rp = _rodrigues_terms(e0[:, :, None], inner)                    # (M,2,k,j,3)
        c_rp = np.swapaxes(c_rp, 2, 3).reshape(self.M, 2, 9, 3)         # basis index 3j + k
        c_arp = np.cross(self.a[:, :, None], c_rp)                        # a × R p   (M,2,9,3)
        w1 = _rodrigues_terms(self.axes[:, 0], self.axes[:, 1])           # ω1 = Σ_l u0_l W_l (M,3,3)
        self.coefficients = np.empty((self.M, 10, 9))                            # rows: ℓ², J0·ℓ, (J1·ℓ)_l
        self.coefficients[:, 0:2] = -2.0 * np.einsum("mki,mkbi->mkb", self.a, c_rp)
        self.coefficients[:, 0:2, 0] += np.sum(self.p ** 2, axis=2) + np.sum(self.a ** 2, axis=2)
        self.coefficients[:, 2:4] = np.einsum("mi,mkbi->mkb", self.axes[:, 0], c_arp)
        self.coefficients[:, 4:10] = np.einsum("mli,mkbi->mklb", w1, c_arp).reshape(self.M, 6, 9)
        self.length0 = np.zeros((self.M, 2))
        self.length0 = self.kinematics(np.zeros((self.M, 2)))[0]   # rod lengths at q = 0 (m)

    def kinematics_into(self, q: NDArray, ell: NDArray, jac: NDArray) -> None:
        """:meth:`kinematics` written into preallocated ``ell`` (M,2) and ``jac`` (M,2,2)."""
        parallel_kinematics(self.coefficients, self.length0, q, ell, jac)

    def kinematics(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """Actuator length changes ``ℓ(q) − ℓ(0)`` (M,2) (m) and Jacobians J_ℓ (M,2,2) (m/rad).

        Args:
            q: joint angles (M,2) (rad), columns ordered as ``axes``.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (self.M, 2):
            raise MechanismError(f"expected ({self.M}, 2) joint angles, got {q.shape}")
        ell, jac = np.empty((self.M, 2)), np.empty((self.M, 2, 2))
        self.kinematics_into(q, ell, jac)
        return ell, jac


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


@njit(cache=True, inline="always")
def inverse_statics_into(jac: NDArray, tau: NDArray, f: NDArray) -> int:
    """``f = J_ℓ^{-T} τ`` (explicit 2×2 inverse) into ``f`` (M,2) for Jacobians ``jac`` (M,2,2)
    and torques ``tau`` (M,2); returns −1, or the index of the first (near) singular Jacobian
    (``|det| < 1e-8``; ``f`` is then written only up to it)."""
    for m in range(jac.shape[0]):
        det = jac[m, 0, 0] * jac[m, 1, 1] - jac[m, 0, 1] * jac[m, 1, 0]
        if abs(det) < 1e-8:
            return m
        t0, t1 = tau[m, 0], tau[m, 1]
        f[m, 0] = (jac[m, 1, 1] * t0 - jac[m, 1, 0] * t1) / det
        f[m, 1] = (jac[m, 0, 0] * t1 - jac[m, 0, 1] * t0) / det
    return -1


def inverse_statics(jac: NDArray, tau: NDArray) -> NDArray:
    """Actuator forces ``f = J_ℓ^{-T} τ`` for batched 2×2 Jacobians (M,2,2) and torques (M,2).

    Raises:
        MechanismError: a Jacobian is (near) singular.
    """
    jac, tau = np.asarray(jac, dtype=float), np.asarray(tau, dtype=float)
    if jac.ndim != 3 or jac.shape[1:] != (2, 2) or tau.shape != (jac.shape[0], 2):
        raise MechanismError(f"expected (M,2,2) Jacobians and (M,2) torques, got {jac.shape} and {tau.shape}")
    f = np.empty(tau.shape)
    singular = inverse_statics_into(jac, tau, f)
    if singular >= 0:
        raise MechanismError(f"singular mechanism Jacobian (mechanism {singular}, "
                             f"det = {np.linalg.det(jac[singular])})")
    return f
