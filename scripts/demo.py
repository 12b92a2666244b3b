#!/usr/bin/env python3
"""The main job: run the stack in simulation, push the robot, record a bag, plot, render.

    scripts/demo.py                         # stand, shift onto the left foot, 25 N s push, back
    scripts/demo.py --scenario hang         # the hanging robot under gravity compensation
    scripts/demo.py --out out/demo --no-video

Every node is its own process (sim_bridge, state_estimator, planner, behavior,
wbc_controller) in lockstep on sim time; the demo process plays the operator: it calls
``/behavior/set`` and ``/sim/push`` on a sim-time timeline, records every topic into an
MCAP bag, prints progress, and at the end writes a Fig. 8-style PNG and an MP4.
"""
from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from thor_wbc.params import PARAMS_DIR, REPO_ROOT
from thor_wbc.ros.env import apply_local_ros_defaults

STACK = ("sim_bridge", "state_estimator", "planner", "behavior", "wbc_controller")


@dataclass(frozen=True)
class Step:
    """At sim time ``after`` seconds past the previous step (or once ``until`` holds), do ``action``."""

    label: str
    after: float
    action: tuple = ()
    until: str | None = None  # behaviour state to wait for before the step counts as done
    timeout: float = 15.0


SCENARIOS = {
    "stand_push": {
        "nodes": STACK, "overrides": {},
        "steps": (
            Step("stand in double support", 2.0),
            Step("shift onto the left foot", 0.0, ("behavior", "stand_left"), until="single_support_left"),
            Step("balance on one foot", 2.0),
            Step("push: 25 N s at the back of the pelvis (250 N for 0.1 s, +x)", 0.0,
                 ("push", "pelvis", (-0.1, 0.0, 0.0), (250.0, 0.0, 0.0), 0.1)),
            Step("recover on one foot", 4.0),
            Step("back to double support", 0.0, ("behavior", "stand_double"), until="double_support"),
            Step("stand", 2.0),
        ),
    },
    "hang": {
        "nodes": ("sim_bridge", "state_estimator", "planner", "gravity_comp"),
        "overrides": {"sim_bridge": {"fixed_base": "true"}},
        "steps": (Step("hang under gravity compensation", 6.0),),
    },
}


class Operator:
    """The demo's ROS side: recorder, sim-time clock, behaviour status, service clients."""

    def __init__(self, out: Path) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rosgraph_msgs.msg import Clock
        from thor_msgs.msg import BehaviorStatus
        from thor_msgs.srv import Push, SetBehavior

        from thor_wbc.ros.bag import BagRecorder
        from thor_wbc.ros.qos import qos

        rclpy.init(args=[])
        self.rclpy = rclpy
        self.node = rclpy.create_node("demo_operator")
        self.node.set_parameters([Parameter("use_sim_time", value=True)])
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.sim_time = 0.0
        self.state = ""
        self.node.create_subscription(Clock, "/clock", self._on_clock, qos("stream"))
        self.node.create_subscription(BehaviorStatus, "/behavior/status", self._on_status, qos("stream"))
        self.set_behavior = self.node.create_client(SetBehavior, "/behavior/set")
        self.push = self.node.create_client(Push, "/sim/push")
        self.Push, self.SetBehavior = Push, SetBehavior
        # the recorder has its own node and executor thread: the operator's loop (services,
        # progress, one callback per spin) must not starve it, or writers drop samples
        self.rec_node = rclpy.create_node("demo_recorder")
        self.rec_node.set_parameters([Parameter("use_sim_time", value=True)])
        self.recorder = BagRecorder(self.rec_node, out / "bag")
        self.rec_executor = SingleThreadedExecutor()
        self.rec_executor.add_node(self.rec_node)
        self.rec_thread = threading.Thread(target=self._spin_recorder, daemon=True)
        self._recording = True
        self.rec_thread.start()

    def _spin_recorder(self) -> None:
        next_discover = 0.0
        while self._recording:
            if time.monotonic() >= next_discover:  # new topics, in this thread (the writer is not shared)
                self.recorder.discover()
                next_discover = time.monotonic() + 1.0
            self.rec_executor.spin_once(timeout_sec=0.05)

    def _on_clock(self, msg) -> None:
        self.sim_time = msg.clock.sec + msg.clock.nanosec * 1e-9

    def _on_status(self, msg) -> None:
        self.state = msg.state

    def spin(self, seconds: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def call(self, action: tuple) -> str:
        from geometry_msgs.msg import Point, Vector3
        kind = action[0]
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

    def close(self):
        time.sleep(0.3)  # let the last samples in flight arrive
        self._recording = False
        self.rec_thread.join(timeout=5.0)
        counts = self.recorder.close()
        self.rec_executor.shutdown()
        self.rec_node.destroy_node()
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()
        return counts


def run_timeline(op: Operator, runner, steps: tuple[Step, ...]) -> dict[str, float]:
    """Play the steps on sim time; print progress; return the sim time of each step (events)."""
    events: dict[str, float] = {}
    t_wall0, next_report = time.monotonic(), 0.0
    while op.sim_time <= 0.0:
        op.spin()
        runner.check()
    t0 = op.sim_time
    for k, step in enumerate(steps, 1):
        start = op.sim_time
        if step.action:
            reply = op.call(step.action)
            print(f"[demo] t = {op.sim_time - t0:6.2f} s  {step.label}: {reply}", flush=True)
        else:
            print(f"[demo] t = {op.sim_time - t0:6.2f} s  {step.label} ({step.after:.1f} s)", flush=True)
        events[f"{k}: {' '.join(step.label.split(':')[0].split()[:3])}"] = op.sim_time - t0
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
                if op.state == step.until and waited >= step.after:
                    break
                if waited > step.timeout:
                    raise RuntimeError(f"'{step.label}': behaviour still '{op.state}' after {step.timeout:.0f} s")
            elif waited >= step.after:
                break
    return events


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", choices=sorted(SCENARIOS), default="stand_push")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default out/demo-<time>)")
    parser.add_argument("--domain-id", type=int, default=None)
    parser.add_argument("--no-video", action="store_true", help="skip the off-screen MP4")
    args = parser.parse_args(argv)
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    domain = int(apply_local_ros_defaults()["ROS_DOMAIN_ID"])
    out = args.out or REPO_ROOT / "out" / f"demo-{time.strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)

    from thor_wbc.ros.bag import loss_report
    from thor_wbc.ros.runner import ProcessSpec, RunnerError, StackRunner, default_command

    scenario = SCENARIOS[args.scenario]
    specs = [ProcessSpec(n, default_command(n), overrides=scenario["overrides"].get(n, {}))
             for n in scenario["nodes"]]
    runner = StackRunner(specs, sorted(PARAMS_DIR.glob("*.yaml")), out / "logs", domain, ready_timeout=90.0)
    print(f"[demo] scenario '{args.scenario}' on ROS_DOMAIN_ID={domain}; output in {out}", flush=True)
    code, events, op = 0, {}, None
    try:
        runner.start()
        runner.wait_ready()
        op = Operator(out)
        events = run_timeline(op, runner, scenario["steps"])
    except (RunnerError, RuntimeError) as exc:
        print(f"[demo] error: {exc}", file=sys.stderr, flush=True)
        code = 1
    except KeyboardInterrupt:
        print("[demo] interrupted", file=sys.stderr)
        code = 130
    finally:
        if op is not None:
            table, lost = loss_report(op.close())
            print(table)
            print(f"[demo] bag: {out / 'bag'} ({'no loss' if lost == 0 else f'{lost} messages LOST'})")
        runner.stop()
        print(f"[demo] node logs: {out / 'logs'}")
    if op is not None and code == 0:
        artefacts(out, events, args.scenario, video=not args.no_video)
    print(f"[demo] {'done' if code == 0 else 'FAILED'}", flush=True)
    return code


def artefacts(out: Path, events: dict[str, float], scenario: str, video: bool) -> None:
    """The PNG of the run (when a controller ran) and the MP4."""
    from thor_wbc.viz.run_plots import PlotError, plot_run
    from thor_wbc.viz.video import VideoError, render_video

    try:
        png = plot_run(out / "bag", out / "run.png", title=f"scenario {scenario}: DCM, VRP, CoP, torques",
                       events=events)
        print(f"[demo] plot: {png}", flush=True)
    except PlotError as exc:
        print(f"[demo] no plot: {exc}", flush=True)
    if video:
        print("[demo] rendering the video off-screen ...", flush=True)
        try:
            mp4 = render_video(out / "bag", out / "run.mp4",
                               progress=lambda k, n: print(f"[demo]   frame {k}/{n}", flush=True) if k % 150 == 0
                               else None)
            print(f"[demo] video: {mp4}", flush=True)
        except VideoError as exc:
            print(f"[demo] no video: {exc}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
