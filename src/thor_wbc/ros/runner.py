"""Start a set of nodes as separate processes, check they are up, supervise, shut down cleanly.

This is the stack's replacement for ``ros2 launch`` (not available from pip). One
:class:`StackRunner` owns the child processes of one run:

* each child runs in its own session (process group), with one log file, on the run's
  ``ROS_DOMAIN_ID`` with localhost-only discovery and sim time; a node that keeps loop
  statistics writes their record next to its log at shutdown (``<node>.stats.json``,
  :mod:`thor_wbc.ros.node_stats`);
* :meth:`StackRunner.wait_ready` waits until every node is on the graph, has sent one
  message on its ``ready_topic`` and advertises its row of the topic contract;
* :meth:`StackRunner.supervise` returns as soon as a node dies (naming it, with the tail
  of its log) or the run is asked to stop;
* :meth:`StackRunner.stop` sends SIGINT to every process group, then SIGKILL to what is
  left after a grace period, and reaps everything: no orphans.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from thor_wbc.ros.interfaces import INPUT_REJECTED, NODES, NodeInterface
from thor_wbc.ros.node_stats import STATS_DIR_ENV, stats_record_path

EXIT_OK = 0
EXIT_STARTUP_FAILED = 1
EXIT_NODE_DIED = 3


class RunnerError(RuntimeError):
    """The run could not be started or a node failed; the message says which and why."""


class NodeDied(RunnerError):
    """A node's process exited while the run was up."""


CONTROL_NODES = ("wbc_controller", "gravity_comp")   # the nodes that command the drives
DEATH_GRACE_S = 0.3          # after a death, before the others are stopped (> the drives' 0.05 s command timeout)
DAMPING_STAND_S = 0.4        # how long the standing robot stays up in safe damping (tests/ros/test_swap_realtime.py)


@dataclass
class ProcessSpec:
    """One child process of a run.

    Attributes:
        name: node name (the contract row it must honour).
        argv: command; the runner appends the ROS arguments (node name, params, sim time).
        swapped: True when ``argv`` came from ``--swap`` instead of the registry.
        overrides: ``{parameter: value}`` given with ``-p`` after the params files.
        cpus: the CPUs the process (and every thread it starts) may run on; None: any
            (see :func:`cpu_layout`).
    """

    name: str
    argv: list[str]
    swapped: bool = False
    overrides: dict[str, str] = field(default_factory=dict)
    cpus: frozenset[int] | None = None
    process: subprocess.Popen | None = field(default=None, repr=False)
    log_path: Path | None = None

    @property
    def interface(self) -> NodeInterface:
        return NODES[self.name]


def ros_args(name: str, params_files: Sequence[Path], use_sim_time: bool,
             overrides: dict[str, str] | None = None) -> list[str]:
    """The ``--ros-args`` every node receives: its name, the params files, sim time, overrides."""
    args = ["--ros-args", "-r", f"__node:={name}"]
    for file in params_files:
        args += ["--params-file", str(file)]
    args += ["-p", f"use_sim_time:={'true' if use_sim_time else 'false'}"]
    for key, value in (overrides or {}).items():
        args += ["-p", f"{key}:={value}"]
    return args


REALTIME_OVERRIDES: dict[str, dict[str, str]] = {
    "sim_bridge": {"mode": "realtime", "clock_period": "0.01", "ground_truth_period": "0.01"},
    "state_estimator": {"skip_stale": "true", "lockstep_inputs": "false", "odometry_period": "0.01",
                        "input_timeout": "0.03"},
    "behavior": {"skip_stale": "true", "step_period": "0.01", "hold_for_plan": "false"},
    "wbc_controller": {"skip_stale": "true", "wait_for_behavior": "false", "diagnostics_period": "0.01"},
}
"""Real time as one switch: the sim runs on the wall clock, and every node answers only the
newest sample. Without ``skip_stale`` a node slower than the sensor rate works through a
backlog: its latency grows without bound and the robot falls.

The rest saves CPU for the 500 Hz loop on 2 cores (``scripts/bench.py loop``); none of it changes
what a node computes from a sample, except that the estimator's Kalman input may be older:

* ``step_period`` 0.01 s: the behaviour (a supervisory state machine whose references are
  trajectories the controller samples by time) steps and answers at 100 Hz; the controller must
  not wait for it (``wait_for_behavior`` false), and the behaviour does not hold an answer until
  a replan has arrived (``hold_for_plan`` false): the new plan is taken when it comes.
* ``diagnostics_period`` 0.01 s: ``/wbc/diagnostics`` at 100 Hz (``/joint_command`` every tick).
  The estimator holds the last q̈_a as its Kalman input, so its ``input_timeout`` is raised from
  0.01 s to 0.03 s: the input's age (sample stamp minus the stamp the QP answered) is then up to
  ~30 ms at 500 Hz, and 0.01 s would drop the input for about a third of the samples.
* ``odometry_period`` 0.01 s: ``/state/odom`` at 100 Hz (``/state/robot`` every sample).
* ``clock_period`` 0.01 s: ``/clock`` at 100 Hz. Every node on sim time subscribes to it, and a
  received message costs a Python node ~0.2 ms of CPU, ~10 % of a CPU per node at 500 Hz. The stack's nodes
  compute from the samples' stamps; a node's own clock (log stamps, the planner's plan stamps)
  then lags sim time by up to 10 ms.
* ``ground_truth_period`` 0.01 s: ``/ground_truth/*`` (evaluation only: a bench's or a bag's
  reader) at 100 Hz; each costs the simulator a publish per sample.

The rates are in the topic contract (``interfaces.decimated``); the measurements behind each
choice are in docs/experiments/realtime.md."""


def check_time_scale(value: float) -> float:
    """``value`` as sim_bridge's ``realtime.time_scale`` (sim seconds per wall second).

    Raises:
        RunnerError: not in (0, 1] (NaN included).
    """
    if not 0.0 < value <= 1.0:
        raise RunnerError(f"time scale must be in (0, 1] sim seconds per wall second, got {value}")
    return float(value)


def timing_overrides(nodes: Sequence[str], realtime: bool = False, rate_hz: float | None = None,
                     time_scale: float | None = None) -> dict[str, dict[str, str]]:
    """Parameter overrides for real-time mode and/or another control rate, for ``nodes``.

    The control period appears in three nodes' parameters (sim_bridge ``control_rate_hz``,
    its CAN host's ``can.control_rate_hz``, the estimator's and controller's ``dt``); this
    keeps them consistent. ``time_scale`` (real time only) is sim_bridge's
    ``realtime.time_scale``: sim seconds per wall second.

    Raises:
        RunnerError: ``rate_hz`` not a positive finite number; ``time_scale`` outside (0, 1]
            or given without ``realtime``.
    """
    out: dict[str, dict[str, str]] = {}
    if realtime:
        for name, params in REALTIME_OVERRIDES.items():
            out.setdefault(name, {}).update(params)
    if time_scale is not None:
        if not realtime:
            raise RunnerError("a time scale applies to real-time mode only (add --realtime)")
        out.setdefault("sim_bridge", {})["realtime.time_scale"] = repr(check_time_scale(time_scale))
    if rate_hz is not None:
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise RunnerError(f"control rate must be a positive number of Hz, got {rate_hz}")
        rate = repr(float(rate_hz))
        out.setdefault("sim_bridge", {}).update({"control_rate_hz": rate, "can.control_rate_hz": rate})
        for name in ("state_estimator", "wbc_controller"):
            out.setdefault(name, {})["dt"] = repr(1.0 / float(rate_hz))
    return {n: p for n, p in out.items() if n in nodes}


REALTIME_CONTROL_CHAIN = ("state_estimator", "wbc_controller")
"""Real time on a machine with two or more CPUs: the loop's chain (sensor → estimate → command).
The controller, its costliest node (~0.8 ms of QP and glue per tick), gets the last CPU to itself;
with three or more CPUs the estimator gets the one before, with two it shares the first with
every other node (the simulator, the behaviour, a bench probe) (:func:`cpu_layout`), as on a
control computer whose real-time loop runs on isolated cores.

Why: on two CPUs the estimator and the controller together load one CPU beyond what it can
carry at 500 Hz, and the controller's tick is preempted mid-tick; with the estimator beside the
simulator and the behaviour, the controller's CPU carries the controller alone. Unpinned, the
processes preempt each other and the controller's tick up to doubles. With SEA drives over the CAN
bus the simulator's CPU is the limit instead. The runs: ``scripts/bench.py loop --modes realtime``
against ``--cpus state_estimator=1`` (the other layout) and ``--no-pin``, in
docs/experiments/realtime.md."""


def parse_cpu_list(text: str) -> frozenset[int]:
    """CPUs written as ``taskset -c`` does: ``"1"``, ``"0,2"``, ``"0-3"``, ``"0,2-3"``.

    Raises:
        RunnerError: not such a list.
    """
    cpus: set[int] = set()
    try:
        for part in text.split(","):
            first, _, last = part.strip().partition("-")
            lo, hi = int(first), int(last or first)
            if lo < 0 or hi < lo:
                raise ValueError
            cpus.update(range(lo, hi + 1))
    except ValueError:
        raise RunnerError(f"CPU list {text!r} is not like '1', '0,2' or '0-3'") from None
    return frozenset(cpus)


def parse_pins(items: list[str]) -> dict[str, frozenset[int]]:
    """``NODE=CPUS`` items (``run_stack.py --cpus``, ``bench.py loop --cpus``) → ``{node: cpus}``."""
    out: dict[str, frozenset[int]] = {}
    for item in items:
        name, sep, cpus = item.partition("=")
        if not sep or not name.strip() or not cpus.strip():
            raise RunnerError(f"--cpus expects NODE=CPUS (e.g. wbc_controller=1), got {item!r}")
        out[name.strip()] = parse_cpu_list(cpus)
    return out


def cpu_layout(nodes: Sequence[str], realtime: bool, pins: dict[str, frozenset[int]] | None = None,
               available: frozenset[int] | None = None) -> dict[str, frozenset[int]]:
    """CPUs of each node's process: the real-time default, then the explicit ``pins``.

    Lockstep: none (results do not depend on scheduling). Real time with two or more
    ``available`` CPUs (default: this process's affinity): the controller alone on the last CPU,
    with three or more the estimator alone on the one before (:data:`REALTIME_CONTROL_CHAIN`;
    without a controller, the estimator on the last), every other node on the remaining ones;
    nothing is pinned in a run without either of them. ``pins`` (``run_stack.py --cpus``) set
    or replace single nodes' CPUs.

    Raises:
        RunnerError: a pin names a node not in ``nodes`` or CPUs this machine does not offer.
    """
    if available is None:   # no affinity API (not Linux): nothing can be pinned
        available = frozenset(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else frozenset()
    cpus = frozenset(available)
    out: dict[str, frozenset[int]] = {}
    if realtime and len(cpus) >= 2 and any(n in nodes for n in REALTIME_CONTROL_CHAIN):
        ordered = sorted(cpus)
        isolated = [n for n in reversed(REALTIME_CONTROL_CHAIN) if n in nodes][: len(cpus) - 1]
        chain = {n: frozenset([ordered[-1 - k]]) for k, n in enumerate(isolated)}
        rest = cpus.difference(*chain.values())
        out = {n: chain.get(n, rest) for n in nodes}
    for name, want in (pins or {}).items():
        if name not in nodes:
            raise RunnerError(f"--cpus names {name!r}, which is not one of the nodes started ({', '.join(nodes)})")
        if not want or not want <= cpus:
            raise RunnerError(f"--cpus {name}: CPUs {sorted(want)} not all available here "
                              f"(this machine offers {sorted(cpus)})")
        out[name] = want
    return out


def default_command(name: str) -> list[str]:
    """``python -m <module>`` of a registered node, with this interpreter."""
    return [sys.executable, "-u", "-m", NODES[name].module]


def tail(path: Path | None, lines: int = 20) -> str:
    if path is None or not path.exists():
        return "(no log)"
    text = path.read_text(errors="replace").splitlines()
    return "\n".join("    " + line for line in text[-lines:]) or "    (log is empty)"


class StackRunner:
    """Supervisor of one run. See the module docstring."""

    def __init__(self, specs: Sequence[ProcessSpec], params_files: Sequence[Path], log_dir: Path,
                 domain_id: int, ready_timeout: float = 30.0, stop_timeout: float = 5.0,
                 say=print) -> None:
        unknown = [s.name for s in specs if s.name not in NODES]
        if unknown:
            raise RunnerError(f"unknown node(s) {unknown}; known: {sorted(NODES)}")
        self.specs = list(specs)
        self.params_files = [Path(p) for p in params_files]
        from thor_wbc.ros.paramcheck import ParamsFileError, check_params_file

        for p in self.params_files:
            if not p.is_file():
                raise RunnerError(f"params file not found: {p}")
            try:
                check_params_file(p)
            except ParamsFileError as exc:
                raise RunnerError(str(exc)) from None
        self.log_dir = Path(log_dir)
        self.domain_id = domain_id
        self.ready_timeout = ready_timeout
        self.stop_timeout = stop_timeout
        self.say = say
        self.env = dict(os.environ)
        self.env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE=self.env.get(
            "ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"), PYTHONUNBUFFERED="1",
            PYTHONFAULTHANDLER="1")   # a crash in C code leaves the Python stack in the node's log
        self.env[STATS_DIR_ENV] = str(self.log_dir.absolute())     # the nodes' stats records, next to their logs
        self._stopping = False
        self.dead: set[str] = set()
        self.restarts: dict[str, int] = {}
        self._log_offsets: dict[str, int] = {}
        self._rejections_said: set[tuple[str, str]] = set()
        self._next_log_scan = 0.0
        self._swaps = 0                                  # processes started by swap(): their log names

    # -- start ---------------------------------------------------------------------------------
    def start(self) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in self.specs:
            self._start(spec)
        self._write_pids()

    def _write_pids(self) -> None:
        (self.log_dir / "pids.json").write_text(json.dumps(
            {"runner": os.getpid(), "domain_id": self.domain_id,
             "nodes": {s.name: s.process.pid for s in self.specs}}, indent=1))

    def _start(self, spec: ProcessSpec, log_name: str | None = None) -> None:
        """Start ``spec``'s process with the run's ROS arguments, its output to ``log_name``."""
        argv = spec.argv + ros_args(spec.name, self.params_files, use_sim_time=spec.name != "sim_bridge",
                                    overrides=spec.overrides)
        spec.log_path = self.log_dir / (log_name or f"{spec.name}.log")
        self._log_offsets.pop(spec.name, None)
        stats_record_path(self.log_dir, spec.name).unlink(missing_ok=True)    # none of an earlier run
        log = open(spec.log_path, "wb")
        try:
            spec.process = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                            env=self.env, start_new_session=True)
        except OSError as exc:
            raise RunnerError(f"cannot start node '{spec.name}' ({argv[0]}): {exc}") from exc
        finally:
            log.close()
        if spec.cpus:
            # set before the interpreter has started any thread: every later one inherits it
            try:
                os.sched_setaffinity(spec.process.pid, spec.cpus)
            except OSError as exc:
                raise RunnerError(f"cannot pin node '{spec.name}' to CPUs {sorted(spec.cpus)}: {exc}") from exc
        self.say(f"[runner] started {spec.name:<16} pid {spec.process.pid}"
                 f"{'  cpus ' + ','.join(map(str, sorted(spec.cpus))) if spec.cpus else ''}"
                 f"{'  (swapped: ' + ' '.join(spec.argv) + ')' if spec.swapped else ''}")

    # -- readiness -------------------------------------------------------------------------------
    def wait_ready(self, specs: Sequence[ProcessSpec] | None = None) -> None:
        """Block until every node (of ``specs``, default all) is up, publishing and honouring its contract.

        Raises:
            RunnerError: a node died, or was not ready within ``ready_timeout`` (with reason).
        """
        specs = self.specs if specs is None else list(specs)
        os.environ["ROS_DOMAIN_ID"] = str(self.domain_id)
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from thor_wbc.ros.graph import TopicWatch, check_contract, spin_until

        context = rclpy.Context()
        rclpy.init(context=context, args=[])
        try:
            probe = rclpy.create_node("stack_runner_probe", context=context, start_parameter_services=False)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(probe)
            watched = {}
            for spec in specs:
                iface = spec.interface
                if iface.ready_topic:
                    topic = next(t for t in iface.publishes if t.name == iface.ready_topic)
                    watched[topic.name] = (topic.type, topic.qos)
            watch = TopicWatch(probe, watched)

            def all_ready() -> bool:
                self._raise_if_dead()
                if self._stopping:
                    raise RunnerError("interrupted while waiting for the nodes")
                rejected = self._scan_rejections()
                if rejected:
                    raise RunnerError("a node's output is rejected, so the loop cannot start:\n  "
                                      + "\n  ".join(rejected))
                return all(n > 0 for n in watch.counts.values())

            if not spin_until(executor, all_ready, self.ready_timeout):
                silent = [t for t, n in watch.counts.items() if n == 0]
                problems = [p for s in specs for p in check_contract(probe, s.interface)]
                raise RunnerError(f"not ready after {self.ready_timeout:.0f} s: no message yet on {silent}"
                                  + ("; topic contract not honoured:\n  " + "\n  ".join(map(str, problems))
                                     if problems else ""))
            problems = []
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline:
                problems = [p for s in specs for p in check_contract(probe, s.interface)]
                if not problems:
                    break
                spin_until(executor, lambda: False, 0.2)
            if problems:
                raise RunnerError("topic contract not honoured:\n  " + "\n  ".join(map(str, problems)))
            on_graph = sorted(n for n in probe.get_node_names() if n != probe.get_name())
            executor.shutdown()
            probe.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
        if len(specs) == len(self.specs):
            self.say(f"[runner] all {len(self.specs)} nodes up and publishing on ROS_DOMAIN_ID={self.domain_id}; "
                     f"logs in {self.log_dir}")
            self.say(f"[runner] on the ROS graph: {', '.join(on_graph)}")

    # -- supervision -----------------------------------------------------------------------------
    def _raise_if_dead(self) -> None:
        for spec in self.specs:
            code = spec.process.poll() if spec.process else None
            if code is not None and spec.name not in self.dead:
                raise NodeDied(f"node '{spec.name}' (pid {spec.process.pid}) exited with {describe_exit(code)}; "
                                  f"last lines of {spec.log_path}:\n{tail(spec.log_path)}")

    def check(self) -> None:
        """Raise :class:`NodeDied` if a node has exited (for callers with their own loop); report
        (``say``, once per pair) a node whose output another one rejects."""
        self._raise_if_dead()
        for line in self._scan_rejections():
            self.say(f"[runner] warning: {line}")

    def _scan_rejections(self, period: float = 0.5) -> list[str]:
        """New ``input rejected`` lines (:data:`~thor_wbc.ros.interfaces.INPUT_REJECTED`) in the nodes'
        logs, each as a sentence naming the node that publishes the topic; each pair once."""
        now = time.monotonic()
        if now < self._next_log_scan:
            return []
        self._next_log_scan = now + period
        out = []
        for spec in self.specs:
            if spec.log_path is None or not spec.log_path.exists():
                continue
            with open(spec.log_path, "rb") as f:
                f.seek(self._log_offsets.get(spec.name, 0))
                chunk = f.read()
            end = chunk.rfind(b"\n") + 1                     # whole lines only
            self._log_offsets[spec.name] = self._log_offsets.get(spec.name, 0) + end
            for line in chunk[:end].decode(errors="replace").splitlines():
                if INPUT_REJECTED not in line:
                    continue
                topic, _, why = line.split(INPUT_REJECTED, 1)[1].partition(": ")
                if (spec.name, topic) in self._rejections_said:
                    continue
                self._rejections_said.add((spec.name, topic))
                senders = [f"'{s.name}'" + (f" (swapped: {' '.join(s.argv)})" if s.swapped else "")
                           for s in self.specs if s is not spec and any(t.name == topic for t in s.interface.publishes)]
                out.append(f"{' and '.join(senders) or 'a node outside this run'} sends {topic} that "
                           f"'{spec.name}' rejects: {why}")
        return out

    def _serve(self, channel) -> None:
        """Run the swap requests that came on the control channel (:mod:`thor_wbc.ros.swap_channel`)."""
        for request, reply in channel.take():
            name = request.get("swap")
            self.say(f"[runner] swap requested: {name} = {' '.join(request.get('argv') or ['(its default)'])}")
            try:
                reply(True, self.swap(name, request.get("argv"), bool(request.get("overlap"))))
            except RunnerError as exc:       # the run goes on without it; another swap can follow
                self.say(f"[runner] swap of {name} failed: {exc}")
                self.dead.update(s.name for s in self.specs if s.name == name)
                reply(False, str(exc))

    def _restart_dead(self, restart: Sequence[str]) -> None:
        """Start again, with the same command and ROS arguments, each node of ``restart`` that died."""
        for spec in self.specs:
            code = spec.process.poll() if spec.process else None
            if code is None or spec.name not in restart or spec.name in self.dead:
                continue
            t0 = time.monotonic()
            self.say(f"[runner] {spec.name} (pid {spec.process.pid}) exited with {describe_exit(code)}; "
                     f"restarting it (--restart); last lines of {spec.log_path}:\n{tail(spec.log_path)}")
            self._start_replacement(spec, spec.argv if spec.swapped else None)
            self._write_pids()
            self.wait_ready([spec])
            self.restarts[spec.name] = self.restarts.get(spec.name, 0) + 1
            self.say(f"[runner] restarted {spec.name} (pid {spec.process.pid}, restart "
                     f"{self.restarts[spec.name]}): it honours the contract and publishes "
                     f"{time.monotonic() - t0:.2f} s after its death was seen; log {spec.log_path}")

    def supervise(self, duration: float | None = None, poll: float = 0.1, keep_going: bool = False,
                  channel=None, restart: Sequence[str] = ()) -> None:
        """Return after ``duration`` s (None: until :meth:`request_stop`); raise when a node dies.

        A node named in ``restart`` that dies is started again (same command and ROS arguments,
        checked against the contract as at start-up), counted in :attr:`restarts`. Without
        ``keep_going`` any other death raises after :data:`DEATH_GRACE_S`, so that the drives'
        safe stop is published and recorded first. With ``keep_going`` a death is reported
        (``say``) and the others keep running; the dead are listed in :attr:`dead` and
        :class:`NodeDied` is raised when the run ends.
        """
        deadline = None if duration is None else time.monotonic() + duration
        died: NodeDied | None = None
        while not self._stopping and (deadline is None or time.monotonic() < deadline):
            for line in self._scan_rejections():
                self.say(f"[runner] warning: {line}")
            if channel is not None:
                self._serve(channel)
            if restart:
                self._restart_dead(restart)
            try:
                self._raise_if_dead()
            except NodeDied as exc:
                if not keep_going:
                    # the drives' safe stop (their command timeout, /drives/state) goes out and into
                    # a bag before the rest of the stack is torn down
                    time.sleep(DEATH_GRACE_S)
                    raise
                died = exc
                self.dead.update(s.name for s in self.specs if s.process and s.process.poll() is not None)
                self.say(f"[runner] error: {exc}\n[runner] keeping the other nodes running (--keep-going)")
            time.sleep(poll)
        if died is not None:
            raise NodeDied(f"node(s) {sorted(self.dead)} died during the run")

    def swap(self, name: str, argv: list[str] | None = None, overlap: bool = False) -> str:
        """Replace the running node ``name`` by ``argv`` (None: its default command), started with the
        same ROS arguments and checked against the same contract; return what happened.

        In lockstep the simulator waits meanwhile (no command, no step) and republishes its sample
        for the new node; in real time the drives go to safe damping when the controller is the one
        swapped (their command timeout) until commands come again. With ``overlap`` the new process
        is started and checked first and the old one stopped after (make before break: no gap, both
        answer for a moment)."""
        spec = next((s for s in self.specs if s.name == name), None)
        if spec is None:
            raise RunnerError(f"no node '{name}' in this run (have {[s.name for s in self.specs]})")
        if overlap:
            return self._swap_overlapping(spec, argv)
        t0 = time.monotonic()
        self._stop_process(spec.process)
        t_stopped = time.monotonic()
        self._start_replacement(spec, argv)
        self._write_pids()
        self.wait_ready([spec])
        gap = time.monotonic() - t_stopped
        text = (f"swapped {name}: old process stopped in {t_stopped - t0:.2f} s, the new one (pid "
                f"{spec.process.pid}, {' '.join(spec.argv)}) honours the contract and publishes after a gap of "
                f"{gap:.2f} s; log {spec.log_path}")
        if name in CONTROL_NODES and self._realtime():
            text += (f"; in real time the drives were in safe damping for that gap (the robot stands about "
                     f"{DAMPING_STAND_S} s in damping): swap the controller with --overlap")
        self.say(f"[runner] {text}")
        return text

    def _realtime(self) -> bool:
        sim = next((s for s in self.specs if s.name == "sim_bridge"), None)
        return sim is not None and sim.overrides.get("mode") == "realtime"

    def _stop_process(self, proc: subprocess.Popen | None) -> None:
        """SIGINT ``proc``'s group, SIGKILL it after ``stop_timeout``; reap it."""
        if proc is None or proc.poll() is not None:
            return
        _signal_group(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=self.stop_timeout)
        except subprocess.TimeoutExpired:
            _signal_group(proc.pid, signal.SIGKILL)
            proc.wait()

    def _start_replacement(self, spec: ProcessSpec, argv: list[str] | None) -> None:
        """Start ``argv`` (None: the node's default command) as ``spec``'s new process, logging to
        ``NAME.swapN.log``."""
        spec.argv, spec.swapped = (argv, True) if argv else (default_command(spec.name), False)
        self._swaps += 1
        self._start(spec, log_name=f"{spec.name}.swap{self._swaps}.log")
        self.dead.discard(spec.name)

    def _wait_second_publisher(self, spec: ProcessSpec, settle: float = 1.0) -> None:
        """Until the new process publishes the node's ready topic beside the old one, then ``settle`` s."""
        os.environ["ROS_DOMAIN_ID"] = str(self.domain_id)
        import rclpy

        topic = spec.interface.ready_topic
        context = rclpy.Context()
        rclpy.init(context=context, args=[])
        try:
            probe = rclpy.create_node("stack_runner_swap_probe", context=context, start_parameter_services=False)
            deadline = time.monotonic() + self.ready_timeout
            while probe.count_publishers(topic) < 2:
                self._raise_if_dead()
                if time.monotonic() > deadline:
                    raise RunnerError(f"the new {spec.name} did not publish {topic} within {self.ready_timeout:.0f} s")
                time.sleep(0.1)
            time.sleep(settle)
            probe.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)

    def _swap_overlapping(self, spec: ProcessSpec, argv: list[str] | None) -> str:
        old, t0 = spec.process, time.monotonic()
        self._start_replacement(spec, argv)
        try:
            self._wait_second_publisher(spec)
            self.wait_ready([spec])
        finally:
            t_up = time.monotonic()
            self._stop_process(old)
            self._write_pids()
        text = (f"swapped {spec.name} (make before break): the new process (pid {spec.process.pid}, "
                f"{' '.join(spec.argv)}) honours the contract after {t_up - t0:.2f} s beside the old one, which "
                f"then stopped in {time.monotonic() - t_up:.2f} s; no gap; log {spec.log_path}")
        self.say(f"[runner] {text}")
        return text

    def request_stop(self, *_: object) -> None:
        self._stopping = True

    def stop(self) -> dict[str, str]:
        """SIGINT every process group, SIGKILL what is left after ``stop_timeout``, reap all.

        Returns, and says, the nodes that did not exit cleanly (killed, or a non-zero exit or a
        signal such as SIGSEGV during their shutdown), with how; a node that died before the
        stop was already reported by :meth:`supervise`.
        """
        alive = [s for s in self.specs if s.process and s.process.poll() is None]
        for spec in alive:
            _signal_group(spec.process.pid, signal.SIGINT)
        deadline = time.monotonic() + self.stop_timeout
        unclean: dict[str, str] = {}
        for spec in alive:
            try:
                code = spec.process.wait(timeout=max(0.0, deadline - time.monotonic()))
                if code != 0:
                    unclean[spec.name] = f"exited with {describe_exit(code)} while stopping"
            except subprocess.TimeoutExpired:
                unclean[spec.name] = f"ignored SIGINT for {self.stop_timeout:.0f} s: killed"
        for spec in self.specs:
            if spec.process:
                _signal_group(spec.process.pid, signal.SIGKILL)  # also any grandchildren left behind
                spec.process.wait()
        for name, how in unclean.items():
            self.say(f"[runner] {name} {how} (see {self.log_dir / (name + '.log')})")
        return unclean


def stop_processes(procs: Sequence[subprocess.Popen], timeout: float = 10.0) -> list[int | None]:
    """SIGTERM each live process, SIGKILL its process group after ``timeout`` s; reap all.

    For processes started with ``start_new_session=True`` outside a :class:`StackRunner`
    (tests, benchmarks). Returns the exit codes (None: it had to be killed).
    """
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    codes: list[int | None] = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=timeout))
        except subprocess.TimeoutExpired:
            _signal_group(p.pid, signal.SIGKILL)
            p.wait()
            codes.append(None)
    return codes


def describe_exit(code: int) -> str:
    """'signal SIGSEGV' for a negative return code, 'code 3' otherwise."""
    return f"signal {signal.Signals(-code).name}" if code < 0 else f"code {code}"


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        pass
