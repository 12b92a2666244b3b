"""OSQP adapter (the design's solver): set up once per sparsity pattern, updated in place.

``setup`` builds CSC matrices from the structural patterns of ``P`` (upper triangle) and
``G`` and remembers, for every stored entry, its flat index in the dense arrays; each
``solve`` gathers the current values with :func:`numpy.take` into preallocated buffers,
pushes them to the solver (``update(Px=..., Ax=..., q=..., l=..., u=...)``, which refactors
the KKT matrix) and solves warm-started from the previous solution.

OSQP listens for SIGINT during a solve: a Ctrl-C (or the runner's stop) that lands inside a
solve stops its iterations and is otherwise swallowed, so a node solving most of the time could
not be stopped. :meth:`OsqpBackend.solve` hands such a signal on (``signal.raise_signal``) to
whoever owns SIGINT once OSQP has restored that handler: rclpy's shutdown, Python's
``KeyboardInterrupt``. A signal that lands after the iterations' last check (polishing, the
final residuals) leaves the status as it was and sets only OSQP's own flag, so the flag is read
after every solve too (``osqp_is_interrupted`` of the loaded extension, through ctypes; reset by
OSQP at the start of each solve).
"""
from __future__ import annotations

import ctypes
import signal
from collections.abc import Callable
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp

from thor_wbc.wbc.backends.base import INFINITY, BackendSolution, BackendStatus, QPProblem

_STATUS = {
    osqp.SolverStatus.OSQP_SOLVED: BackendStatus.SOLVED,
    osqp.SolverStatus.OSQP_SOLVED_INACCURATE: BackendStatus.INACCURATE,
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE: BackendStatus.INFEASIBLE,
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE: BackendStatus.INFEASIBLE,
    osqp.SolverStatus.OSQP_MAX_ITER_REACHED: BackendStatus.MAX_ITER,
}
_POLISH_SUCCESS = 1


def _interrupt_flag() -> Callable[[], int] | None:
    """OSQP's record of a SIGINT caught during the last solve, or None where the extension
    does not export ``osqp_is_interrupted`` (then only the solve status tells)."""
    try:
        from osqp import ext_builtin
        flag = ctypes.CDLL(ext_builtin.__file__).osqp_is_interrupted
    except (ImportError, OSError, AttributeError):
        return None
    flag.restype, flag.argtypes = ctypes.c_int, []
    return flag


_OSQP_INTERRUPTED = _interrupt_flag()


def _csc_from_pattern(pattern: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray]:
    """CSC matrix (zeros, explicit) of ``pattern`` and the flat dense index of each entry."""
    rows, cols = np.nonzero(pattern.T)[::-1]  # column-major order: sort by column, then row
    ncols = pattern.shape[1]
    indptr = np.concatenate(([0], np.cumsum(np.bincount(cols, minlength=ncols))))
    mat = sp.csc_matrix((np.zeros(rows.size), rows.astype(np.int64), indptr), shape=pattern.shape)
    return mat, (rows * pattern.shape[1] + cols).astype(np.intp)


class OsqpBackend:
    """OSQP 1.x with a fixed sparsity pattern, in-place updates and warm start.

    Args:
        settings: OSQP settings (``eps_abs``, ``eps_rel``, ``polishing``, ``max_iter``, ...),
            from ``params/wbc_controller.yaml`` (``qp.osqp``).
    """

    name = "osqp"

    def __init__(self, settings: dict[str, Any]) -> None:
        self._settings = dict(settings)
        self._settings["verbose"] = False
        self._solver: osqp.OSQP | None = None

    def setup(self, problem: QPProblem) -> None:
        P_upper = np.triu(problem.P_pattern | problem.P_pattern.T)
        np.fill_diagonal(P_upper, True)  # OSQP wants the diagonal stored
        P_csc, self._P_idx = _csc_from_pattern(P_upper)
        G_csc, self._G_idx = _csc_from_pattern(problem.G_pattern)
        self._Px = np.empty(self._P_idx.size)
        self._Gx = np.empty(self._G_idx.size)
        self._P_flat = problem.P.reshape(-1)
        self._G_flat = problem.G.reshape(-1)
        np.take(self._P_flat, self._P_idx, out=self._Px)
        np.take(self._G_flat, self._G_idx, out=self._Gx)
        P_csc.data[:] = self._Px
        G_csc.data[:] = self._Gx
        self._solver = osqp.OSQP()
        self._solver.setup(P_csc, problem.q, G_csc, problem.l, problem.u, **self._settings)
        # The Python wrapper's update()/solve() clip bounds, fill a derivative cache and build
        # a namespace every call (~40 us); call the compiled solver object directly when
        # this osqp version has it. Bounds are already within ±OSQP_INFTY (= INFINITY).
        ext = getattr(self._solver, "_solver", None)
        self._ext = ext if all(hasattr(ext, a) for a in ("update_data_vec", "update_data_mat",
                                                          "solve", "info", "solution")) else None
        if self._solver.constant("OSQP_INFTY") < INFINITY:
            raise RuntimeError("OSQP_INFTY is below the bound magnitude used for 'no bound'")
        self._x = np.zeros(problem.nx)
        self._y = np.zeros(problem.m)
        self._fresh = True

    def solve(self, problem: QPProblem) -> BackendSolution:
        if self._solver is None:
            raise RuntimeError("OsqpBackend.solve() before setup()")
        ext = self._ext
        if self._fresh:
            self._fresh = False  # setup() already holds these values
        else:
            np.take(self._P_flat, self._P_idx, out=self._Px)
            np.take(self._G_flat, self._G_idx, out=self._Gx)
            if ext is not None:
                ext.update_data_vec(q=problem.q, l=problem.l, u=problem.u)
                ext.update_data_mat(P_x=self._Px, P_i=None, A_x=self._Gx, A_i=None)
            else:
                self._solver.update(Px=self._Px, Ax=self._Gx, q=problem.q, l=problem.l, u=problem.u)
        if ext is not None:
            ext.solve()
            info, solution = ext.info, ext.solution
        else:
            res = self._solver.solve(raise_error=False)
            info, solution = res.info, res
        if info.status_val == osqp.SolverStatus.OSQP_SIGINT or (_OSQP_INTERRUPTED is not None
                                                                and _OSQP_INTERRUPTED()):
            signal.raise_signal(signal.SIGINT)   # see the module docstring
        status = _STATUS.get(info.status_val, BackendStatus.FAILED)
        if status in (BackendStatus.SOLVED, BackendStatus.INACCURATE, BackendStatus.MAX_ITER):
            self._x[:] = solution.x
            self._y[:] = solution.y
        return BackendSolution(
            x=self._x, y=self._y, status=status, iterations=int(info.iter),
            polished=info.status_polish == _POLISH_SUCCESS, detail=str(info.status),
        )

    def warm_start(self, x: np.ndarray, y: np.ndarray) -> None:
        """Start the next solve from ``x`` and ``y`` (e.g. after a contact switch)."""
        if self._solver is None:
            raise RuntimeError("OsqpBackend.warm_start() before setup()")
        self._solver.warm_start(x=x, y=y)
