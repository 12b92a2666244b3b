"""Frictional point contacts: the friction-pyramid generators of Eq. (11).

Notation: contact point ``r_c`` (world), reaction force ``f_c = β_c ρ_c`` with
``β_c ∈ R^{3×4}`` (unit columns on the edges of a friction pyramid inscribed in the
Coulomb cone of coefficient μ about the contact normal ``n``) and ``ρ_c ≥ 0`` (Eq. 16),
in newtons along each edge.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from thor_wbc.wbc.errors import WbcInputError

N_GENERATORS = 4
"""Columns of β_c (four pyramid edges per contact, Eq. 11)."""


def friction_basis(mu: float, normal: np.ndarray) -> np.ndarray:
    """β_c of Eq. (11): (3, 4) unit edge directions of the inscribed friction pyramid.

    Args:
        mu: Coulomb friction coefficient (> 0), dimensionless.
        normal: contact normal in the world frame (pointing into the robot), any length > 0.

    Returns:
        Columns ``(n + μ t_k) / sqrt(1 + μ²)`` for tangents ``t_k ∈ {t1, -t1, t2, -t2}``.
    """
    if not np.isfinite(mu) or mu <= 0.0:
        raise WbcInputError(f"friction coefficient must be finite and > 0, got {mu}")
    n = np.asarray(normal, dtype=float).reshape(3)
    norm = np.linalg.norm(n)
    if not np.isfinite(norm) or norm < 1e-9:
        raise WbcInputError(f"contact normal must be finite and non-zero, got {normal}")
    n = n / norm
    seed = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, np.cross(seed, n))
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    tangents = np.stack([t1, -t1, t2, -t2], axis=1)
    return (n[:, None] + mu * tangents) / np.sqrt(1.0 + mu * mu)


@dataclass(frozen=True)
class Contact:
    """A point contact at a frame/site origin.

    Attributes:
        frame: pinocchio frame (MJCF site) name, e.g. ``"l_toe_outer"``.
        mu: friction coefficient used for the pyramid (Eq. 11).
        normal: world-frame contact normal (default +z, flat ground).
    """

    frame: str
    mu: float
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    basis: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "basis", friction_basis(self.mu, np.asarray(self.normal)))

    @property
    def key(self) -> tuple:
        return (self.frame, float(self.mu), tuple(float(c) for c in self.normal))


class ContactKinematics:
    """Per-tick kinematics of an ordered contact set, fetched once and shared by tasks/constraints.

    Args:
        contacts: the contact set, in QP order.
        dyn: robot dynamics (:class:`thor_wbc.wbc.protocol.RobotModel`); resolves the frames.

    Attributes (preallocated, overwritten by :meth:`update`):
        J: (3N, nv) stacked world-aligned point Jacobians J_c (Eq. 1).
        jdot_v: (3N,) stacked classical accelerations J̇_c q̇ (Eq. 10).
        r: (N, 3) contact positions r_c, world frame.
    """

    def __init__(self, contacts: tuple[Contact, ...], dyn) -> None:
        self.contacts = contacts
        self.frames = tuple(c.frame for c in contacts)
        self._frame_ids = tuple(int(dyn.frame_id(f)) for f in self.frames)
        n = len(contacts)
        self.J = np.zeros((3 * n, dyn.nv))
        self.jdot_v = np.zeros(3 * n)
        self.r = np.zeros((n, 3))

    def update(self, dyn) -> None:
        dyn.point_kinematics(self._frame_ids, self.J, self.jdot_v, self.r)
