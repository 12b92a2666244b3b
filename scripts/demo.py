#!/usr/bin/env python3
"""The main job: run the stack in simulation, push the robot, record a bag, plot, render.

    scripts/demo.py                         # stand, walk 2 m, push while walking → adjusted step, turn, stop
    scripts/demo.py --scenario stand_push   # stand, one foot, 25 N s push, sideways push → capture step
    scripts/demo.py --scenario fall_reset   # a push too hard: it falls, lies there, is reset, stands
    scripts/demo.py --scenario hang         # the hanging robot under gravity compensation
    scripts/demo.py --scenario terrain_walk --terrain compliant=2e4   # 10 paper-gait steps on soft ground
    scripts/demo.py --scenario balance_board  # stand 30 s on a board that rotates about a pivot
    scripts/demo.py --scenario deck         # 10 steps on a 5 deg, mu 0.4 deck with 2 kg in the right hand
    scripts/demo.py --out out/demo --no-video

Every node is its own process (sim_bridge, state_estimator, planner, behavior,
wbc_controller) in lockstep on sim time; the demo process plays the operator: it publishes
``/goal_pose`` and calls ``/behavior/set`` and ``/sim/push`` on a sim-time timeline and prints progress;
``scripts/record_bag.py`` records every topic into an MCAP bag in its own process; at the
end the demo writes a Fig. 8-style PNG and an MP4.
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from demo_operator import Operator, run_timeline
from demo_scenarios import SCENARIOS
from sim_bridge.terrain import parse_terrain_spec
from sim_bridge.core import scene_editor
from thor_wbc.params import PARAMS_DIR, REPO_ROOT
from thor_wbc.ros.env import apply_local_ros_defaults
from thor_wbc.ros.runner import ProcessSpec, RunnerError, StackRunner, default_command, stop_processes

class BagProcess:
    """``scripts/record_bag.py`` as its own process (lossless at 5000 msg/s, bench.py bag).

    An in-process recorder shares the operator's interpreter and loses samples when the
    operator loop is busy; a separate process is what a user would run anyway.
    """

    def __init__(self, bag: Path, log: Path) -> None:
        self.log = log
        self.proc = subprocess.Popen([sys.executable, str(REPO_ROOT / "scripts" / "record_bag.py"), "-o", str(bag),
                                      "--sim-time", "on"], stdout=log.open("w"), stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def lines(self) -> list[str]:
        return self.log.read_text().splitlines() if self.log.exists() else []

    def wait_recording(self, topics: set[str], timeout: float = 30.0) -> None:
        """Until the recorder has subscribed to every one of ``topics`` (or fail with its log)."""
        deadline = time.monotonic() + timeout
        while missing := topics - {line.split()[-1] for line in self.lines() if line.startswith("[record] +")}:
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the bag recorder did not subscribe to {sorted(missing)}:\n"
                                   + "\n".join(self.lines()[-20:]))
            time.sleep(0.1)

    def stop(self) -> tuple[bool, list[str]]:
        """SIGTERM (the recorder then writes its loss table), wait; (no loss proven, its report lines)."""
        time.sleep(0.3)  # let the last samples in flight arrive
        code = stop_processes([self.proc], timeout=30.0)[0]
        report = [line for line in self.lines() if not line.startswith("[record] +")]
        return code == 0, report


_INTERRUPTED: list[bool] = []


def _interrupt(*_: object) -> None:
    """SIGTERM acts like Ctrl-C. The flag is kept because a KeyboardInterrupt raised while rclpy's
    C++ code calls back into Python reaches us as pybind11's RuntimeError instead."""
    if not _INTERRUPTED:          # a second signal while shutting down must not cut the clean-up short
        _INTERRUPTED.append(True)
        raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    for sig in (signal.SIGINT, signal.SIGTERM):  # stop the nodes and the recorder, then exit with 130
        signal.signal(sig, _interrupt)
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", choices=sorted(SCENARIOS), default="walk")
    parser.add_argument("--terrain", default=None, metavar="NAME[=PARAM][,friction=MU][,direction=DEG][,seed=N][,damping=ZETA]",
                        help="the simulated terrain (default: the scenario's, else flat), e.g. compliant=2e4, "
                             "incline=5,direction=90,friction=0.4 (docs/sim_bridge.md, Terrains)")
    parser.add_argument("--drive-mode", choices=("ideal", "sea"), default=None,
                        help="the joint drives (default: the scenario's, else params/sim_bridge.yaml): ideal torque "
                             "sources, or SEA drives over the emulated CAN bus")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default out/demo-<time>)")
    parser.add_argument("--domain-id", type=int, default=None)
    parser.add_argument("--no-video", action="store_true", help="skip the off-screen MP4")
    parser.add_argument("--no-gate", action="store_true",
                        help="let the simulator run free and act as soon as possible (requests then land a few "
                             "samples apart from run to run); default: hold it while acting, so runs are identical")
    args = parser.parse_args(argv)
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    domain = int(apply_local_ros_defaults()["ROS_DOMAIN_ID"])
    out = args.out or REPO_ROOT / "out" / f"demo-{time.strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)

    scenario = SCENARIOS[args.scenario]
    overrides = {n: dict(o) for n, o in scenario["overrides"].items()}
    terrain = args.terrain or scenario.get("terrain")
    if terrain is not None:
        try:
            overrides.setdefault("sim_bridge", {}).update(parse_terrain_spec(terrain))
        except ValueError as exc:
            parser.error(str(exc))
    if args.drive_mode is not None:
        overrides.setdefault("sim_bridge", {})["drive_mode"] = args.drive_mode
    period_ns = gate_period(scenario, overrides) if not args.no_gate else None
    if period_ns is not None:
        overrides.setdefault("sim_bridge", {})["lockstep.gated"] = "true"
    specs = [ProcessSpec(n, default_command(n), overrides=overrides.get(n, {})) for n in scenario["nodes"]]
    runner = StackRunner(specs, sorted(PARAMS_DIR.glob("*.yaml")), out / "logs", domain, ready_timeout=90.0)
    print(f"[demo] scenario '{args.scenario}'{f' on terrain {terrain}' if terrain else ''} on "
          f"ROS_DOMAIN_ID={domain}; output in {out}", flush=True)
    code, events, origin, op, bag = 0, {}, None, None, None
    try:
        runner.start()
        runner.wait_ready()
        bag = BagProcess(out / "bag", out / "logs" / "record_bag.log")
        bag.wait_recording(stack_topics(scenario["nodes"]))
        op = Operator(period_ns, check=runner.check)
        events, origin = run_timeline(op, runner, scenario["steps"])
    except KeyboardInterrupt:
        _INTERRUPTED.append(True)
    except (RunnerError, RuntimeError) as exc:
        if not _INTERRUPTED:
            print(f"[demo] error: {exc}", file=sys.stderr, flush=True)
            code = 1
    finally:
        if _INTERRUPTED:
            print("[demo] interrupted", file=sys.stderr)
            code = 130
        try:
            if op is not None:
                op.close()
            if bag is not None:
                lossless, report = bag.stop()
                print("\n".join(report))
                said = next((line.split(" messages, ", 1)[1] for line in reversed(report)
                             if line.startswith("[record] bag") and " messages, " in line), "no summary")
                print(f"[demo] bag: {out / 'bag'} ({said if lossless else 'messages LOST, see the table'})")
        finally:
            runner.stop()
            print(f"[demo] node logs: {out / 'logs'}")
    if bag is not None and code == 0:
        artefacts(out, events, origin, args.scenario, video=not args.no_video,
                  sim_params=overrides.get("sim_bridge", {}))
    print(f"[demo] {'done' if code == 0 else 'FAILED'}", flush=True)
    return code


def stack_topics(nodes) -> set[str]:
    """Every topic the nodes publish (docs/interfaces.md): the recorder has them all before the timeline starts."""
    from thor_wbc.ros.interfaces import NODES
    return {t.name for n in nodes if n in NODES for t in NODES[n].publishes}


def gate_period(scenario: dict, overrides: dict) -> int | None:
    """The control period [ns] to hold a gated simulator by, or None where the scenario cannot be
    gated: no behaviour node (the gate waits for its answers) or a reset (which waits on a running sim)."""
    if "behavior" not in scenario["nodes"] or any(s.action[:1] == ("reset",) for s in scenario["steps"]):
        return None
    from thor_wbc.params import load_params
    rate = float(overrides.get("sim_bridge", {}).get("control_rate_hz")
                 or load_params("sim_bridge", PARAMS_DIR / "sim_bridge.yaml")["control_rate_hz"])
    return round(1e9 / rate)


def artefacts(out: Path, events: dict[str, float], origin: float | None, scenario: str, video: bool,
              sim_params: dict[str, str]) -> None:
    """The PNG of the run (when a controller ran; time from the timeline's start ``origin``) and the MP4
    (on the terrain and with the hand loads of the sim parameter overrides ``sim_params``)."""
    from thor_wbc.viz.run_plots import PlotError, plot_run
    from thor_wbc.viz.video import VideoError, render_video

    try:
        png = plot_run(out / "bag", out / "run.png", title=f"scenario {scenario}: DCM, VRP, CoP, torques",
                       events=events, origin=origin)
        print(f"[demo] plot: {png}", flush=True)
    except PlotError as exc:
        print(f"[demo] no plot: {exc}", flush=True)
    if scenario in ("walk", "terrain_walk", "deck"):
        from thor_wbc.viz.walk_plots import plot_walk
        figures = plot_walk(out / "bag", out, origin=origin)
        for png in figures:
            print(f"[demo] plot: {png}", flush=True)
        for name, why in figures.skipped.items():
            print(f"[demo] no {name}: {why}", flush=True)
    if video:
        print("[demo] rendering the video off-screen ...", flush=True)
        try:
            mp4 = render_video(out / "bag", out / "run.mp4", origin=origin, edit_spec=scene_editor(sim_params),
                               progress=lambda k, n: print(f"[demo]   frame {k}/{n}", flush=True) if k % 150 == 0
                               else None)
            print(f"[demo] video: {mp4}", flush=True)
        except VideoError as exc:
            print(f"[demo] no video: {exc}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
