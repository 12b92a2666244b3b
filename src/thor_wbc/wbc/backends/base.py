"""One interface in front of the QP backends (the qpsolvers shape, called directly).

Every backend solves the same problem::

    minimise  1/2 xᵀ P x + qᵀ x   subject to   l ≤ G x ≤ u

held in a :class:`QPProblem` whose dense arrays the whole-body QP fills in place each
tick. A backend is set up once per sparsity pattern (i.e. per contact set) with
:meth:`QPBackend.setup` and then solved each tick with :meth:`QPBackend.solve`, which
reads the current values of the problem's arrays.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

INFINITY = 1e30
"""Bound magnitude treated as "no bound" (OSQP's ``OSQP_INFTY``)."""


class BackendStatus(enum.Enum):
    """Outcome reported by a backend (before the whole-body QP's own accuracy check)."""

    SOLVED = "solved"
    INACCURATE = "inaccurate"
    INFEASIBLE = "infeasible"
    MAX_ITER = "max_iter"
    FAILED = "failed"


@dataclass
class QPProblem:
    """Dense, preallocated QP data plus the structural sparsity of ``P`` and ``G``.

    Attributes:
        P: (nx, nx) symmetric cost Hessian (both triangles filled).
        q: (nx,) cost gradient.
        G: (m, nx) constraint matrix.
        l, u: (m,) lower/upper bounds (±:data:`INFINITY` for none).
        P_pattern: (nx, nx) bool, True where ``P`` may be non-zero (any tick).
        G_pattern: (m, nx) bool, True where ``G`` may be non-zero (any tick).
        n_eq: the first ``n_eq`` rows of ``G`` are equalities (``l == u``).
    """

    P: np.ndarray
    q: np.ndarray
    G: np.ndarray
    l: np.ndarray
    u: np.ndarray
    P_pattern: np.ndarray
    G_pattern: np.ndarray
    n_eq: int

    @classmethod
    def zeros(cls, nx: int, m: int, n_eq: int) -> "QPProblem":
        return cls(
            P=np.zeros((nx, nx)), q=np.zeros(nx), G=np.zeros((m, nx)),
            l=np.full(m, -INFINITY), u=np.full(m, INFINITY),
            P_pattern=np.zeros((nx, nx), bool), G_pattern=np.zeros((m, nx), bool), n_eq=n_eq,
        )

    @property
    def nx(self) -> int:
        return self.q.shape[0]

    @property
    def m(self) -> int:
        return self.l.shape[0]


@dataclass
class BackendSolution:
    """What a backend returns; ``x`` and ``y`` are the backend's own preallocated buffers.

    Attributes:
        x: (nx,) primal solution.
        y: (m,) constraint multipliers (OSQP sign convention: + for upper, - for lower).
        status: backend outcome.
        iterations: backend iterations (ADMM iterations, or active-set changes).
        polished: True when OSQP's solution polishing succeeded (exact on its active set).
        detail: backend-specific status text.
    """

    x: np.ndarray
    y: np.ndarray
    status: BackendStatus = BackendStatus.FAILED
    iterations: int = 0
    polished: bool = False
    detail: str = ""
    extra: dict = field(default_factory=dict)


class QPBackend(Protocol):
    """A QP solver adapter (one per file in this package)."""

    name: str

    def setup(self, problem: QPProblem) -> None:
        """Prepare for problems with ``problem``'s sizes and sparsity (may be slow)."""

    def solve(self, problem: QPProblem) -> BackendSolution:
        """Solve with the current values of ``problem``; warm-start from the last solve."""
