"""The paper's walking figures from a recorded bag (Sec. 6.2): Figs. 9 (right), 10, 12 and 14.

The stack's own view, as on the hardware: soles, F/T frames and contact corners from the estimated
state (``/state/robot``, eqs. 28-30) through the MJCF's kinematics; measured wrenches and CoP from
the sole F/T sensors; DCM, VRP command (eq. 19), QP contact forces and CoP from the controller's
diagnostics; footholds and desired VRP (eq. 8) from the planner. Single support (``/behavior/status``)
is shaded: grey on the left foot, blue on the right foot.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from thor_wbc.behavior.geometry import yaw_of
from thor_wbc.robot import CONTACT_SITES, FT_SITES, JOINT_NAMES, MODEL_PATH, SOLE_SITES
from thor_wbc.ros.bag import read_bag
from thor_wbc.ros.convert import cdr_stamp_ns
from thor_wbc.ros.typestore import decode, stack_typestore
from thor_wbc.viz.run_plots import PlotError, _t, diag_arrays, diag_row

STREAMS = ("/wbc/diagnostics", "/state/robot", "/ft/left", "/ft/right")
EVENTS = ("/behavior/status", "/planner/footsteps", "/planner/dcm_trajectory")
SAMPLE_NS = 4_000_000
""":data:`STREAMS` (500 Hz) are plotted at 250 Hz: the samples whose stamp is a multiple of 4 ms."""
MIN_LOAD = 30.0
"""A sole carries part of the CoP when its F/T normal force exceeds this [N] (a swing foot reads ~0)."""
SITES = (SOLE_SITES["left"], SOLE_SITES["right"], FT_SITES["left"], FT_SITES["right"],
         *CONTACT_SITES["left"], *CONTACT_SITES["right"])
STANCE = {"swing_right": "left", "single_support_left": "left", "swing_left": "right", "single_support_right": "right"}
SHADE = {"left": ("0.82", "single support on the left foot"), "right": ("#cfe3f7", "single support on the right foot")}


class WalkPlots(list):
    """The PNGs written, in figure order; ``skipped`` maps each figure not drawn to why."""

    def __init__(self) -> None:
        super().__init__()
        self.skipped: dict[str, str] = {}


class Kinematics:
    """World positions of :data:`SITES` and F/T frame orientations from a pelvis pose and joints (MJCF)."""

    def __init__(self) -> None:
        import mujoco
        self.mj = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
        self.data = mujoco.MjData(self.model)
        self.qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in JOINT_NAMES])
        self.sites = np.array([self.model.site(n).id for n in SITES])
        mujoco.mj_kinematics(self.model, self.data)           # zero joints: feet flat under the pelvis
        pos, rot = self.data.site_xpos[self.sites], self.data.site_xmat[self.sites[0]].reshape(3, 3)
        self.sole_height = float((pos[0] - pos[2]) @ rot[:, 2])  # sole plane in the F/T frame (z) [m]
        self.corners = (pos[4:8] - pos[0]) @ rot                  # left sole corners in the sole frame [m]

    def __call__(self, pose: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``pose`` (x, y, z, qw, qx, qy, qz), ``q`` in JOINT_NAMES order → sites (n, 3), F/T rotations (2, 3, 3)."""
        self.data.qpos[:7], self.data.qpos[self.qadr] = pose, q
        self.mj.mj_kinematics(self.model, self.data)
        return self.data.site_xpos[self.sites].copy(), self.data.site_xmat[self.sites[2:4]].reshape(2, 3, 3).copy()


def phases(status: list[tuple[float, str, str]]) -> list[tuple[float, float, str, str]]:
    """``(t, behaviour, state)`` samples → intervals ``(start, end, behaviour, state)`` of constant state."""
    out: list[tuple[float, float, str, str]] = []
    for t, behavior, state in status:
        if out:
            out[-1] = (out[-1][0], t, *out[-1][2:])      # the previous state lasts until now
        if not out or out[-1][2:] != (behavior, state):
            out.append((t, t, behavior, state))
    return out


def footholds(plan) -> list[tuple[int, float, float, float, float]]:
    """A ``FootstepPlan``'s steps as ``(side, x, y, z, yaw)`` (side 0 left, 1 right; sole centre, world)."""
    return [(int(s.side), s.pose.position.x, s.pose.position.y, s.pose.position.z,
             yaw_of(np.array([s.pose.orientation.x, s.pose.orientation.y, s.pose.orientation.z, s.pose.orientation.w])))
            for s in plan.steps]


def load_walk(bag: Path, origin: float | None = None) -> dict:
    """The series of the walking figures (time [s] from sim time ``origin``, default the first
    diagnostics or state sample); keys are absent where the bag lacks the topic."""
    store, kin = stack_typestore(), None
    rows: dict[str, list] = {t: [] for t in (*STREAMS, *EVENTS)}
    for m in read_bag(Path(bag), [*STREAMS, *EVENTS]).messages:
        if m.topic not in rows or (m.topic in STREAMS and cdr_stamp_ns(m.data) % SAMPLE_NS):
            continue   # (read_bag reads every topic when the bag has none of these)
        msg = decode(m.data, m.type, store)
        t = _t(msg.header.stamp)
        if m.topic == "/wbc/diagnostics":
            f = {n: (v.x, v.y, v.z) for n, v in zip(msg.contact_names, msg.contact_forces)}
            rows[m.topic].append((diag_row(msg), [f.get(n, (0.0, 0.0, 0.0)) for n in SITES[4:]]))
        elif m.topic == "/state/robot":
            kin = kin or Kinematics()
            p, o = msg.pelvis_pose.position, msg.pelvis_pose.orientation
            names = list(msg.joint_names)
            q = np.asarray(msg.position)[[names.index(n) for n in JOINT_NAMES]]
            rows[m.topic].append((t, *kin(np.array([p.x, p.y, p.z, o.w, o.x, o.y, o.z]), q),
                                  (msg.com.x, msg.com.y, msg.com.z)))
        elif m.topic.startswith("/ft/"):
            f, tq = msg.wrench.force, msg.wrench.torque
            rows[m.topic].append((t, f.x, f.y, f.z, tq.x, tq.y, tq.z))
        elif m.topic == "/behavior/status":
            rows[m.topic].append((t, msg.behavior, msg.state))
        elif m.topic == "/planner/footsteps":
            rows[m.topic].append((t, msg.goal_id, msg.steps_done, footholds(msg)))
        else:
            rows[m.topic].append((_t(msg.t0), msg.dt, np.array([[v.x, v.y] for v in msg.vrp])))
    starts = [r[0][0] for r in rows["/wbc/diagnostics"][:1]] + [r[0] for r in rows["/state/robot"][:1]]
    if not starts:
        raise PlotError(f"{bag}: neither /wbc/diagnostics nor /state/robot (did the stack run?)")
    t0 = starts[0] if origin is None else origin
    out: dict = {"kin": kin}
    if rows["/wbc/diagnostics"]:
        out["diag"] = diag_arrays([r[0] for r in rows["/wbc/diagnostics"]], t0)
        out["diag"]["forces"] = np.array([r[1] for r in rows["/wbc/diagnostics"]])   # (n, 8, 3) world [N]
    if rows["/state/robot"]:
        r = rows["/state/robot"]
        out["state"] = {"t": np.array([x[0] for x in r]) - t0, "sites": np.array([x[1] for x in r]),
                        "ft_rot": np.array([x[2] for x in r]), "com": np.array([x[3] for x in r])}
    for side in ("left", "right"):
        if rows[f"/ft/{side}"]:
            w = np.array(rows[f"/ft/{side}"])
            out[f"ft_{side}"] = {"t": w[:, 0] - t0, "wrench": w[:, 1:]}
    out["phases"] = [(a - t0, b - t0, beh, st) for a, b, beh, st in phases(rows["/behavior/status"])]
    out["plans"] = sorted(((t - t0, *rest) for t, *rest in rows["/planner/footsteps"]), key=lambda p: p[0])
    segments = sorted(rows["/planner/dcm_trajectory"], key=lambda r: r[0])
    vrp_t, vrp = [], []
    for k, (start, dt, points) in enumerate(segments):   # each plan until the next one starts
        ts = start + dt * np.arange(len(points))
        keep = ts < (segments[k + 1][0] if k + 1 < len(segments) else np.inf)
        vrp_t += [*(ts[keep] - t0), np.nan]
        vrp += [*points[keep], (np.nan, np.nan)]
    if vrp_t:
        out["vrp_ref"] = {"t": np.array(vrp_t), "xy": np.array(vrp).reshape(-1, 2)}
    return out


TOPIC_OF = {"diag": "/wbc/diagnostics", "state": "/state/robot", "ft_left": "/ft/left", "ft_right": "/ft/right"}


def _need(run: dict, what: str, *keys: str) -> None:
    missing = [TOPIC_OF[k] for k in keys if k not in run]
    if missing:
        raise PlotError(f"no {what}: the bag has no {' or '.join(missing)} messages")


def measured_cop(run: dict) -> tuple[np.ndarray, np.ndarray]:
    """CoP from the sole F/T wrenches: per sole the point of its plane without tangential moment,
    averaged over the loaded soles by normal force (Sec. 6.2, Fig. 13); (t, (n, 2) xy, NaN unloaded)."""
    _need(run, "measured CoP", "state", "ft_left", "ft_right")
    st, h = run["state"], run["kin"].sole_height
    t = st["t"]
    num, den = np.zeros((len(t), 2)), np.zeros(len(t))
    for k, side in enumerate(("left", "right")):
        ft = run[f"ft_{side}"]
        w = np.array([np.interp(t, ft["t"], ft["wrench"][:, i]) for i in range(6)]).T
        fz = w[:, 2]
        safe = np.where(np.abs(fz) > 1e-6, fz, 1.0)
        local = np.stack([(h * w[:, 0] - w[:, 4]) / safe, (w[:, 3] + h * w[:, 1]) / safe, np.full(len(t), h)], 1)
        world = st["sites"][:, 2 + k] + np.einsum("nij,nj->ni", st["ft_rot"][:, k], local)
        load = np.where(fz > MIN_LOAD, fz, 0.0)
        num += load[:, None] * world[:, :2]
        den += load
    with np.errstate(invalid="ignore", divide="ignore"):
        return t, np.where(den[:, None] > 0, num / den[:, None], np.nan)


def _shade(ax, run: dict) -> None:
    seen = set()
    for a, b, _, state in run["phases"]:
        side = STANCE.get(state)
        if side:
            color, label = SHADE[side]
            ax.axvspan(a, b, color=color, lw=0, zorder=0, label=None if side in seen else label)
            seen.add(side)


def _fig9(plt, run: dict, path: Path) -> None:
    """Fig. 9 right: desired and estimated DCM, desired VRP (eq. 8), VRP command (eq. 19), measured CoP."""
    _need(run, "DCM or VRP", "diag")
    d = run["diag"]
    try:
        cop = measured_cop(run)
    except PlotError:
        cop = None
    fig, axes = plt.subplots(2, 1, figsize=(12, 7), sharex=True)
    for k, (ax, axis) in enumerate(zip(axes, "xy")):
        _shade(ax, run)
        if "vrp_ref" in run:
            ax.plot(run["vrp_ref"]["t"], run["vrp_ref"]["xy"][:, k], "C3--", lw=1.2, label="desired VRP (plan, eq. 8)")
        ax.plot(d["t"], d["vrp"][:, k], "C3", lw=0.8, alpha=0.7, label="VRP command (eq. 19)")
        if cop is not None:
            ax.plot(cop[0], cop[1][:, k], "C2", lw=0.8, alpha=0.8, label="CoP measured (sole F/T)")
        ax.plot(d["t"], d["dcm_ref"][:, k], "k--", lw=1.3, label="desired DCM ξ_r")
        ax.plot(d["t"], d["dcm"][:, k], "C0", lw=1.5, label="estimated DCM ξ")
        ax.set_ylabel(f"{axis} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8, ncol=4)
    axes[1].set_xlabel("time [s]")
    fig.suptitle("DCM and VRP while walking (cf. paper Fig. 9, right)")
    _save(plt, fig, path)


def qp_wrench(run: dict) -> np.ndarray:
    """(n, 6) left-foot wrench of the QP's contact forces at each diagnostics tick: force and moment
    about the F/T origin, in the F/T frame (as the sensor measures it)."""
    d, st = run["diag"], run["state"]
    i = np.clip(np.searchsorted(st["t"], d["t"]), 0, len(st["t"]) - 1)     # the state each tick answered
    origin, rot, corners, forces = st["sites"][i, 2], st["ft_rot"][i, 0], st["sites"][i, 4:8], d["forces"][:, :4]
    f_world, m_world = forces.sum(axis=1), np.cross(corners - origin[:, None], forces).sum(axis=1)
    return np.concatenate([np.einsum("nji,nj->ni", rot, f_world), np.einsum("nji,nj->ni", rot, m_world)], 1)


def step_window(run: dict) -> tuple[float, float] | None:
    """One step on the left foot as in Fig. 10: the second (or only) single support on it with the double
    supports around it, from the end of the single support before to the start of the next; None without."""
    single = [(a, b, STANCE.get(s)) for a, b, _, s in run["phases"] if STANCE.get(s)]
    left = [k for k, p in enumerate(single) if p[2] == "left"]
    if not left:
        return None
    k = left[min(1, len(left) - 1)]
    a, b, _ = single[k]
    return (single[k - 1][1] if k > 0 else a - 0.5, single[k + 1][0] if k + 1 < len(single) else b + 0.5)


def _fig10(plt, run: dict, path: Path) -> None:
    """Fig. 10: the left foot's wrench optimised by the QP (eqs. 12-18) vs measured by its F/T sensor."""
    _need(run, "left-foot wrench", "diag", "state", "ft_left")
    d, ft, optimised = run["diag"], run["ft_left"], qp_wrench(run)
    window = step_window(run) or (-np.inf, np.inf)
    m_ft, m_d = [(window[0] <= t) & (t <= window[1]) for t in (ft["t"], d["t"])]
    if m_d.sum() < 2:   # the step is not in the diagnostics: the whole run
        window, m_ft, m_d = (-np.inf, np.inf), np.ones(len(ft["t"]), bool), np.ones(len(d["t"]), bool)
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    for k, (ax, name) in enumerate(zip(axes.flat, ("Fx", "Fy", "Fz", "Mx", "My", "Mz"))):
        _shade(ax, run)
        ax.plot(ft["t"][m_ft], ft["wrench"][m_ft, k], "C0", lw=1.0, label="measured (F/T)")
        ax.plot(d["t"][m_d], optimised[m_d, k], "C3", lw=1.2, label="admissible (QP)")
        ax.set_title(f"{name} [{'N' if k < 3 else 'Nm'}]", fontsize=10)
        ax.set_xlim(d["t"][m_d][0], d["t"][m_d][-1])
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(loc="upper left", fontsize=7)
    span = f": one step, {window[0]:.2f} to {window[1]:.2f} s" if np.isfinite(window[0]) else ""
    fig.suptitle(f"left foot wrench in the sole F/T frame (cf. paper Fig. 10){span}")
    _save(plt, fig, path)


def _fig12(plt, run: dict, path: Path) -> None:
    """Fig. 12: estimated 3D sole and CoM paths, planned footholds and where the feet landed."""
    _need(run, "foot or CoM paths", "state")
    st, kin = run["state"], run["kin"]
    fig = plt.figure(figsize=(12, 7))
    ax = fig.add_subplot(projection="3d")
    ax.set_proj_type("ortho")
    ax.view_init(elev=22, azim=-65)
    outline = kin.corners[[0, 1, 3, 2, 0]]                                # toe/heel corners, closed
    # each step of a goal's walk (plan.steps_done + index) where the newest plan put it
    planned = list({(goal, done + j): s for _, goal, done, steps in run["plans"] for j, s in enumerate(steps)}.values())
    for n, (side, x, y, z, yaw) in enumerate(planned):
        c, s_ = np.cos(yaw), np.sin(yaw)
        pts = outline[:, :2] @ np.array([[c, s_], [-s_, c]]) + (x, y)
        ax.plot(pts[:, 0], pts[:, 1], np.full(len(pts), z), color="C0" if side == 0 else "C3", lw=1.0, ls="--",
                label=None if n else "planned footholds (newest plan)")
    landed, errors = [], []
    for a, b, beh, state in run["phases"]:
        if state in ("swing_left", "swing_right"):
            k = 0 if state == "swing_left" else 1
            j = min(np.searchsorted(st["t"], b), len(st["t"]) - 1)
            landed.append(st["sites"][j, k])
            same = [p[1:4] for p in planned if p[0] == k]
            if same:
                errors.append(np.min(np.linalg.norm(np.array(same)[:, :2] - landed[-1][:2], axis=1)))
    for k, (side, color) in enumerate((("left", "C0"), ("right", "C3"))):
        p = st["sites"][:, k]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=color, lw=1.2, label=f"{side} sole centre")
    if landed:
        p = np.array(landed)
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], color="k", marker="x", s=30, label="touchdown (end of swing)")
    com = st["com"]
    ax.plot(com[:, 0], com[:, 1], com[:, 2], "C2", lw=1.5, label="CoM")
    every = np.vstack([com, st["sites"][:, 0], st["sites"][:, 1]])
    lo, hi = every.min(axis=0) - 0.15, every.max(axis=0) + 0.15          # room for the soles
    lo[2], hi[2] = min(0.0, lo[2] + 0.15), hi[2] - 0.1
    ax.set_xlim(lo[0], hi[0]), ax.set_ylim(lo[1], hi[1]), ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo, zoom=1.15)                                 # equal scale on all axes
    ax.yaxis.set_major_locator(plt.MaxNLocator(3))
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", fontsize=8)
    extra = (f": touchdown to the nearest planned foothold {1e2 * np.mean(errors):.1f} cm mean, "
             f"{1e2 * np.max(errors):.1f} cm max ({len(errors)} steps)") if errors else ""
    fig.suptitle(f"estimated swing foot and CoM paths (cf. paper Fig. 12){extra}", fontsize=11)
    _save(plt, fig, path)


def cop_error(run: dict) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 14's series: ‖CoP of the QP's forces − CoP measured by the sole F/T‖ (horizontal) at the
    diagnostics' times; (t, err [m], NaN where no sole is loaded)."""
    _need(run, "optimised CoP", "diag")
    t, cop = measured_cop(run)
    d = run["diag"]
    meas = np.array([np.interp(d["t"], t, cop[:, k], left=np.nan, right=np.nan) for k in range(2)]).T
    return d["t"], np.linalg.norm(d["cop"] - meas, axis=1)


def _fig14(plt, run: dict, path: Path) -> None:
    """Fig. 14: norm of the horizontal error between the QP's CoP and the F/T-measured CoP."""
    _, err = cop_error(run)
    d = run["diag"]
    if not np.isfinite(err).any():
        raise PlotError("no sample with a loaded sole: no measured CoP")
    fig, ax = plt.subplots(figsize=(12, 4))
    _shade(ax, run)
    ax.plot(d["t"], 100 * err, "C0", lw=0.9, label="‖CoP admissible (QP) − CoP measured (F/T)‖")
    ax.set_xlabel("time [s]"), ax.set_ylabel("horizontal CoP error [cm]"), ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"norm horizontal CoP error (cf. paper Fig. 14): mean {100 * np.nanmean(err):.2f} cm, "
                 f"95th percentile {100 * np.nanpercentile(err, 95):.2f} cm", fontsize=10)
    _save(plt, fig, path)


def _save(plt, fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


FIGURES = {"fig9_dcm_vrp": _fig9, "fig10_foot_wrench": _fig10, "fig12_paths": _fig12, "fig14_cop_error": _fig14}


def plot_walk(bag: Path, out_dir: Path, origin: float | None = None) -> WalkPlots:
    """Write ``<out_dir>/<name>.png`` for each of :data:`FIGURES` the bag has the data for; time axes
    from sim time ``origin`` [s] (default: the first diagnostics sample).

    Returns the PNGs written; ``.skipped`` maps each figure left out to the reason (all four when the
    bag has no stack data). Never raises for missing data.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = WalkPlots()
    try:
        run = load_walk(bag, origin)
    except PlotError as exc:
        out.skipped = {name: str(exc) for name in FIGURES}
        return out
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, draw in FIGURES.items():
        try:
            draw(plt, run, out_dir / f"{name}.png")
            out.append(out_dir / f"{name}.png")
        except PlotError as exc:
            plt.close("all")
            out.skipped[name] = str(exc)
    return out
