#!/usr/bin/env python3
"""Plot a planned walk: footholds, CoP, VRP, DCM and CoM (top view) and their time series.

Usage: ``scripts/plot_dcm_plan.py [--out out/dcm_plan.png] [--goal X Y YAW]
[--platform X0 HEIGHT]``. Plans from standing with the parameters of
``params/planner.yaml`` (the horizon is extended to cover the whole walk), onto a platform
(ground at HEIGHT for x > X0, default 0.1 m from x = 0.35 m; ``--platform 0 0`` for level
ground) and with a measured DCM slightly off the nominal plan so the preview MPC shows.
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from thor_wbc.params import REPO_ROOT  # noqa: E402
from thor_wbc.planning import (DCMPlanner, DCMPlannerParams, FootstepParams,  # noqa: E402
                               FootstepPlanner, foot_corners)

COLORS = {"cop": "tab:green", "vrp": "tab:red", "xi": "tab:blue", "com": "black"}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "out" / "dcm_plan.png")
    parser.add_argument("--goal", type=float, nargs=3, default=(0.6, 0.1, 0.5),
                        metavar=("X", "Y", "YAW"), help="stance-centre goal [m, m, rad]")
    parser.add_argument("--platform", type=float, nargs=2, default=(0.35, 0.1), metavar=("X0", "HEIGHT"),
                        help="ground height HEIGHT [m] for x > X0 [m]")
    args = parser.parse_args(argv)
    x0, height = args.platform

    fparams = FootstepParams.load()
    plan = FootstepPlanner(fparams).plan(tuple(args.goal), (0.0, 0.1, 0.0), (0.0, -0.1, 0.0),
                                              terrain=lambda x, y: height if x > x0 else 0.0)
    dparams = DCMPlannerParams.load()
    dparams = dataclasses.replace(dparams, horizon=max(dparams.horizon, plan.duration + 1.0))
    com_h = dparams.com_height
    xi0 = np.array([0.0, 0.0, com_h])
    traj = DCMPlanner(dparams).plan(plan, xi0 + np.array([-0.02, 0.015, 0.0]), xi0)
    t = traj.t - traj.t[0]

    fig = plt.figure(figsize=(14, 11), layout="constrained")
    grid = fig.add_gridspec(3, 2, height_ratios=[1.5, 1.0, 1.0])
    top = fig.add_subplot(grid[0, :])
    for foot, ls in [(plan.left_start, "--"), (plan.right_start, "--")]:
        top.add_patch(Polygon(foot_corners(foot, fparams.foot_length, fparams.foot_width),
                              closed=True, fill=False, ls=ls, ec="0.5"))
    for i, step in enumerate(plan.steps):
        col = "tab:purple" if step.side == "left" else "tab:orange"
        top.add_patch(Polygon(foot_corners(step, fparams.foot_length, fparams.foot_width), closed=True,
                              fc=col, alpha=0.18, ec=col))
        top.annotate(f"{i + 1}" + (f"\nz={step.z:.2f}" if step.z else ""), (step.x, step.y),
                     xytext=(0, -22), textcoords="offset points", ha="center", va="center",
                     fontsize=9, color="0.2", fontweight="bold")
    top.plot(traj.cop[:, 0], traj.cop[:, 1], color=COLORS["cop"], lw=5, alpha=0.45, label="CoP (nominal)")
    top.plot(traj.vrp[:, 0], traj.vrp[:, 1], color=COLORS["vrp"], lw=1.2, ls="--", label="VRP (planned)")
    top.plot(traj.xi[:, 0], traj.xi[:, 1], color=COLORS["xi"], lw=1.6, label="DCM ξ_r")
    top.plot(traj.com[:, 0], traj.com[:, 1], color=COLORS["com"], lw=1.2, ls=":", label="CoM")
    top.plot(*traj.xi[0, :2], "o", color=COLORS["xi"], label="measured DCM (start)")
    top.plot(args.goal[0], args.goal[1], "k*", ms=12, label="goal")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.grid(alpha=0.3)
    top.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=9)
    top.set_title(f"Top view: {len(plan.steps)} steps (purple left, orange right, "
                  f"dashed: start), goal ({args.goal[0]:.2f}, {args.goal[1]:.2f}, "
                  f"{np.degrees(args.goal[2]):.0f}°)", fontsize=10)
    top.autoscale_view()

    axes = [fig.add_subplot(grid[1 + i // 2, i % 2]) for i in range(4)]
    for ax, i, name in [(axes[0], 0, "x"), (axes[1], 1, "y")]:
        ax.plot(t, traj.cop[:, i], color=COLORS["cop"], lw=5, alpha=0.45, label="CoP")
        ax.plot(t, traj.vrp[:, i], color=COLORS["vrp"], ls="--", label="VRP")
        ax.plot(t, traj.xi[:, i], color=COLORS["xi"], label="DCM")
        ax.plot(t, traj.com[:, i], color=COLORS["com"], lw=1.2, ls=":", label="CoM")
        ax.set_ylabel(f"{name} [m]")
        ax.set_xlabel("time since plan start [s]")
    axes[0].legend(loc="upper left", fontsize=8, ncol=4)
    axes[2].plot(t, traj.vrp[:, 2], color=COLORS["vrp"], ls="--", label="VRP")
    axes[2].plot(t, traj.xi[:, 2], color=COLORS["xi"], label="DCM")
    axes[2].plot(t, traj.com[:, 2], color=COLORS["com"], lw=1.2, ls=":", label="CoM")
    axes[2].plot(t, traj.com_height, color="0.5", ls=":", label="CoM height plan")
    axes[2].set_ylabel("z [m]")
    axes[2].legend(loc="upper right", fontsize=8, ncol=4)
    axes[3].plot(t, traj.omega, color="tab:brown", label="ω")
    axes[3].plot(t, np.sqrt(traj.omega ** 2 - traj.omega_dot), color="tab:brown", ls="--", lw=1.0,
                 label="√(ω² − ω̇)")
    axes[3].legend(loc="upper right", fontsize=8)
    axes[3].set_ylabel("ω [1/s]")
    axes[2].set_xlabel("time since plan start [s]")
    axes[3].set_xlabel("time since plan start [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        for tb, ph in zip(traj.phase_times - traj.t[0], traj.phases):
            if ph.kind == "single":
                ax.axvspan(tb, tb + ph.duration, color="0.85", alpha=0.5, lw=0)
    for ax, title in zip(axes, ["x", "y", "z (VRP z = eCMP z + g/(ω² − ω̇))", "natural frequency ω"]):
        ax.set_title(f"{title}  (grey: single support)", fontsize=10)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
