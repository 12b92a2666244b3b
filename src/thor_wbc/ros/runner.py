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
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from thor_wbc.ros.interfaces import INPUT_REJECTED, NODES, NodeInterface
from thor_wbc.ros.run_config import (REALTIME_CONTROL_CHAIN, REALTIME_OVERRIDES, RunnerError,  # noqa: F401
                                     check_time_scale, cpu_layout, parse_cpu_list, parse_pins,
                                     timing_overrides)
from thor_wbc.ros.node_stats import STATS_DIR_ENV, stats_record_path
from thor_wbc.ros.swap_modes import SWAP_MODES, SwapModes

EXIT_OK = 0
EXIT_STARTUP_FAILED = 1
EXIT_NODE_DIED = 3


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


def default_command(name: str) -> list[str]:
    """``python -m <module>`` of a registered node, with this interpreter."""
    return [sys.executable, "-u", "-m", NODES[name].module]


def tail(path: Path | None, lines: int = 20) -> str:
    if path is None or not path.exists():
        return "(no log)"
    text = path.read_text(errors="replace").splitlines()
    return "\n".join("    " + line for line in text[-lines:]) or "    (log is empty)"


class StackRunner(SwapModes):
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

    def _start(self, spec: ProcessSpec, log_name: str | None = None, nice: int = 0) -> None:
        """Start ``spec``'s process with the run's ROS arguments, its output to ``log_name``, at the
        nice value ``nice`` (its threads inherit it)."""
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
        if nice:
            os.setpriority(os.PRIO_PROCESS, spec.process.pid, nice)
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
                reply(True, self.swap(name, request.get("argv"), request.get("mode", "gap")))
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

    def swap(self, name: str, argv: list[str] | None = None, mode: str = "gap") -> str:
        """Replace the running node ``name`` by ``argv`` (None: its default command), started with the
        same ROS arguments and checked against the same contract; return what happened.

        ``mode`` (:mod:`thor_wbc.ros.swap_modes`): ``gap`` stops the old process first. In lockstep
        the simulator waits meanwhile (no command, no step) and republishes its sample for the new
        node; in real time the drives go to safe damping when the controller is the one swapped
        (their command timeout) until commands come again. ``warm`` runs the new process beside
        the old one until its first message, then stops the old one; ``overlap`` runs both until
        the new one is checked."""
        spec = next((s for s in self.specs if s.name == name), None)
        if spec is None:
            raise RunnerError(f"no node '{name}' in this run (have {[s.name for s in self.specs]})")
        if mode not in SWAP_MODES:
            raise RunnerError(f"unknown swap mode {mode!r} (have {', '.join(SWAP_MODES)})")
        if mode == "warm":
            return self._swap_warm(spec, argv)
        if mode == "overlap":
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
                     f"{DAMPING_STAND_S} s in damping); --warm keeps the gap to the new process's first answer")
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

    def _start_replacement(self, spec: ProcessSpec, argv: list[str] | None, nice: int = 0) -> None:
        """Start ``argv`` (None: the node's default command) as ``spec``'s new process, logging to
        ``NAME.swapN.log``, at the nice value ``nice``."""
        spec.argv, spec.swapped = (argv, True) if argv else (default_command(spec.name), False)
        self._swaps += 1
        self._start(spec, log_name=f"{spec.name}.swap{self._swaps}.log", nice=nice)
        self.dead.discard(spec.name)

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
