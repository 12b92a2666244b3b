"""Motion tasks of the least-squares cost, Eq. (12) with (10) and (17).

Each task contributes weighted rows ``sqrt(w) J_t`` and ``sqrt(w) (b_t - J̇_t q̇)`` so
that the cost is ``Σ_t ‖sqrt(W_t)(b_t - J̇_t q̇ - J_t q̈)‖²`` (``Q_b = C_bᵀC_b`` diagonal,
Sec. 3.3). The whole-body QP stacks the rows of all tasks in one preallocated matrix;
a task writes only its own block in :meth:`Task.fill`. Targets and weights are set
between ticks; bad values raise :class:`~thor_wbc.wbc.errors.WbcInputError`.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from thor_wbc.finite import is_finite, why_not_finite
from thor_wbc.wbc.contacts import ContactKinematics
from thor_wbc.wbc.errors import WbcInputError


def _finite_vector(value, size: int, what: str, nonnegative: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise WbcInputError(f"{what}: expected shape ({size},), got {arr.shape}")
    if not is_finite(arr):
        raise WbcInputError(f"{what}: {why_not_finite('value', arr)}: {arr}")
    if nonnegative and np.any(arr < 0.0):
        raise WbcInputError(f"{what}: weights must be >= 0, got {arr}")
    return arr


class Task(ABC):
    """A motion task ``v̇_t = J̇_t q̇ + J_t q̈`` (Eq. 10) with a desired value ``b_t`` and weights.

    Args:
        name: label used in results and error messages.
        weights: (nrows,) or scalar weights ``w`` (diagonal of Q_b), in 1/(task unit)².
    """

    nrows: int

    def __init__(self, name: str, weights, nrows: int) -> None:
        self.name = name
        self.nrows = nrows
        self._sqrt_w = np.zeros(nrows)
        self._target = np.zeros(nrows)
        self.weights = weights

    @property
    def weights(self) -> np.ndarray:
        return self._sqrt_w ** 2

    @weights.setter
    def weights(self, value) -> None:
        self._sqrt_w[:] = np.sqrt(_finite_vector(value, self.nrows, f"{self.name} weights", True))
        self.active = bool(self._sqrt_w.any())

    active: bool
    """False while every weight is 0: the task's rows are zero (e.g. the swing task of a foot in contact)."""

    @property
    def target(self) -> np.ndarray:
        """Desired task value ``b_t`` (copy)."""
        return self._target.copy()

    def set_target(self, value) -> None:
        """Set ``b_t`` (shape (nrows,), finite; units of the task)."""
        self._target[:] = _finite_vector(value, self.nrows, f"{self.name} target")

    @abstractmethod
    def fill(self, dyn, contacts: ContactKinematics, J_out: np.ndarray, r_out: np.ndarray) -> None:
        """Write ``sqrt(w) J_t`` into ``J_out`` (nrows, nv) and ``sqrt(w)(b_t - J̇_t q̇)`` into ``r_out``."""

    def error(self, dyn, contacts: ContactKinematics, qdd: np.ndarray) -> np.ndarray:
        """Unweighted residual ``b_t - J̇_t q̇ - J_t q̈`` at the current tick (diagnostics, allocates)."""
        J = np.zeros((self.nrows, dyn.nv))
        r = np.zeros(self.nrows)
        saved = self.weights
        self.weights = 1.0
        try:
            self.fill(dyn, contacts, J, r)
        finally:
            self.weights = saved
        return r - J @ qdd

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, weights={self.weights.tolist()})"


class MomentumRateTask(Task):
    """Desired centroidal momentum rate ḣ_d = [l̇_d; k̇_d] (N, Nm): rows ``A`` and ``ḣ_d - Ȧq̇`` (Eq. 3, 17).

    Args:
        weights: (6,) [linear x,y,z (1/N²); angular x,y,z (1/(Nm)²)] (Table 2: 10 and 1).
    """

    def __init__(self, weights, name: str = "momentum_rate") -> None:
        super().__init__(name, weights, 6)

    def fill(self, dyn, contacts, J_out, r_out) -> None:
        np.multiply(dyn.A, self._sqrt_w[:, None], out=J_out)
        np.subtract(self._target, dyn.Adot_v, out=r_out)
        r_out *= self._sqrt_w


class JointAccelerationTask(Task):
    """Desired accelerations q̈_d (rad/s²) of some actuated joints: selection rows of Eq. (17).

    Args:
        joint_indices: indices into the ``n`` actuated joints (0-based, contract order).
        weights: per selected joint (Table 2: arms 6, waist 100).
        nv: velocity dimension of the model (6 + n).
    """

    def __init__(self, joint_indices: Sequence[int], weights, nv: int,
                 name: str = "joint_acceleration") -> None:
        idx = np.asarray(joint_indices, dtype=np.intp)
        if idx.ndim != 1 or idx.size == 0 or np.any(idx < 0) or np.any(idx >= nv - 6):
            raise WbcInputError(f"{name}: joint indices must be in [0, {nv - 6}), got {joint_indices}")
        if np.unique(idx).size != idx.size:
            raise WbcInputError(f"{name}: duplicate joint indices {joint_indices}")
        super().__init__(name, weights, idx.size)
        self.joint_indices = idx
        self._cols = idx + 6
        self._rows = np.arange(idx.size)

    def fill(self, dyn, contacts, J_out, r_out) -> None:
        J_out[:] = 0.0
        J_out[self._rows, self._cols] = self._sqrt_w
        np.multiply(self._target, self._sqrt_w, out=r_out)


class FrameAccelerationTask(Task):
    """Desired spatial acceleration [r̈; ω̇] (m/s², rad/s²) of a frame, world-aligned (Eq. 10).

    For swing foot and pelvis (Table 2): rows ``frame_jacobian`` and ``b - frame_jdot_v``.

    Args:
        frame: frame name (e.g. ``"l_sole_center"``, ``"pelvis"``).
        weights: (6,) [linear x,y,z; angular x,y,z].
    """

    def __init__(self, frame: str, weights, name: str | None = None) -> None:
        super().__init__(name or f"frame_acceleration[{frame}]", weights, 6)
        self.frame = frame

    def fill(self, dyn, contacts, J_out, r_out) -> None:
        if not self.active:   # zero rows without fetching the frame's Jacobian and drift
            J_out.fill(0.0)
            r_out.fill(0.0)
            return
        np.multiply(dyn.frame_jacobian(self.frame), self._sqrt_w[:, None], out=J_out)
        np.subtract(self._target, dyn.frame_jdot_v(self.frame), out=r_out)
        r_out *= self._sqrt_w


class ContactAccelerationTask(Task):
    """Soft no-slip objective v̇_c = J̇_c q̇ + J_c q̈ = 0 for every active contact (Sec. 3.1).

    Its row count follows the contact set (3 per contact); the whole-body QP resizes it.

    Args:
        weight: one weight for all contact-point rows (Table 2: 1e4, in (s²/m)²).
    """

    def __init__(self, weight: float, n_contacts: int = 0, name: str = "contact_acceleration") -> None:
        if not np.isfinite(weight) or weight < 0:
            raise WbcInputError(f"{name}: weight must be finite and >= 0, got {weight}")
        self.weight = float(weight)
        super().__init__(name, weight, 3 * n_contacts)

    def resized(self, n_contacts: int) -> "ContactAccelerationTask":
        """A copy sized for ``n_contacts`` contacts (same weight)."""
        return ContactAccelerationTask(self.weight, n_contacts, self.name)

    def fill(self, dyn, contacts, J_out, r_out) -> None:
        np.multiply(contacts.J, self._sqrt_w[:, None], out=J_out)
        np.subtract(self._target, contacts.jdot_v, out=r_out)  # target 0 unless set
        r_out *= self._sqrt_w
