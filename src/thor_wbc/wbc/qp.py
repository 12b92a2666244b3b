"""The whole-body QP of Sec. 3: Eq. (12) subject to (13)-(16), torques from Eq. (18).

    min_{q̈, ρ}  Σ_t ‖sqrt(W_t)(b_t - J̇_t q̇ - J_t q̈)‖² + λ_q̈‖q̈‖² + λ_ρ‖ρ‖²       (12)
    s.t.        A q̈ + Ȧq̇ = Σ_c W_c β_c ρ_c + w_g                                (13)
                q_lo ≤ q + T q̇ + ½T² q̈ ≤ q_hi                                  (14)
                -τ_max ≤ H_n q̈ - (Σ_c J_cᵀ β_c S_c)_n ρ + C_n ≤ τ_max          (15, 18)
                0 ≤ ρ                                                            (16)

Variables ``x = [q̈ (nv); ρ̃ (4N)]`` with ``ρ = s ρ̃``, ``s = m g / (4N)`` so that the
optimiser sees forces of order one. Everything that depends on the contact set (sizes,
sparsity, the OSQP workspace, the result buffers) lives in a :class:`_Layout` built once
per contact set and cached, so switching between double support (8 contacts), single
support (4) and toe support (2) re-uses the set-up solver. Every tick checks the
solution's accuracy in physical units and reports anything not accurate as not OK.
"""
from __future__ import annotations

import time
from collections.abc import Iterable, Sequence

import numpy as np

from thor_wbc.dynamics.conventions import StateError
from thor_wbc.wbc.backends import (BackendStatus, DaqpBackend, OsqpBackend, QPBackend,
                                   QPProblem)
from thor_wbc.wbc.config import WbcConfig
from thor_wbc.wbc.constraints import (CentroidalDynamicsConstraint, Constraint,
                                      ContactForceBounds, JointLimitConstraint, TickTerms,
                                      TorqueLimitConstraint)
from thor_wbc.wbc.contacts import N_GENERATORS, Contact, ContactKinematics
from thor_wbc.wbc.errors import WbcInputError, WbcSolveError
from thor_wbc.wbc.result import Accuracy, WbcResult, WbcStatus
from thor_wbc.wbc.sparsity import frame_dof_pattern, inertia_pattern
from thor_wbc.wbc.tasks import ContactAccelerationTask, Task

_BACKEND_STATUS = {
    BackendStatus.SOLVED: WbcStatus.OK,
    BackendStatus.INACCURATE: WbcStatus.INACCURATE,
    BackendStatus.INFEASIBLE: WbcStatus.INFEASIBLE,
    BackendStatus.MAX_ITER: WbcStatus.MAX_ITER,
    BackendStatus.FAILED: WbcStatus.FAILED,
}


def make_backend(name: str, config: WbcConfig) -> QPBackend:
    """Backend instance by name (``"osqp"`` or ``"daqp"``) with the configured settings."""
    if name == "osqp":
        return OsqpBackend(config.osqp)
    if name == "daqp":
        return DaqpBackend(config.daqp)
    raise WbcInputError(f"unknown QP backend {name!r} (have 'osqp', 'daqp')")


class _Layout:
    """Everything sized by one contact set and task list: buffers, problem, backend, result."""

    def __init__(self, dyn, config: WbcConfig, contacts: tuple[Contact, ...],
                 tasks: tuple[Task, ...], backend: QPBackend, H_pattern: np.ndarray) -> None:
        nv, n = dyn.nv, dyn.n
        N = len(contacts)
        self.nv, self.N = nv, N
        self.n_rho = n_rho = N_GENERATORS * N
        self.nx = nx = nv + n_rho
        self.tasks = tasks
        self.kin = ContactKinematics(contacts, dyn)
        self.force_scale = dyn.mass * config.gravity / max(n_rho, 1)
        self.lambda_qdd = config.lambda_qdd

        # friction generators, Eq. (11): block-diagonal (3N, 4N), and their world directions
        self.B = np.zeros((3 * N, n_rho))
        for i, c in enumerate(contacts):
            self.B[3 * i: 3 * i + 3, 4 * i: 4 * i + 4] = c.basis
        self.beta_T = np.ascontiguousarray(self.B.T @ np.tile(np.eye(3), (N, 1)))  # (4N, 3)
        self.owner = np.repeat(np.arange(N), N_GENERATORS)
        self.JTB = np.zeros((nv, n_rho))
        self.Wbeta = np.zeros((6, n_rho))
        self.Wbeta[:3] = self.beta_T.T
        self._arm = np.zeros((n_rho, 3))
        self._tmp = np.zeros(n_rho)

        # stacked task rows (Eq. 17)
        sizes = [t.nrows for t in tasks]
        bounds = np.concatenate(([0], np.cumsum(sizes))).astype(int)
        self.task_slices = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
        self.Jt = np.zeros((bounds[-1], nv))
        self.rt = np.zeros(bounds[-1])
        self.Pqq = np.zeros((nv, nv))
        self._Pqq_diag = self.Pqq.reshape(-1)[:: nv + 1]  # strided view of the diagonal

        # constraints, Eqs. (13)-(16)
        JTB_pattern = np.zeros((nv, n_rho), bool)
        for i, c in enumerate(contacts):
            JTB_pattern[frame_dof_pattern(dyn.model, dyn.frame_id(c.frame)), 4 * i: 4 * i + 4] = True
        self.constraints: tuple[Constraint, ...] = (
            CentroidalDynamicsConstraint(nv, n_rho, dyn.mass, config.gravity),
            JointLimitConstraint(dyn.q_lower, dyn.q_upper, config.horizon),
            TorqueLimitConstraint(dyn.tau_max, H_pattern, JTB_pattern),
            ContactForceBounds(nv, n_rho),
        )
        rows = np.concatenate(([0], np.cumsum([c.nrows for c in self.constraints]))).astype(int)
        self.con_slices = [slice(a, b) for a, b in zip(rows[:-1], rows[1:])]
        self.problem = QPProblem.zeros(nx, int(rows[-1]), n_eq=6)
        self.problem.P_pattern[:nv, :nv] = True
        self.problem.P_pattern[np.arange(nv, nx), np.arange(nv, nx)] = True
        for con, sl in zip(self.constraints, self.con_slices):
            con.pattern(self.problem.G_pattern[sl])
        # constant part of P: λ_ρ s² on the ρ̃ block (Eq. 12)
        rho_diag = np.arange(nv, nx)
        self.problem.P[rho_diag, rho_diag] = config.lambda_rho * self.force_scale ** 2
        self.terms = TickTerms(dyn=dyn, q=np.zeros(dyn.nq), v=np.zeros(nv), JTB=self.JTB,
                               Wbeta=self.Wbeta, force_scale=self.force_scale)
        self.backend = backend
        self.is_setup = False
        self.fallback: QPBackend | None = None
        self.fallback_is_setup = False

        # result buffers and accuracy scratch
        self.result = WbcResult(qdd=np.zeros(nv), rho=np.zeros(n_rho), forces=np.zeros((N, 3)),
                                tau=np.zeros(n), contact_frames=self.kin.frames,
                                contact_positions=self.kin.r,
                                backend=backend.name)
        self._eq_res = np.zeros(6)
        self._wrench = np.zeros(6)
        self._tau_tmp = np.zeros(n)
        self._Px = np.zeros(nx)
        self._Gty = np.zeros(nx)
        self._scratch = np.zeros(nx)
        m = self.problem.m
        self._Gx, self._slack, self._ypos = np.zeros(m), np.zeros(m), np.zeros(m)

    def fill(self, dyn) -> None:
        """Assemble P, q, G, l, u of this tick in place (dynamics already updated)."""
        kin, prob = self.kin, self.problem
        kin.update(dyn)
        # Σ_c J_cᵀ β_c S_c (Eq. 18) and Σ_c W_c β_c S_c (Eq. 13)
        np.dot(kin.J.T, self.B, out=self.JTB)
        np.take(kin.r, self.owner, axis=0, out=self._arm)
        self._arm -= dyn.com
        a, b, W, tmp = self._arm, self.beta_T, self.Wbeta, self._tmp
        for row, (i, j) in zip((3, 4, 5), ((1, 2), (2, 0), (0, 1))):  # (r_c - x) × β
            np.multiply(a[:, i], b[:, j], out=W[row])
            np.multiply(a[:, j], b[:, i], out=tmp)
            W[row] -= tmp
        # cost, Eq. (12)
        for task, sl in zip(self.tasks, self.task_slices):
            task.fill(dyn, kin, self.Jt[sl], self.rt[sl])
        np.dot(self.Jt.T, self.Jt, out=self.Pqq)
        self._Pqq_diag += self.lambda_qdd
        prob.P[: self.nv, : self.nv] = self.Pqq
        np.dot(self.Jt.T, self.rt, out=prob.q[: self.nv])
        np.negative(prob.q[: self.nv], out=prob.q[: self.nv])
        # constraints, Eqs. (13)-(16)
        for con, sl in zip(self.constraints, self.con_slices):
            con.fill(self.terms, prob.G[sl], prob.l[sl], prob.u[sl])

    def unpack(self, dyn, x: np.ndarray) -> None:
        """q̈_a, ρ_a, f_c and τ_a (lower rows of Eq. 18) from the scaled solution."""
        res = self.result
        res.qdd[:] = x[: self.nv]
        np.multiply(x[self.nv:], self.force_scale, out=res.rho)
        np.dot(self.B, res.rho, out=res.forces.reshape(-1))
        np.dot(dyn.H[6:], res.qdd, out=res.tau)
        np.dot(self.JTB[6:], res.rho, out=self._tau_tmp)
        res.tau -= self._tau_tmp
        res.tau += dyn.C[6:]

    def check(self, dyn, x: np.ndarray, y: np.ndarray, acc: Accuracy) -> None:
        """Accuracy figures of the solution, physical units (see :class:`Accuracy`)."""
        res, prob, mx, ab = self.result, self.problem, _MAX, np.abs
        centroidal, torques = self.constraints[0], self.constraints[2]
        # Eq. (13): A q̈ + Ȧq̇ - Σ W_c f_c - w_g
        e = self._eq_res
        np.dot(dyn.A, res.qdd, out=e)
        e += dyn.Adot_v
        e -= centroidal.w_g
        np.dot(self.Wbeta, res.rho, out=self._wrench)
        e -= self._wrench
        ab(e, out=e)
        acc.centroidal_force = float(mx(e[:3]))
        acc.centroidal_moment = float(mx(e[3:]))
        acc.force_bound = max(0.0, -float(_MIN(res.rho))) if self.n_rho else 0.0
        t = self._tau_tmp
        ab(res.tau, out=t)
        t -= torques.tau_max
        acc.torque_limit = max(0.0, float(mx(t)))
        sl, qdd_j = self.con_slices[1], res.qdd[6:]
        np.subtract(prob.l[sl], qdd_j, out=t)
        low = float(mx(t))
        np.subtract(qdd_j, prob.u[sl], out=t)
        acc.joint_limit = max(0.0, low, float(mx(t)))
        # stationarity P x + q + Gᵀ y = 0 (OSQP/DAQP sign convention), relative to its terms
        px, gty = self._Px, self._Gty
        np.dot(prob.P, x, out=px)
        np.dot(prob.G.T, y, out=gty)
        scale = max(float(mx(ab(px, out=self._scratch))), float(mx(ab(prob.q, out=self._scratch))),
                    float(mx(ab(gty, out=self._scratch))), 1.0)
        px += prob.q
        px += gty
        acc.dual_residual = float(mx(ab(px, out=px))) / scale
        # complementarity: a multiplier may be non-zero only on the bound it is at,
        # |y_i| * min(distance of G_i x to that bound, 1), relative to the same scale
        gx, d = self._Gx, self._slack
        np.dot(prob.G, x, out=gx)
        np.subtract(prob.u, gx, out=d)
        np.minimum(d, 1.0, out=d)  # rows are O(1); caps "no bound" (1e30) distances
        np.multiply(d, np.maximum(y, 0.0, out=self._ypos), out=d)
        np.subtract(gx, prob.l, out=gx)
        np.minimum(gx, 1.0, out=gx)
        np.multiply(gx, np.minimum(y, 0.0, out=self._ypos), out=gx)
        d -= gx
        acc.complementarity = float(mx(ab(d[prob.n_eq:], out=d[prob.n_eq:]))) / scale


_MAX, _MIN = np.maximum.reduce, np.minimum.reduce


class WholeBodyQP:
    """Floating-base inverse dynamics as one QP (Sec. 3), tasks and contacts set between ticks.

    Args:
        dyn: robot dynamics following :class:`thor_wbc.wbc.protocol.RobotModel`
            (e.g. ``RobotDynamics.from_mjcf()``).
        config: :class:`WbcConfig` (from ``params/wbc_controller.yaml``).
        tasks: motion tasks of Eq. (12) (momentum, joints, frames); the contact-point
            acceleration task is added automatically (:attr:`contact_task`).
        backend: ``"osqp"`` or ``"daqp"``; default ``config.backend``.
        fallback: backend that re-solves a tick whose primary answer fails the accuracy
            check (``""``: none; default ``config.fallback``; the primary's own name: the other
            backend, since the same one would only repeat its answer). ``result.fallback_used``
            and ``result.message`` say when it did.

    Typical tick::

        qp.set_contacts(["l_toe_outer", ...])      # only when the contact set changes
        qp.task("momentum_rate").set_target(hdot_d)
        result = qp.solve(q, v)                    # raises WbcSolveError if not accurate
    """

    def __init__(self, dyn, config: WbcConfig, tasks: Iterable[Task] = (),
                 backend: str | None = None, fallback: str | None = None) -> None:
        self.dyn = dyn
        self.config = config
        self.backend_name = backend or config.backend
        make_backend(self.backend_name, config)  # validate the name early
        self.fallback_name = fallback if fallback is not None else config.fallback
        if self.fallback_name == self.backend_name:
            self.fallback_name = "daqp" if self.backend_name == "osqp" else "osqp"
        if self.fallback_name:
            make_backend(self.fallback_name, config)
        self.contact_task = ContactAccelerationTask(config.contact_weight)
        self._tasks: dict[str, Task] = {}
        for t in tasks:
            self.add_task(t)
        self._H_pattern = inertia_pattern(dyn.model)
        self._layouts: dict[tuple, _Layout] = {}
        self._layout: _Layout | None = None
        self._contacts: tuple[Contact, ...] = ()
        if dyn.nq != dyn.nv + 1 or dyn.nv != dyn.n + 6:
            raise WbcInputError(f"expected a free-flyer model with 1-DOF joints, got nq={dyn.nq}, "
                                f"nv={dyn.nv}, n={dyn.n}")

    # ---- tasks and contacts -------------------------------------------------------------
    def add_task(self, task: Task) -> None:
        """Add a motion task (its name must be unique). Invalidates the cached layouts."""
        if task.name in self._tasks or task.name == self.contact_task.name:
            raise WbcInputError(f"a task named {task.name!r} already exists")
        frame = getattr(task, "frame", None)
        if frame is not None and not self.dyn.model.existFrame(frame):
            raise WbcInputError(f"task {task.name!r}: unknown frame {frame!r}")
        self._tasks[task.name] = task
        self._layouts = {}
        self._layout = None

    def remove_task(self, name: str) -> Task:
        """Remove and return the task ``name``. Invalidates the cached layouts."""
        try:
            task = self._tasks.pop(name)
        except KeyError:
            raise WbcInputError(f"no task named {name!r} (have {sorted(self._tasks)})") from None
        self._layouts = {}
        self._layout = None
        return task

    def task(self, name: str) -> Task:
        """The task called ``name`` (to set its target or weights)."""
        try:
            return self._tasks[name]
        except KeyError:
            raise WbcInputError(f"no task named {name!r} (have {sorted(self._tasks)})") from None

    @property
    def tasks(self) -> tuple[Task, ...]:
        return tuple(self._tasks.values())

    @property
    def contacts(self) -> tuple[Contact, ...]:
        return self._contacts

    def set_contacts(self, contacts: Sequence[str | Contact]) -> None:
        """Set the active contact points (names use the default μ and normal).

        The first use of a contact set sets up its solver (about a millisecond); later uses
        re-use it.
        The next solve is warm-started from the last solution (forces mapped by name).
        """
        resolved = tuple(c if isinstance(c, Contact) else
                         Contact(c, self.config.mu, self.config.normal) for c in contacts)
        frames = [c.frame for c in resolved]
        if len(set(frames)) != len(frames):
            raise WbcInputError(f"duplicate contact frames in {frames}")
        for f in frames:
            if not self.dyn.model.existFrame(f):
                raise WbcInputError(f"unknown contact frame {f!r}")
        previous = self._layout
        self._contacts = resolved
        self._layout = self._get_layout(resolved)
        if previous is not None and previous is not self._layout and previous.is_setup:
            self._transfer_warm_start(previous, self._layout)

    def _get_layout(self, contacts: tuple[Contact, ...]) -> _Layout:
        key = tuple(c.key for c in contacts)
        layout = self._layouts.get(key)
        if layout is None:
            contact_task = self.contact_task.resized(len(contacts))
            tasks = (*self._tasks.values(), contact_task)
            layout = _Layout(self.dyn, self.config, contacts, tasks,
                             make_backend(self.backend_name, self.config), self._H_pattern)
            self._layouts[key] = layout
        return layout

    @staticmethod
    def _transfer_warm_start(old: _Layout, new: _Layout) -> None:
        if not new.is_setup or not hasattr(new.backend, "warm_start"):
            return
        x = np.zeros(new.nx)
        x[: new.nv] = old.result.qdd
        old_index = {f: i for i, f in enumerate(old.kin.frames)}
        for j, f in enumerate(new.kin.frames):
            i = old_index.get(f)
            if i is not None:
                x[new.nv + 4 * j: new.nv + 4 * j + 4] = old.result.rho[4 * i: 4 * i + 4] / new.force_scale
        new.backend.warm_start(x, np.zeros(new.problem.m))

    # ---- the tick --------------------------------------------------------------------------
    def solve(self, q: np.ndarray, v: np.ndarray, raise_on_failure: bool = True) -> WbcResult:
        """Update the dynamics at (q, v), assemble and solve the QP, check and return the result.

        Args:
            q: (nq,) configuration [x, y, z, qx, qy, qz, qw, joints] (pinocchio), m and rad.
            v: (nv,) velocity [base linear, base angular (local frame), joints], m/s, rad/s.
            raise_on_failure: raise :class:`WbcSolveError` when the status is not OK
                (otherwise return the result with its status set).

        Raises:
            WbcInputError: bad q/v or no contact set.
            WbcSolveError: infeasible, iteration limit or accuracy limits exceeded.
        """
        layout = self._layout
        if layout is None:
            raise WbcInputError("set_contacts() must be called before solve() (may be empty)")
        dyn = self.dyn
        res = layout.result
        timing = res.timing
        t0 = time.perf_counter_ns()
        try:
            dyn.update(q, v)        # checks q and v (shape, NaN/inf, quaternion norm)
        except StateError as exc:
            raise WbcInputError(f"QP state: {exc}") from None
        t1 = time.perf_counter_ns()
        layout.terms.q[:] = q
        layout.terms.v[:] = v
        layout.fill(dyn)
        if not layout.is_setup:
            layout.backend.setup(layout.problem)
            layout.is_setup = True
        t2 = time.perf_counter_ns()
        sol = layout.backend.solve(layout.problem)
        t3 = time.perf_counter_ns()
        status, message = self._judge(layout, sol, layout.backend.name)
        res.backend, res.fallback_used = layout.backend.name, False
        res.iterations, res.polished = sol.iterations, sol.polished
        t4 = time.perf_counter_ns()
        if status is not WbcStatus.OK and self.fallback_name:
            # the primary backend's answer is not accurate: solve the same problem exactly
            if layout.fallback is None:
                layout.fallback = make_backend(self.fallback_name, self.config)
                layout.fallback.setup(layout.problem)
            sol = layout.fallback.solve(layout.problem)
            status, fb_message = self._judge(layout, sol, layout.fallback.name)
            message = f"{message}; fallback {fb_message or 'ok'}"
            res.backend, res.fallback_used = layout.fallback.name, True
            res.iterations, res.polished = sol.iterations, sol.polished
            if status is WbcStatus.OK and hasattr(layout.backend, "warm_start"):
                layout.backend.warm_start(sol.x, sol.y)  # restart the primary from the exact answer
        t5 = time.perf_counter_ns()
        res.status, res.message = status, message
        timing.dynamics_ns, timing.assembly_ns = t1 - t0, t2 - t1
        timing.solve_ns, timing.check_ns = (t3 - t2) + (t5 - t4), t4 - t3
        if raise_on_failure and status is not WbcStatus.OK:
            raise WbcSolveError(f"whole-body QP {status.value}: {message}", res)
        return res

    def _judge(self, layout: _Layout, sol, name: str) -> tuple[WbcStatus, str]:
        """Unpack and check a backend solution; status OK only if every accuracy limit holds."""
        res = layout.result
        status = _BACKEND_STATUS[sol.status]
        message = "" if status is WbcStatus.OK else f"{name}: {sol.detail}"
        if status in (WbcStatus.OK, WbcStatus.INACCURATE, WbcStatus.MAX_ITER):
            layout.unpack(self.dyn, sol.x)
            layout.check(self.dyn, sol.x, sol.y, res.accuracy)
            if status is WbcStatus.OK:
                bad = self._accuracy_violations(res.accuracy)
                if bad:
                    status = WbcStatus.INACCURATE
                    message = f"{name}: accuracy limits exceeded: " + ", ".join(bad)
        else:
            res.accuracy = Accuracy()
        return status, message

    def _accuracy_violations(self, acc: Accuracy) -> list[str]:
        lim = self.config.accuracy
        bad = []
        for name in ("centroidal_force", "centroidal_moment", "force_bound", "torque_limit",
                     "joint_limit", "dual_residual", "complementarity"):
            value, limit = getattr(acc, name), getattr(lim, name)
            if not value <= limit:  # also catches NaN
                bad.append(f"{name}={value:.3g}>{limit:.3g}")
        return bad

    @property
    def problem(self) -> QPProblem:
        """The current contact set's dense QP (for cross-checks; overwritten each tick)."""
        if self._layout is None:
            raise WbcInputError("no contact set")
        return self._layout.problem

    def __repr__(self) -> str:
        return (f"WholeBodyQP(backend={self.backend_name!r}, tasks={list(self._tasks)}, "
                f"contacts={[c.frame for c in self._contacts]})")
