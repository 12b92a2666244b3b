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
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from demo_scenarios import SCENARIOS, Step
from sim_bridge.terrain import parse_terrain_spec
from sim_bridge.core import scene_editor
from thor_wbc.params import PARAMS_DIR, REPO_ROOT
from thor_wbc.ros.env import apply_local_ros_defaults
from thor_wbc.ros.runner import ProcessSpec, RunnerError, StackRunner, default_command, stop_processes

class Operator:
    """The demo's ROS side: sim-time clock, behaviour status, service clients."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rosgraph_msgs.msg import Clock
        from thor_msgs.msg import BehaviorStatus
        from thor_msgs.srv import Push, SetBehavior

        from thor_wbc.ros.qos import qos

        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # main() handles SIGINT/SIGTERM
        self.rclpy = rclpy
        self.node = rclpy.create_node("demo_operator")
        self.node.set_parameters([Parameter("use_sim_time", value=True)])
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.sim_time = 0.0
        self.state = ""
        self.behavior = ""
        self.node.create_subscription(Clock, "/clock", self._on_clock, qos("stream"))
        self.node.create_subscription(BehaviorStatus, "/behavior/status", self._on_status, qos("stream"))
        self.set_behavior = self.node.create_client(SetBehavior, "/behavior/set")
        self.push = self.node.create_client(Push, "/sim/push")
        self.Push, self.SetBehavior = Push, SetBehavior
        from geometry_msgs.msg import PoseStamped
        self.goal = self.node.create_publisher(PoseStamped, "/goal_pose", qos("status"))
        self.hand = {side: self.node.create_publisher(PoseStamped, f"/operator/hand_target/{side}", qos("status"))
                     for side in ("left", "right")}
        self.PoseStamped = PoseStamped
    def _on_clock(self, msg) -> None:
        self.sim_time = msg.clock.sec + msg.clock.nanosec * 1e-9

    def _on_status(self, msg) -> None:
        self.state, self.behavior = msg.state, msg.behavior

    def in_state(self, until: str) -> bool:
        """``until`` is a state ("double_support") or a behaviour's state ("walk/double_support")."""
        return until in (self.state, f"{self.behavior}/{self.state}")

    def spin(self, seconds: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def call(self, action: tuple) -> str:
        from geometry_msgs.msg import Point, Vector3

        from thor_wbc.ros.recovery import ResetError, reset_robot
        kind = action[0]
        if kind == "goal":
            _, x, y, yaw = action
            msg = self.PoseStamped()
            msg.header.frame_id = "world"
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(self.sim_time * 1e9), 1_000_000_000)
            msg.pose.position.x, msg.pose.position.y = float(x), float(y)
            msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
            self.goal.publish(msg)
            return f"goal ({x:.2f}, {y:.2f}, yaw {math.degrees(yaw):.0f} deg) sent"
        if kind == "hand":
            _, side, (x, y, z) = action
            msg = self.PoseStamped()
            msg.header.frame_id = "pelvis"
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), float(z)
            msg.pose.orientation.w = 0.0                      # all zeros: keep the palm's orientation
            self.hand[side].publish(msg)
            return f"{side} palm target ({x:.2f}, {y:.2f}, {z:.2f}) m, pelvis frame, sent"
        if kind == "reset":
            try:
                return reset_robot(self.node, self.spin, say=lambda line: print(f"[demo]     {line}", flush=True))
            except ResetError as exc:
                raise RuntimeError(str(exc)) from None
        if kind == "behavior":
            client, req = self.set_behavior, self.SetBehavior.Request(behavior=action[1])
        else:
            _, body, point, force, duration = action
            client, req = self.push, self.Push.Request(body=body, point=Point(x=point[0], y=point[1], z=point[2]),
                                                       force=Vector3(x=force[0], y=force[1], z=force[2]),
                                                       duration=duration)
        if not client.wait_for_service(timeout_sec=10.0):
            raise RuntimeError(f"service {client.srv_name} is not available")
        future = client.call_async(req)
        deadline = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < deadline:
            self.spin()
        if not future.done():
            raise RuntimeError(f"{client.srv_name} did not answer")
        res = future.result()
        if not res.accepted:
            raise RuntimeError(f"{client.srv_name} rejected {action[1:]}: {res.reason}")
        return res.reason

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()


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

    def wait_recording(self, topics: int, timeout: float = 30.0) -> None:
        """Until the recorder has subscribed to ``topics`` topics (or fail with its log)."""
        deadline = time.monotonic() + timeout
        while sum(line.startswith("[record] +") for line in self.lines()) < topics:
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("the bag recorder did not start:\n" + "\n".join(self.lines()[-20:]))
            time.sleep(0.1)

    def stop(self) -> tuple[bool, list[str]]:
        """SIGTERM (the recorder then writes its loss table), wait; (no loss proven, its report lines)."""
        time.sleep(0.3)  # let the last samples in flight arrive
        code = stop_processes([self.proc], timeout=30.0)[0]
        report = [line for line in self.lines() if not line.startswith("[record] +")]
        return code == 0, report


def run_timeline(op: Operator, runner, steps: tuple[Step, ...]) -> tuple[dict[str, float], float]:
    """Play the steps on sim time; print progress; return the time of each step from the start
    (events) and the sim time of the start [s]."""
    events: dict[str, float] = {}
    t_wall0, next_report = time.monotonic(), 0.0
    while op.sim_time <= 0.0:
        op.spin()
        runner.check()
    t0 = op.sim_time
    print(f"[demo] the timeline starts at sim time {t0:.3f} s; t and sim t below count from there "
          "(the nodes' replies quote the sim time itself)", flush=True)
    for k, step in enumerate(steps, 1):
        start = op.sim_time
        if step.action:
            reply = op.call(step.action)
            print(f"[demo] t = {op.sim_time - t0:6.2f} s  {step.label}: {reply}", flush=True)
        else:
            print(f"[demo] t = {op.sim_time - t0:6.2f} s  {step.label} ({step.after:.1f} s)", flush=True)
        events[f"{k}: {step.label.split(' (')[0]}"] = op.sim_time - t0   # listed in full above the plot
        while True:
            now = time.monotonic()
            op.spin()
            runner.check()
            if now >= next_report:
                rtf = (op.sim_time - t0) / max(1e-9, now - t_wall0)
                print(f"[demo]   sim t = {op.sim_time - t0:6.2f} s   behaviour: {op.state:<22} real-time factor "
                      f"{rtf:4.2f}", flush=True)
                next_report = now + 3.0
            waited = op.sim_time - start
            if step.until is not None:
                if op.in_state(step.until) and waited >= step.after:
                    break
                if waited > step.timeout:
                    raise RuntimeError(f"'{step.label}': behaviour still '{op.state}' after {step.timeout:.0f} s")
            elif waited >= step.after:
                break
    return events, t0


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
    parser.add_argument("--out", type=Path, default=None, help="output folder (default out/demo-<time>)")
    parser.add_argument("--domain-id", type=int, default=None)
    parser.add_argument("--no-video", action="store_true", help="skip the off-screen MP4")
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
    specs = [ProcessSpec(n, default_command(n), overrides=overrides.get(n, {})) for n in scenario["nodes"]]
    runner = StackRunner(specs, sorted(PARAMS_DIR.glob("*.yaml")), out / "logs", domain, ready_timeout=90.0)
    print(f"[demo] scenario '{args.scenario}'{f' on terrain {terrain}' if terrain else ''} on "
          f"ROS_DOMAIN_ID={domain}; output in {out}", flush=True)
    code, events, origin, op, bag = 0, {}, None, None, None
    try:
        runner.start()
        runner.wait_ready()
        bag = BagProcess(out / "bag", out / "logs" / "record_bag.log")
        bag.wait_recording(topics=len(scenario["nodes"]))
        op = Operator()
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
                print(f"[demo] bag: {out / 'bag'} ({'no loss' if lossless else 'messages LOST, see the table'})")
        finally:
            runner.stop()
            print(f"[demo] node logs: {out / 'logs'}")
    if bag is not None and code == 0:
        artefacts(out, events, origin, args.scenario, video=not args.no_video,
                  sim_params=overrides.get("sim_bridge", {}))
    print(f"[demo] {'done' if code == 0 else 'FAILED'}", flush=True)
    return code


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
