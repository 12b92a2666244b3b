"""Discrete-time, time-varying DCM trajectory planner (paper Sec. 4.2, ref. 36).

Pipeline of :meth:`DCMPlanner.plan`, on a uniform grid of step ``dt`` from ``t0``:

1. Nominal CoP (= eCMP, zero angular momentum) from the foothold poses and phase
   durations: in double support it moves from where it is (the trailing foot) onto the
   leading foot, in single support heel-to-toe over the stance foot (``heel_toe_offset``).
2. Nominal CoM height z(t) = support height + ``com_height``; the support height moves
   with a minimum-jerk polynomial during each double support (stepping up/down).
3. Natural frequency from ω² − ω̇ = (z̈ + g)/(z − z_ecmp) (Eqs. 7-8), integrated backward
   in time from ω = √(g/Δz) at the end of the horizon.
4. VRP = eCMP + g ẑ/(ω² − ω̇) (Eq. 8).
5. Reverse-time integration of Eq. (6) from ξ_T = r_vrp(T): above the final support
   centre when the horizon covers the whole plan. Exact for a VRP that is linear between
   samples and ω constant over a sample (first-order hold).
6. Preview MPC over ``mpc.preview`` seconds from the measured DCM: VRP deviations δr (with
   the same first-order hold, δr = 0 at the end of the window) minimise
   Σ q|δξ|² + w|δr|² + w_d|Δδr|² subject to δξ = 0 at the end of the window, so the
   reference starts exactly at the measured DCM and joins the nominal plan. The solution
   is linear in the initial DCM error; its gain is cached per ω profile (analytic LQ).
7. CoM from the forward integration of Eq. (5) from the measured CoM.

Phase durations are snapped to the ``dt`` grid (each boundary moves by ≤ dt/2).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from math import cos, sin
from typing import Any, Literal, Mapping

import numpy as np

from thor_wbc.dynamics.dcm import DCMFrequencyError, frequency_rate_from_height
from thor_wbc.params import doc, load_params
from thor_wbc.planning.footsteps import FootPose, FootstepPlan, SupportPhase
from thor_wbc.planning.recursion import linear_recursion, riccati_backward


class DCMPlanError(ValueError):
    """The DCM planner input (measured state, plan, parameters) is invalid."""


@dataclass(frozen=True)
class MPCParams:
    """Preview MPC settings (``planner.dcm.mpc``): the window and the weights of
    Σ q|δξ|² + w|δr|² + w_d|Δδr|²; each field's doc is its :func:`~thor_wbc.params.doc` metadata."""

    preview: float = field(metadata=doc(
        "preview window from the measured DCM over which the VRP deviates from the nominal plan (Sec. 4.2); "
        "0: no preview", "s", ge=0))
    dcm_weight: float = field(metadata=doc("q: weight on the DCM deviation δξ from the nominal plan", "1/m²", ge=0))
    vrp_weight: float = field(metadata=doc("w: weight on the VRP deviation δr from the nominal plan", "1/m²", gt=0))
    vrp_rate_weight: float = field(metadata=doc("w_d: weight on the change of δr per time step", "1/m²", ge=0))


@dataclass(frozen=True)
class DCMPlannerParams:
    """DCM planner parameters (``planner.dcm`` in ``params/planner.yaml``); each field's meaning,
    unit and range is its :func:`~thor_wbc.params.doc` metadata (docs/parameters.md)."""

    dt: float = field(metadata=doc("time step of the planned trajectory (Sec. 4.2)", "s", gt=0))
    horizon: float = field(metadata=doc(
        "longest plan; the DCM ends at rest on the VRP at its end (at least dt)", "s", gt=0))
    settle_duration: float = field(metadata=doc(
        "hold on the final support after the final CoP transfer", "s", ge=0))
    gravity: float = field(metadata=doc("g of ω = sqrt(g / Δz) and of the VRP, Eq. (8)", "m/s²", gt=0))
    com_height: float = field(metadata=doc(
        "nominal CoM height Δz above the supporting sole (Sec. 6.1: ~0.9 m)", "m", gt=0))
    heel_toe_offset: float = field(metadata=doc(
        "in single support the CoP moves from −offset to +offset along the stance sole's x axis", "m", ge=0))
    double_support_cop: Literal["ramp", "step"] = field(metadata=doc(
        "CoP in double support: ramp = linear from where it is (the trailing foot) onto the leading foot's "
        "heel point, step = there at the start of the double support", "enum: ramp|step"))
    mpc: MPCParams

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> "DCMPlannerParams":
        mpc = MPCParams(**{k: float(p["mpc"][k]) for k in MPCParams.__dataclass_fields__})
        out = cls(dt=float(p["dt"]), horizon=float(p["horizon"]),
                  settle_duration=float(p["settle_duration"]), gravity=float(p["gravity"]),
                  com_height=float(p["com_height"]), heel_toe_offset=float(p["heel_toe_offset"]),
                  double_support_cop=p["double_support_cop"], mpc=mpc)
        if out.dt <= 0 or out.horizon < out.dt or out.com_height <= 0 or out.gravity <= 0:
            raise DCMPlanError(f"invalid DCM planner params: {out}")
        if out.double_support_cop not in ("ramp", "step"):
            raise DCMPlanError(f"double_support_cop must be 'ramp' or 'step', got {out.double_support_cop!r}")
        if mpc.preview < 0 or mpc.dcm_weight < 0 or mpc.vrp_weight <= 0 or mpc.vrp_rate_weight < 0:
            raise DCMPlanError(f"invalid MPC params: {mpc} (vrp_weight must be > 0)")
        return out

    @classmethod
    def load(cls, path: str | None = None) -> "DCMPlannerParams":
        """Read ``planner.dcm`` from ``params/planner.yaml`` (or ``path``)."""
        return cls.from_params(load_params("planner", path)["dcm"])


@dataclass(frozen=True)
class DCMSample:
    """The reference at one instant (see :class:`DCMTrajectory` for the meanings)."""

    t: float
    xi: np.ndarray
    xi_dot: np.ndarray
    omega: float
    omega_dot: float
    vrp: np.ndarray
    cop: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    com_height: float


_COLUMNS = (("xi", 3), ("xi_dot", 3), ("omega", 1), ("omega_dot", 1), ("vrp", 3), ("cop", 3),
            ("com", 3), ("com_velocity", 3), ("com_height", 1))


@dataclass(frozen=True)
class DCMTrajectory:
    """Time-indexed DCM reference (N+1 samples, world frame, SI units).

    Attributes:
        t: absolute sample times [s] (t[0] = t0, uniform step ``dt``).
        xi: reference DCM ξ_r [m]; ``xi[0]`` equals the measured DCM.
        xi_dot: ξ̇_r = (ω − ω̇/ω)(ξ_r − r_vrp), Eq. (6) [m/s].
        omega, omega_dot: natural frequency ω [1/s] and ω̇ [1/s²].
        vrp: planned VRP (nominal + MPC deviation during the preview) [m].
        cop: nominal CoP = eCMP [m] (z = support height).
        com: CoM from integrating Eq. (5) forward from the measured CoM [m].
        com_velocity: ω(ξ_r − x), Eq. (5) [m/s].
        com_height: nominal CoM height z(t) [m].
        xi_nominal, vrp_nominal: the plan before the preview MPC [m].
        phase_times: snapped absolute start times of ``phases`` plus the end time [s].
        footstep_plan: the plan this trajectory follows (``phases`` gives its support
            phases, plan-relative and unsnapped).
    """

    t: np.ndarray
    xi: np.ndarray
    xi_dot: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    vrp: np.ndarray
    cop: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    com_height: np.ndarray
    xi_nominal: np.ndarray
    vrp_nominal: np.ndarray
    phase_times: np.ndarray
    footstep_plan: FootstepPlan

    @property
    def phases(self) -> tuple[SupportPhase, ...]:
        return self.footstep_plan.phases()

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    def sample(self, t: float) -> DCMSample:
        """Linear interpolation at absolute time ``t`` (held constant outside the plan)."""
        table = self._table()
        n = len(self.t) - 1
        u = (t - self.t[0]) / self.dt if n > 0 else 0.0
        u = min(max(u, 0.0), float(n))
        k = min(int(u), n - 1) if n > 0 else 0
        f = u - k
        row = table[k] if n == 0 else table[k] + f * (table[k + 1] - table[k])
        vals: dict[str, Any] = {}
        i = 0
        for name, width in _COLUMNS:
            vals[name] = float(row[i]) if width == 1 else row[i:i + width].copy()
            i += width
        return DCMSample(t=float(t), **vals)

    def _table(self) -> np.ndarray:
        cached = self.__dict__.get("_table_cache")
        if cached is None:
            cached = np.column_stack([getattr(self, name) for name, _ in _COLUMNS])
            object.__setattr__(self, "_table_cache", cached)
        return cached


@dataclass(frozen=True)
class _Segments:
    """Grid segments of the nominal plan (one per phase, empty phases dropped)."""

    k_start: np.ndarray      # first interval index
    k_end: np.ndarray        # one past the last interval index
    cop_a: np.ndarray        # (S, 3) CoP at the segment start
    cop_b: np.ndarray        # (S, 3) CoP at the segment end
    h_a: np.ndarray          # support height at the start / end [m]
    h_b: np.ndarray
    blend: np.ndarray        # 1: min-jerk height change, 0: constant
    phase_bounds: np.ndarray  # snapped start index of every plan phase + end of the last
    flat: bool               # one support height everywhere


def _min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk blend 10s³−15s⁴+6s⁵ and its first two derivatives w.r.t. s."""
    s2 = s * s
    return (s2 * s * (10.0 - 15.0 * s + 6.0 * s2), s2 * (30.0 - 60.0 * s + 30.0 * s2),
            s * (60.0 - 180.0 * s + 120.0 * s2))


def _vec3(name: str, v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise DCMPlanError(f"{name} must be a finite 3-vector, got {v!r}")
    return a


class DCMPlanner:
    """Time-varying DCM planner (see the module docstring for the pipeline).

    Args:
        params: :class:`DCMPlannerParams`; defaults to ``params/planner.yaml``.
    """

    def __init__(self, params: DCMPlannerParams | None = None) -> None:
        self.params = params if params is not None else DCMPlannerParams.load()
        self._mpc_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------ public
    def plan(self, footstep_plan: FootstepPlan, measured_dcm: Any, measured_com: Any,
             t0: float = 0.0, initial_cop: Any | None = None) -> DCMTrajectory:
        """Plan the DCM reference for ``footstep_plan`` starting now (``t0``).

        Args:
            footstep_plan: footholds and timing; its first phase starts at ``t0``.
            measured_dcm: current DCM ξ [m] (the reference starts exactly there).
            measured_com: current CoM x [m] (start of the forward CoM integration).
            t0: absolute start time [s].
            initial_cop: where the nominal CoP starts (e.g. the previous reference VRP's
                ground point); default: the centre of the two start feet.

        Raises:
            DCMPlanError: non-finite inputs.
            DCMFrequencyError: the height plan gives ω² − ω̇ ≤ 0 or ω ≤ 0.
        """
        xi_m = _vec3("measured_dcm", measured_dcm)
        x_m = _vec3("measured_com", measured_com)
        if not np.isfinite(t0):
            raise DCMPlanError(f"t0 must be finite, got {t0}")
        p = self.params
        dt, g = p.dt, p.gravity
        if initial_cop is None:
            lf, rf = footstep_plan.left_start, footstep_plan.right_start
            initial_cop = ((lf.x + rf.x) / 2, (lf.y + rf.y) / 2, (lf.z + rf.z) / 2)
        cop0 = _vec3("initial_cop", initial_cop)

        seg = self._segments(footstep_plan, cop0)
        n = min(int(round(p.horizon / dt)), int(seg.k_end[-1]))
        k = np.arange(n)
        j = np.searchsorted(seg.k_end, k, side="right")   # segment of each interval
        k_a = seg.k_start[j]
        length = seg.k_end[j] - k_a
        s0 = (k - k_a) / length
        s1 = s0 + 1.0 / length
        cop_a = seg.cop_a[j]
        cop_d = seg.cop_b[j] - cop_a
        cop_start = cop_a + s0[:, None] * cop_d
        cop_end = cop_a + s1[:, None] * cop_d

        if seg.flat:
            # constant CoM height over a level support: ω = √(g/Δz), ω̇ = 0 (closed form)
            w0 = float(np.sqrt(g / p.com_height))
            z = np.full(n + 1, seg.h_a[0] + p.com_height)
            omega = np.full(n + 1, w0)
            omega_dot = np.zeros(n + 1)
            a_nodes = omega
            a_iv = omega[:-1]
            vrp_start = cop_start.copy()
            vrp_start[:, 2] += p.com_height
            vrp_end = cop_end.copy()
            vrp_end[:, 2] += p.com_height
        else:
            z, omega, omega_dot, a_nodes, a_iv, vrp_start, vrp_end = self._vertical(
                seg, j, s0, s1, length, cop_start, cop_end, cop_a, cop_d)

        # reverse-time integration of Eq. (6) with a first-order hold on the VRP
        decay = np.exp(-a_iv * dt)
        rho_a = (vrp_end - vrp_start) / (dt * a_iv[:, None])
        c = vrp_start + rho_a - decay[:, None] * (vrp_end + rho_a)
        xi_nom = linear_recursion(decay[::-1], c[::-1], vrp_end[-1])[::-1]

        vrp_nom = np.vstack([vrp_start, vrp_end[-1:]])
        xi = xi_nom.copy()
        vrp = vrp_nom.copy()
        n_p = min(int(round(p.mpc.preview / dt)), n)
        xi[0] = xi_m
        if n_p > 0:
            gain_r, gain_xi = self._mpc_gains(a_iv[:n_p])
            e0 = xi_m - xi_nom[0]
            vrp[:n_p] += gain_r[:, None] * e0
            xi[1:n_p + 1] += gain_xi[:, None] * e0

        xi_dot = a_nodes[:, None] * (xi - vrp)

        # CoM, Eq. (5), first-order hold on ξ, ω constant per interval
        w_iv = omega[:-1] if seg.flat else 0.5 * (omega[:-1] + omega[1:])
        e_c = np.exp(-w_iv * dt)
        sig_w = (xi[1:] - xi[:-1]) / (dt * w_iv[:, None])
        com = linear_recursion(e_c, xi[1:] - sig_w - e_c[:, None] * (xi[:-1] - sig_w), x_m)
        com_vel = omega[:, None] * (xi - com)

        cop_nodes = np.vstack([cop_start, cop_end[-1:]])
        return DCMTrajectory(t=t0 + dt * np.arange(n + 1), xi=xi, xi_dot=xi_dot, omega=omega,
                             omega_dot=omega_dot, vrp=vrp, cop=cop_nodes, com=com,
                             com_velocity=com_vel, com_height=z, xi_nominal=xi_nom,
                             vrp_nominal=vrp_nom, phase_times=t0 + dt * seg.phase_bounds,
                             footstep_plan=footstep_plan)

    # --------------------------------------------------------------- internals
    def _vertical(self, seg: "_Segments", j: np.ndarray, s0: np.ndarray, s1: np.ndarray,
                  length: np.ndarray, cop_start: np.ndarray, cop_end: np.ndarray,
                  cop_a: np.ndarray, cop_d: np.ndarray) -> tuple[np.ndarray, ...]:
        """Height plan with support-height changes: z(t), ω(t), ω̇(t), a = ω − ω̇/ω, VRP.

        The support height follows a minimum-jerk blend in double support; β = ω² − ω̇ =
        (z̈ + g)/(z − z_ecmp) (Eqs. 7-8) on the nodes and interval mid-points; ω is
        integrated backward from √β at the end (= √(g/Δz) when the height is at rest).
        """
        p = self.params
        dt, g = p.dt, p.gravity
        dur = length * dt
        dh = (seg.h_b - seg.h_a)[j] * seg.blend[j]
        h_a = seg.h_a[j]
        # evaluate at nodes (right limit, plus the final node) and at mid-points
        s_all = np.concatenate((s0, s1[-1:], 0.5 * (s0 + s1)))
        idx = np.concatenate((np.arange(len(j)), [len(j) - 1], np.arange(len(j))))
        b0, _b1, b2 = _min_jerk(s_all)
        dh_all, dur_all = dh[idx], dur[idx]
        z_all = h_a[idx] + p.com_height + dh_all * b0
        zdd_all = dh_all * b2 / dur_all ** 2
        n = len(j)
        zcop_mid = cop_a[:, 2] + (0.5 * (s0 + s1)) * cop_d[:, 2]
        zcop_nodes = np.append(cop_start[:, 2], cop_end[-1, 2])
        zcop_all = np.concatenate((zcop_nodes, zcop_mid))
        beta_all = frequency_rate_from_height(z_all, zdd_all, zcop_all, g)
        beta_nodes, beta_mid = beta_all[:n + 1], beta_all[n + 1:]
        z, zdd = z_all[:n + 1], zdd_all[:n + 1]
        omega = riccati_backward(beta_mid, float(np.sqrt(beta_nodes[-1])), dt)
        if not np.all(omega > 0.0):
            raise DCMFrequencyError(f"planned omega not positive (min {omega.min():.4g})")
        omega_dot = omega * omega - beta_nodes
        a_nodes = beta_nodes / omega                      # ω − ω̇/ω
        a_iv = 0.5 * (a_nodes[:-1] + a_nodes[1:])
        # VRP, Eq. (8): z_vrp = z_ecmp + g/β = z_ecmp + g (z − z_ecmp)/(z̈ + g), both limits
        vrp_start = cop_start.copy()
        vrp_start[:, 2] += g * (z[:-1] - cop_start[:, 2]) / (zdd[:-1] + g)
        vrp_end = cop_end.copy()
        vrp_end[:, 2] += g * (z[1:] - cop_end[:, 2]) / (zdd[1:] + g)
        return z, omega, omega_dot, a_nodes, a_iv, vrp_start, vrp_end

    def _segments(self, plan: FootstepPlan, cop0: np.ndarray) -> "_Segments":
        """Linear CoP segments and support heights per phase, snapped to the dt grid.

        Double support before step i: CoP from where it is onto the stance foot's heel
        point (``ramp``) or there at once (``step``), support height min-jerk to the stance
        foot's z. Single support: heel point → toe point of the stance foot. Final double
        support: to the centre of both feet. Then ``settle_duration`` holding still.
        """
        p = self.params
        delta = p.heel_toe_offset
        ramp = p.double_support_cop == "ramp"
        feet = {"left": plan.left_start, "right": plan.right_start}

        def point(f: FootPose, along: float) -> tuple[float, float, float]:
            return (f.x + along * cos(f.yaw), f.y + along * sin(f.yaw), f.z)

        durs: list[float] = []
        cops: list[tuple[float, float, float]] = [tuple(cop0)]   # segment boundary points
        starts: list[tuple[float, float, float]] = []
        heights: list[float] = [float(cop0[2])]
        blend: list[float] = []
        cop = cops[0]
        for step in plan.steps:
            stance = feet["right" if step.side == "left" else "left"]
            heel, toe = point(stance, -delta), point(stance, delta)
            durs += [step.double_support_duration, step.single_support_duration]
            starts += [cop if ramp else heel, heel]
            cops += [heel, toe]
            heights += [stance.z, stance.z]
            blend += [1.0, 0.0]
            cop = toe
            feet[step.side] = step.pose
        lf, rf = feet["left"], feet["right"]
        centre = ((lf.x + rf.x) / 2, (lf.y + rf.y) / 2, (lf.z + rf.z) / 2)
        durs += [plan.final_double_support_duration, p.settle_duration]
        starts += [cop if ramp else centre, centre]
        cops += [centre, centre]
        heights += [centre[2], centre[2]]
        blend += [1.0, 0.0]
        bounds = np.round(np.cumsum(durs) / p.dt).astype(int)
        k_start = np.concatenate(([0], bounds[:-1]))
        if p.settle_duration > 0 and bounds[-1] == bounds[-2]:
            bounds[-1] += 1
        keep = np.flatnonzero(bounds > k_start)
        cop_b = np.array(cops[1:])
        h = np.array(heights)
        phase_bounds = np.append(k_start[:-1], bounds[-2])
        flat = bool(np.all(h == h[0]) and np.all(cop_b[:, 2] == h[0]) and cop0[2] == h[0])
        return _Segments(k_start[keep], bounds[keep], np.array(starts)[keep], cop_b[keep],
                         h[:-1][keep], h[1:][keep], np.array(blend)[keep], phase_bounds, flat)

    def _mpc_gains(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gains K (P,), M (P,) with δr_k = K_k δξ_0 (k < P) and δξ_k = M_{k-1} δξ_0 (k ≥ 1).

        Discrete exact FOH dynamics: δξ_{k+1} = E_k δξ_k + α_k δr_k + γ_k δr_{k+1},
        E = e^{a dt}, u = 1/(a dt), α = −E + u(E − 1), γ = 1 + u(1 − E), δr_P = 0.
        Minimises Σ_{k=1..P} q δξ_k² + Σ_{k<P} w δr_k² + w_d Σ_k (δr_{k+1} − δr_k)²
        subject to δξ_P = 0 (KKT system solved once per ω profile and cached).
        """
        key = a.tobytes()
        hit = self._mpc_cache.get(key)
        if hit is not None:
            return hit
        mp = self.params.mpc
        dt = self.params.dt
        n_p = a.shape[0]
        big_e = np.exp(a * dt)
        u = 1.0 / (a * dt)
        alpha = -big_e + u * (big_e - 1.0)
        gamma = 1.0 + u * (1.0 - big_e)
        f_vec = np.cumprod(big_e)                                  # e^{Λ_k}, k = 1..P
        inv = np.concatenate(([1.0], 1.0 / f_vec))                 # e^{-Λ_j}, j = 0..P
        rows = np.arange(1, n_p + 1)[:, None]                      # δξ_k
        cols = np.arange(n_p)[None, :]                             # δr_j
        # α_j δr_j enters δξ_k (j < k) with e^{Λ_k − Λ_{j+1}}; γ_{j−1} δr_j (1 ≤ j ≤ k) with e^{Λ_k − Λ_j}
        coef = alpha * inv[1:]
        coef[1:] += gamma[:-1] * inv[1:n_p]
        g_mat = np.where(cols < rows, f_vec[:, None] * coef[None, :], 0.0)
        g_mat[np.arange(n_p - 1), np.arange(1, n_p)] = f_vec[:-1] * gamma[:-1] * inv[1:n_p]
        diff = np.eye(n_p) - np.eye(n_p, k=1)                      # δr_j − δr_{j+1}, δr_P = 0
        hess = mp.dcm_weight * g_mat.T @ g_mat + mp.vrp_weight * np.eye(n_p) \
            + mp.vrp_rate_weight * diff.T @ diff
        kkt = np.zeros((n_p + 1, n_p + 1))
        kkt[:n_p, :n_p] = hess
        kkt[:n_p, n_p] = kkt[n_p, :n_p] = g_mat[-1]
        rhs = np.concatenate((-mp.dcm_weight * g_mat.T @ f_vec, [-f_vec[-1]]))
        sol = np.linalg.solve(kkt, rhs)
        gain_r = sol[:n_p]
        gain_xi = f_vec + g_mat @ gain_r
        if len(self._mpc_cache) > 64:
            self._mpc_cache.clear()
        self._mpc_cache[key] = (gain_r, gain_xi)
        return gain_r, gain_xi
