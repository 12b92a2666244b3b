"""Plots of a recorded run in the style of the paper's Fig. 8 (DCM, VRP, CoP, torques).

From a bag of the standing/walking stack: the controller's diagnostics (measured and
reference DCM, commanded VRP, admissible CoP), the active contacts (support region along x
and y, as the band between the extreme contact points) and the joint torque setpoints.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros.bag import read_bag
from thor_wbc.ros.typestore import decode, stack_typestore

TOPICS = ("/wbc/diagnostics", "/behavior/contacts", "/joint_command")
LEG_JOINTS = JOINT_NAMES[:12]


class PlotError(RuntimeError):
    """The bag lacks the topics a plot needs."""


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def diag_row(msg) -> tuple[float, ...]:
    """One ``ControllerDiagnostics`` sample: stamp [s], then x, y of ξ, ξ_r, VRP (eq. 19), CoP."""
    return (_t(msg.header.stamp), *(v for p in (msg.dcm, msg.dcm_reference, msg.vrp_command, msg.cop_admissible)
                                    for v in (p.x, p.y)))


def diag_arrays(rows: list[tuple[float, ...]], t0: float) -> dict[str, np.ndarray]:
    """:func:`diag_row` samples as arrays ``t`` (from ``t0``), ``dcm``, ``dcm_ref``, ``vrp``, ``cop`` ((n, 2))."""
    d = np.array(rows)
    return {"t": d[:, 0] - t0, "dcm": d[:, 1:3], "dcm_ref": d[:, 3:5], "vrp": d[:, 5:7], "cop": d[:, 7:9]}


def load_run(bag: Path, origin: float | None = None) -> dict[str, np.ndarray]:
    """Time series of a run, as arrays; time [s] from sim time ``origin`` [s] (default: the first
    diagnostics sample's stamp)."""
    store = stack_typestore()
    contents = read_bag(Path(bag), list(TOPICS))
    diag, support, torque = [], [], []
    for m in contents.messages:
        msg = decode(m.data, m.type, store)
        if m.topic == "/wbc/diagnostics":
            diag.append(diag_row(msg))
        elif m.topic == "/behavior/contacts":
            pts = np.array([[q.x, q.y] for q, a in zip(msg.positions, msg.active) if a])
            if len(pts):
                support.append((_t(msg.header.stamp), *pts.min(axis=0), *pts.max(axis=0)))
        else:
            index = [list(msg.joint_names).index(n) for n in LEG_JOINTS]
            torque.append((_t(msg.header.stamp), *np.asarray(msg.effort)[index]))
    if not diag:
        raise PlotError(f"{bag}: no /wbc/diagnostics messages (is the controller running?)")
    t0 = diag[0][0] if origin is None else origin
    out = diag_arrays(diag, t0)
    if support:
        s = np.array(support)
        out["support_t"], out["support_min"], out["support_max"] = s[:, 0] - t0, s[:, 1:3], s[:, 3:5]
    if torque:
        q = np.array(torque)
        out["torque_t"], out["torque"] = q[:, 0] - t0, q[:, 1:]
    return out


def event_marks(events: dict[str, float]) -> list[tuple[float, str]]:
    """One mark per event time: (t [s], the numbers of the events at t, e.g. ``"4,5"``).

    ``events`` maps labels ``"<number>: <text>"`` to times; events at the same time (to 10 ms) share
    a mark, so their numbers do not print over each other.
    """
    marks: dict[float, list[str]] = {}
    for label, t in events.items():
        marks.setdefault(round(float(t), 2), []).append(label.split(":")[0])
    return [(t, ",".join(numbers)) for t, numbers in marks.items()]


def plot_run(bag: Path, out: Path, title: str = "", events: dict[str, float] | None = None,
             origin: float | None = None) -> Path:
    """Write a PNG like Fig. 8: x and y of DCM/VRP/CoP with the support region, and leg torques.

    Args:
        events: labelled times [s since ``origin``] drawn as vertical lines.
        origin: sim time [s] of the time axis' zero (default: the first diagnostics sample, which
            is later than the run's start when the recorder started after the stack).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = load_run(bag, origin)
    fig, axes = plt.subplots(3, 1, figsize=(11, 10), sharex=True)
    for k, (ax, axis) in enumerate(zip(axes[:2], "xy")):
        if "support_t" in run:
            t_s = np.append(run["support_t"], run["t"][-1])
            lo = np.append(run["support_min"][:, k], run["support_min"][-1, k])
            hi = np.append(run["support_max"][:, k], run["support_max"][-1, k])
            ax.fill_between(t_s, lo, hi, step="post", color="0.85", label="support region (contacts)")
        ax.plot(run["t"], run["dcm_ref"][:, k], "k--", lw=1.2, label="DCM reference ξ_r")
        ax.plot(run["t"], run["dcm"][:, k], "C0", lw=1.4, label="DCM ξ (estimated)")
        ax.plot(run["t"], run["vrp"][:, k], "C3", lw=1.0, label="VRP command (eq. 19)")
        ax.plot(run["t"], run["cop"][:, k], "C2", lw=1.0, label="CoP (admissible)")
        ax.set_ylabel(f"{axis} [m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=3)
    if "torque" in run:
        for j, name in enumerate(LEG_JOINTS):
            axes[2].plot(run["torque_t"], run["torque"][:, j], lw=0.9, label=name)
        axes[2].legend(loc="upper right", fontsize=7, ncol=6)
    axes[2].set_ylabel("leg torque setpoints [Nm]")
    axes[2].set_xlabel("time [s]")
    axes[2].grid(alpha=0.3)
    # each event: a dotted line with its number on every plot, and the full label in a list
    # above the top plot (labels written at the lines would overlap where events are close)
    marks = event_marks(events or {})
    for ax in axes:
        for t, numbers in marks:
            ax.axvline(t, color="m", lw=1, ls=":")
            ax.text(t, 1.0, f" {numbers}", color="m", va="top", fontsize=8, transform=ax.get_xaxis_transform())
    if events:
        # no-break spaces inside an entry: the list wraps between events, never inside one
        listing = "   ".join(f"{label} ({t:.1f} s)".replace(" ", "\u00a0") for label, t in events.items())
        axes[0].set_title("\n".join(textwrap.wrap(listing, 150)), color="m", fontsize=8, loc="left")
    fig.suptitle(title or f"run {Path(bag).name}: DCM tracking (cf. paper Fig. 8)")
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
