"""A SIGINT that arrives while OSQP iterates reaches the process's handler (OSQP used to swallow
it: a node busy solving ignored the runner's stop until it was killed)."""
from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from thor_wbc.wbc.backends.base import QPProblem
from thor_wbc.wbc.backends.osqp_backend import OsqpBackend


class Interrupted(Exception):
    pass


def _slow_problem(n: int = 400) -> QPProblem:
    """A sparse QP that OSQP cannot solve to 1e-12 quickly: nearly all of a solve is ADMM
    iterations (where OSQP listens for SIGINT), the refactorisation is cheap."""
    rng = np.random.default_rng(0)
    prob = QPProblem.zeros(n, n, n_eq=0)
    idx = np.arange(n)
    prob.P[idx, idx] = rng.uniform(1e-3, 1.0, size=n)
    prob.P_pattern[idx, idx] = True
    for k in range(n):
        cols = rng.choice(n, size=4, replace=False)
        prob.G[k, cols] = rng.normal(size=4)
        prob.G_pattern[k, cols] = True
    prob.q[:] = rng.normal(size=n) * 10.0
    prob.l[:], prob.u[:] = -1.0, 1.0
    return prob


def test_sigint_during_a_solve_reaches_the_handler():
    prob = _slow_problem()
    backend = OsqpBackend({"eps_abs": 1e-14, "eps_rel": 1e-14, "max_iter": 5000, "polishing": False,
                           "warm_starting": False, "check_termination": 0})
    backend.setup(prob)
    start = time.perf_counter()
    backend.solve(prob)
    solve_s = time.perf_counter() - start

    def handler(signum, frame):
        raise Interrupted

    previous = signal.signal(signal.SIGINT, handler)
    timer = threading.Timer(max(0.05, 3 * solve_s), os.kill, (os.getpid(), signal.SIGINT))
    try:
        timer.start()
        with pytest.raises(Interrupted):
            deadline = time.monotonic() + 10.0 + 20 * solve_s   # the fix: back within one solve
            while time.monotonic() < deadline:
                prob.q[0] += 1e-3          # a new problem each time (no instant warm answer)
                backend.solve(prob)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)


def test_sigint_after_the_last_check_of_a_solve_is_handed_on_too(monkeypatch):
    """A signal OSQP caught too late to stop the iterations (the solve still ends solved) is
    read from OSQP's own flag and reaches the handler all the same."""
    from thor_wbc.wbc.backends import osqp_backend

    assert osqp_backend._OSQP_INTERRUPTED is not None, "the pinned OSQP exports osqp_is_interrupted"
    prob = _slow_problem(20)
    backend = OsqpBackend({"max_iter": 4000})
    backend.setup(prob)
    assert backend.solve(prob).status.name == "SOLVED"
    caught = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        monkeypatch.setattr(osqp_backend, "_OSQP_INTERRUPTED", lambda: 2)   # as after a late SIGINT
        assert backend.solve(prob).status.name == "SOLVED"
        assert caught == [signal.SIGINT]
        monkeypatch.undo()
        backend.solve(prob)
        assert caught == [signal.SIGINT], "a clean solve raises nothing"
    finally:
        signal.signal(signal.SIGINT, previous)
