"""DAQP adapter: exact dense dual active-set solver, for cross-checks and as an option.

The problem is passed dense every tick (DAQP has no persistent workspace in its Python
API); the equality rows get ``sense = 5`` and the previous active set is passed back as
``sense = 1`` (upper) or ``3`` (lower) to warm-start.
"""
from __future__ import annotations

from typing import Any

import daqp
import numpy as np

from thor_wbc.wbc.backends.base import BackendSolution, BackendStatus, QPProblem

_EQUALITY, _ACTIVE, _LOWER, _INEQUALITY = 5, 1, 2, 0
_EXIT = {1: BackendStatus.SOLVED, 2: BackendStatus.SOLVED, -1: BackendStatus.INFEASIBLE,
         -4: BackendStatus.MAX_ITER}


class DaqpBackend:
    """DAQP 0.x (``daqp.solve``) on the dense problem.

    Args:
        settings: DAQP settings (``primal_tol``, ``dual_tol``, ``iter_limit``, ...), from
            ``params/wbc_controller.yaml`` (``qp.daqp``).
        warm_start: pass the previous active set to the next solve.
    """

    name = "daqp"

    def __init__(self, settings: dict[str, Any], warm_start: bool = True) -> None:
        self._settings = dict(settings)
        self._warm = warm_start
        self._sense: np.ndarray | None = None

    def setup(self, problem: QPProblem) -> None:
        self._sense = np.full(problem.m, _INEQUALITY, dtype=np.int32)
        self._sense[: problem.n_eq] = _EQUALITY
        self._x = np.zeros(problem.nx)
        self._y = np.zeros(problem.m)

    def solve(self, problem: QPProblem) -> BackendSolution:
        if self._sense is None:
            raise RuntimeError("DaqpBackend.solve() before setup()")
        x, _, exitflag, info = daqp.solve(problem.P, problem.q, problem.G, problem.u, problem.l,
                                          self._sense, **self._settings)
        status = _EXIT.get(int(exitflag), BackendStatus.FAILED)
        if status is BackendStatus.SOLVED:
            self._x[:] = x
            self._y[:] = info["lam"]
            if self._warm:
                lam = self._y[problem.n_eq:]
                sense = self._sense[problem.n_eq:]
                sense[:] = _INEQUALITY
                sense[lam > 0.0] = _ACTIVE
                sense[lam < 0.0] = _ACTIVE | _LOWER
        return BackendSolution(x=self._x, y=self._y, status=status,
                               iterations=int(info["iterations"]), polished=False,
                               detail=f"exitflag {int(exitflag)}")
