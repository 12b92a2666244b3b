"""Terrain (Sec. 6.2-6.4): the paper's gait on each terrain through the separate node processes.

Every run is ``scripts/demo.py`` (lockstep, SEA drives over the emulated CAN bus, the five nodes as
their own processes, a bag recorded by its own process) with a terrain of ``/sim/set_terrain``'s
list and the same parameter files as on flat ground; its figures come from the bag
(:mod:`benchmarks.terrain_bag`). Cases with several specs are seeds of one terrain; ``success``
is the share of them walked. A walking run succeeds when it reported "walk done" without safe mode
or a fall, with the stance centre within :data:`GOAL_TOLERANCE` of the goal; the balance board
succeeds when the robot stood its 30 s without either.

Figures per case: success, CoP error (norm horizontal, Fig. 14: mean, p95, max over the walk),
foothold error (largest heel strike from its target), slip (the stance sole's largest true
horizontal displacement during a swing), goal error. The sweep (in-process
:class:`~sim_bridge.closed_loop.ClosedLoop`, the same cores) finds the softest ground and the
steepest μ = 0.4 ramp that still walk.
"""
from __future__ import annotations

import copy
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks import BenchResult
from thor_wbc.params import REPO_ROOT
from thor_wbc.ros.runner import stop_processes

DESCRIPTION = "terrain: the paper's gait on compliant, loose, debris, sloped ground, a balance board, the deck"

CASES: dict[str, tuple[str, tuple[str, ...]]] = {
    "flat": ("terrain_walk", ("flat",)),
    "compliant_stiff": ("terrain_walk", ("compliant=1e5",)),
    "compliant_soft": ("terrain_walk", ("compliant=1e4,damping=0.2",)),
    "loose": ("terrain_walk", ("loose=2e4,seed=1", "loose=2e4,seed=2")),
    "debris": ("terrain_walk", ("debris=0.03,seed=1", "debris=0.03,seed=2", "debris=0.03,seed=3")),
    "slope_up": ("terrain_walk", ("slope=5,friction=0.4",)),
    "slope_down": ("terrain_walk", ("slope=-5,friction=0.4",)),
    "slope_across": ("terrain_walk", ("incline=5,direction=90,friction=0.4",)),
    "balance_board": ("balance_board", ("balance_board=0.1",)),
    "deck_hose": ("deck", ("incline=5,direction=45,friction=0.4",)),
}
"""case → (demo scenario, terrain specs: one run each). ``deck_hose`` carries 2 kg in the right hand."""
QUICK = ("flat", "compliant_soft", "slope_across")
GOAL_TOLERANCE = 0.10
"""Final stance centre within this of the goal [m] for a successful walk."""
RUN_TIMEOUT = 1200.0
"""Wall seconds a run may take before it is stopped and counted as failed."""
SOFTNESS = (1e5, 5e4, 2e4, 1e4, 5e3, 3e3, 2e3)
"""Sweep: ground stiffnesses [N/m], stiff to soft, the parameter file's damping ratio (stops at the first
that does not walk)."""
SLOPES = (5.0, 8.0, 10.0, 12.0, 15.0, 18.0, 20.0)
"""Sweep: μ = 0.4 ramp angles [deg], uphill, gentle to steep (stops at the first that does not walk)."""
CASE_KEYS = ("success", "runs", "cop_error_mean_m", "cop_error_p95_m", "cop_error_max_m", "foothold_error_max_m",
             "slip_max_m", "goal_error_max_m", "support_tilt_max_deg", "hand_error_max_m", "hand_targets")
"""Keys of every case in the JSON (a published contract)."""


def add_arguments(parser) -> None:
    parser.add_argument("--cases", default=",".join(CASES), help=f"comma-separated subset of {list(CASES)}")
    parser.add_argument("--quick", action="store_true", help=f"only {list(QUICK)}, first spec each, no sweep")
    parser.add_argument("--no-sweep", action="store_true", help="skip the softest-ground / steepest-slope sweep")
    parser.add_argument("--out", type=Path, default=None, help="folder of the runs (default out/bench-terrain-<time>)")
    parser.add_argument("--keep-bags", action="store_true", help="keep every run's bag (they are large)")


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def node_run(scenario: str, spec: str, out: Path, keep_bag: bool):
    """One ``scripts/demo.py`` run; (its figures or None, why it failed or "")."""
    from benchmarks.terrain_bag import run_figures
    from thor_wbc.viz.run_plots import PlotError
    out.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, str(REPO_ROOT / "scripts" / "demo.py"), "--scenario", scenario, "--terrain", spec,
           "--out", str(out), "--no-video"]
    why = ""
    with (out / "demo.log").open("w") as log:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                env=dict(os.environ), start_new_session=True)
        deadline = time.monotonic() + RUN_TIMEOUT
        try:
            for line in proc.stdout:
                log.write(line)
                if line.startswith("[demo] t =") or "error" in line:
                    _log("    " + line.rstrip())
                if time.monotonic() > deadline:
                    why = f"stopped after {RUN_TIMEOUT:.0f} s wall"
                    break
        finally:                      # a timeout or Ctrl-C: the demo stops its nodes and its recorder
            if proc.poll() is None:
                stop_processes([proc], timeout=30.0)
        code = proc.wait()
    if code != 0 and not why:
        why = f"demo exit {code} (a timeline step timed out: fell, safe mode or no walk); {out / 'demo.log'}"
    try:
        figures = run_figures(out / "bag")
    except (PlotError, FileNotFoundError, OSError) as exc:
        return None, why or f"no figures: {exc}"
    finally:
        if not keep_bag:
            subprocess.run(["rm", "-rf", str(out / "bag")], check=False)
    return figures, why


def _ok(scenario: str, r, why: str) -> str:
    """"" when the run succeeded, else why not."""
    if r is None:
        return why or "no figures"
    if r.fell:
        return "fell" if not r.safe else "safe mode"
    if scenario == "balance_board":
        return why
    if not r.walked:
        return why or "walk not done"
    if r.goal_error > GOAL_TOLERANCE:
        return f"stance centre {100 * r.goal_error:.1f} cm from the goal"
    return why


def summarize_case(scenario: str, runs: list) -> dict:
    """A case's figures from its runs [(figures or None, why)]."""
    oks = [not _ok(scenario, r, why) for r, why in runs]
    rs = [r for r, _ in runs if r is not None]
    err = np.concatenate([r.cop_error for r in rs]) if rs else np.zeros(0)
    err = err[np.isfinite(err)]

    def worst(values):
        values = [v for v in values if math.isfinite(v)]
        return max(values) if values else None
    return {
        "success": sum(oks) / len(oks) if oks else 0.0, "runs": len(runs),
        "cop_error_mean_m": float(np.mean(err)) if len(err) else None,
        "cop_error_p95_m": float(np.percentile(err, 95)) if len(err) else None,
        "cop_error_max_m": float(np.max(err)) if len(err) else None,
        "foothold_error_max_m": worst([r.foothold_error_max for r in rs]),
        "slip_max_m": worst([r.slip_max for r in rs]),
        "goal_error_max_m": worst([r.goal_error for r in rs]) if scenario != "balance_board" else None,
        "support_tilt_max_deg": worst([math.degrees(r.support_tilt_max) for r in rs]),
        "hand_error_max_m": worst([e for r in rs for e in r.hand_errors]),
        "hand_targets": sum(len(r.hand_errors) for r in rs),
        "why": "; ".join(_ok(scenario, r, why) for r, why in runs if _ok(scenario, r, why)),
        "_cop": err,
    }


def sweep(log) -> dict:
    """Softest ground and steepest μ = 0.4 ramp the paper's gait still walks (in-process)."""
    from benchmarks.walk import walk_run
    from sim_bridge.core import default_params
    found = {"softest_ground_npm": None, "steepest_slope_deg": None, "sweep_runs": []}
    for key, name, values, extra in (("softest_ground_npm", "compliant", SOFTNESS, {}),
                                     ("steepest_slope_deg", "slope", SLOPES, {"friction": 0.4})):
        for v in values:
            t = copy.deepcopy(default_params()["terrain"])
            t.update(name=name, parameter=v, **extra)
            log(f"  sweep: {name} {v:g}")
            r = walk_run("sea", 3.5, 0.175, 10, log, sim_overrides={"terrain": t})
            found["sweep_runs"].append({"terrain": name, "parameter": v, "success": r["success"], "reason": r["reason"]})
            log(f"    {'ok' if r['success'] else 'FAIL: ' + r['reason']}")
            if not r["success"]:
                break
            found[key] = v
    return found


def plot(cases: dict, path: Path) -> Path:
    """Fig. 14 across terrains: the CoP error's distribution per case, with slip and foothold error."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [n for n, c in cases.items() if len(c["_cop"])]
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 4.5), gridspec_kw={"width_ratios": [2, 1]})
    a.boxplot([100 * cases[n]["_cop"] for n in names], whis=(5, 95), showfliers=False)
    a.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right")
    a.set_ylabel("norm horizontal CoP error [cm]"), a.grid(alpha=0.3)
    a.set_title("CoP error per terrain (cf. paper Fig. 14): box 25-75 %, whiskers 5-95 %", fontsize=10)
    x = np.arange(len(cases))
    for k, (key, label) in enumerate((("slip_max_m", "stance slip max"), ("foothold_error_max_m", "foothold error max"))):
        b.bar(x + 0.4 * k - 0.2, [100 * (c[key] or 0.0) for c in cases.values()], 0.4, label=label)
    b.set_xticks(x, list(cases), rotation=30, ha="right"), b.set_ylabel("[cm]"), b.grid(alpha=0.3), b.legend(fontsize=8)
    failed = [f"{n} {c['success']:.0%}" for n, c in cases.items() if c["success"] < 1.0]
    b.set_title("every run succeeded" if not failed else "success below 100 %: " + ", ".join(failed), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(args) -> BenchResult:
    names = list(QUICK) if args.quick else [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = [n for n in names if n not in CASES]
    if unknown or not names:
        raise SystemExit(f"--cases: unknown {unknown}; choose from {list(CASES)}")
    out = args.out or REPO_ROOT / "out" / f"bench-terrain-{time.strftime('%Y%m%d-%H%M%S')}"
    start, cases = time.perf_counter(), {}
    total = sum(1 if args.quick else len(CASES[n][1]) for n in names)
    k = 0
    for name in names:
        scenario, specs = CASES[name]
        runs = []
        for i, spec in enumerate(specs[:1] if args.quick else specs):
            k += 1
            _log(f"[{time.perf_counter() - start:6.0f} s] run {k}/{total}: {name} ({scenario}, terrain {spec})")
            r, why = node_run(scenario, spec, out / f"{name}-{i}", args.keep_bags)
            runs.append((r, why))
            _log(f"  {'ok  ' if not _ok(scenario, r, why) else 'FAIL'} " + (
                f"{r.steps} steps, CoP error p95 {100 * r.cop_stat('p95'):.1f} cm, footholds "
                f"{100 * r.foothold_error_max:.1f} cm, slip {100 * r.slip_max:.2f} cm, goal "
                f"{100 * r.goal_error:.1f} cm, soles' tilt up to {math.degrees(r.support_tilt_max):.1f} deg" if r is not None else "") + (f": {_ok(scenario, r, why)}"
                                                                            if _ok(scenario, r, why) else ""))
        cases[name] = summarize_case(scenario, runs)
    found = {} if args.quick or args.no_sweep else sweep(_log)
    png = plot(cases, out / "terrain.png") if any(len(c["_cop"]) for c in cases.values()) else None
    figures = {n: {key: c[key] for key in CASE_KEYS} for n, c in cases.items()}

    def cm(v):
        return "-" if v is None else f"{100 * v:.1f}"
    figures.update(found)
    figures["wall_time_s"] = time.perf_counter() - start
    figures["png"] = str(png) if png else None

    rows = [[n, f"{c['success']:.0%} of {c['runs']}", cm(c["cop_error_mean_m"]), cm(c["cop_error_p95_m"]),
             cm(c["cop_error_max_m"]), cm(c["foothold_error_max_m"]), cm(c["slip_max_m"]), cm(c["goal_error_max_m"]),
             "-" if c["support_tilt_max_deg"] is None else f"{c['support_tilt_max_deg']:.1f}", c["why"] or "-"] for n, c in cases.items()]
    goals = {f"{n} {'stands' if CASES[n][0] == 'balance_board' else 'walks'}": (c["success"] == 1.0, c["why"] or "every run")
             for n, c in cases.items()}
    if "deck_hose" in cases:
        c = cases["deck_hose"]
        goals["deck: the palm within 2 cm of each of the five aiming targets"] = (
            c["hand_targets"] == 5 and c["hand_error_max_m"] is not None and c["hand_error_max_m"] <= 0.02,
            f"{c['hand_targets']} targets reached, worst {cm(c['hand_error_max_m'])} cm")
    if "compliant_soft" in cases and cases["compliant_soft"]["cop_error_p95_m"] is not None:
        p95 = cases["compliant_soft"]["cop_error_p95_m"]
        flat = cases.get("flat", {}).get("cop_error_p95_m")
        goals["soft ground: CoP error p95 beyond 5 cm (the paper's grass)"] = (
            p95 > 0.05, f"p95 {100 * p95:.1f} cm" + (f" (flat: {100 * flat:.1f} cm)" if flat is not None else "")
            + "; every terrain's largest errors, at the heel strikes, exceed 5 cm")
    if found:
        goals["softest ground / steepest slope that walk"] = (
            found["softest_ground_npm"] is not None,
            f"{found['softest_ground_npm']} N/m, {found['steepest_slope_deg']} deg (mu 0.4)")
    return BenchResult(
        title=f"Terrain: the paper's gait (3.5 s, 0.175 m, 10 steps), SEA drives over CAN, lockstep nodes; runs in {out}"
              + (f"; plot {png}" if png else ""),
        columns=["case", "success", "CoP mean [cm]", "CoP p95 [cm]", "CoP max [cm]", "footholds [cm]",
                 "slip [cm]", "goal [cm]", "soles' tilt [deg]", "why not"],
        rows=rows, figures=figures, goals=goals)
