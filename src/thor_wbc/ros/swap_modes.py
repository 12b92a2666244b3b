"""The ways :class:`~thor_wbc.ros.runner.StackRunner` replaces a running node (``scripts/swap_node.py``).

* ``gap`` (break before make): stop the old process, start the new one. In real time the
  controller's gap is the new process's start-up (seconds), with the drives in safe damping.
* ``warm``: start the new process beside the old one and stop the old one at the new one's first
  message on the node's ready topic (told apart by the DDS writer's publication sequence number).
  The new process is then up, subscribed and answering, and the two compute side by side only
  for the few milliseconds of the switch (a second controller's answers to samples already
  answered are ignored by the simulator).
* ``overlap`` (make before break): both run until the new one has been checked; no gap, but two
  controllers share a CPU meanwhile (docs/experiments/swap_overlap.md).
"""
from __future__ import annotations

import os
import signal
import time

SWAP_MODES = ("gap", "warm", "overlap")
STARTUP_NICE = 19       # warm: the new process's nice value until its first answer (where it may be set back)
OLD_WRITER_SEQ = 50     # the old writer's messages seen before the new process starts


class _WriterWatch:
    """Tells the new process's messages from the old one's by the DDS publication sequence number:
    it counts per writer from 1, and one writer's messages arrive in order, so a message numbered
    below the highest seen so far is another (the new) writer's."""

    def __init__(self) -> None:
        self.old_max = 0
        self.new_first: float | None = None

    def on_message(self, _msg, info) -> None:
        seq = info.get("publication_sequence_number") or 0
        if 0 < seq < self.old_max:
            if self.new_first is None:
                self.new_first = time.monotonic()
        else:
            self.old_max = max(self.old_max, seq)


class SwapModes:
    """The ``warm`` and ``overlap`` swaps of :class:`~thor_wbc.ros.runner.StackRunner` (a mixin: it
    uses the runner's ``_start_replacement``, ``_stop_process``, ``wait_ready`` and ``say``)."""

    def _graph_probe(self):
        """An rclpy context and probe node on the run's domain; the caller shuts the context down."""
        os.environ["ROS_DOMAIN_ID"] = str(self.domain_id)
        import rclpy

        context = rclpy.Context()
        rclpy.init(context=context, args=[])
        return rclpy, context, rclpy.create_node("stack_runner_swap_probe", context=context,
                                                  start_parameter_services=False)

    def _swap_warm(self, spec, argv: list[str] | None) -> str:
        from rclpy.executors import SingleThreadedExecutor

        from thor_wbc.ros.graph import message_class, spin_until
        from thor_wbc.ros.interfaces import topic
        from thor_wbc.ros.qos import qos
        from thor_wbc.ros.run_config import RunnerError

        name = spec.interface.ready_topic
        if name is None:
            raise RunnerError(f"{spec.name} has no ready topic: a warm swap cannot see its first answer")
        ready = topic(name)
        old, old_argv, t0 = spec.process, (spec.argv, spec.swapped), time.monotonic()
        rclpy, context, probe = self._graph_probe()
        try:
            seen = _WriterWatch()
            probe.create_subscription(message_class(ready.type), name, seen.on_message, qos(ready.qos))
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(probe)
            if not spin_until(executor, lambda: seen.old_max > OLD_WRITER_SEQ, self.ready_timeout):
                raise RunnerError(f"the running {spec.name} publishes nothing on {name}: nothing to swap warm")
            nice = STARTUP_NICE if _may_renice() else 0
            self._start_replacement(spec, argv, nice=nice)
            try:
                def first_answer() -> bool:
                    self._raise_if_dead()
                    return seen.new_first is not None

                if not spin_until(executor, first_answer, self.ready_timeout):
                    raise RunnerError(f"the new {spec.name} sent nothing on {name} within {self.ready_timeout:.0f} s")
            except BaseException:
                self._stop_process(spec.process)
                spec.process, (spec.argv, spec.swapped) = old, old_argv      # the old one runs on
                raise
            _renice(old.pid, 19)                 # its shutdown must not take the CPU from the new one
            os.killpg(old.pid, signal.SIGINT)
            t_switch = time.monotonic()
            if nice:
                _renice(spec.process.pid, 0)
            executor.shutdown()
            probe.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
        self._stop_process(old)
        t_stopped = time.monotonic()
        self._write_pids()
        self.wait_ready([spec])
        text = (f"swapped {spec.name} (warm): the new process (pid {spec.process.pid}, {' '.join(spec.argv)}) "
                f"sent its first {name} {seen.new_first - t0:.2f} s after it started, and the old one was "
                f"told to stop {(t_switch - seen.new_first) * 1e3:.0f} ms after that (exited in "
                f"{t_stopped - t_switch:.2f} s); the new one honours the contract; log {spec.log_path}")
        self.say(f"[runner] {text}")
        return text

    def _wait_second_publisher(self, spec, settle: float = 1.0) -> None:
        """Until the new process publishes the node's ready topic beside the old one, then ``settle`` s."""
        rclpy, context, probe = self._graph_probe()
        try:
            topic = spec.interface.ready_topic
            deadline = time.monotonic() + self.ready_timeout
            while probe.count_publishers(topic) < 2:
                self._raise_if_dead()
                if time.monotonic() > deadline:
                    from thor_wbc.ros.run_config import RunnerError

                    raise RunnerError(f"the new {spec.name} did not publish {topic} within {self.ready_timeout:.0f} s")
                time.sleep(0.1)
            time.sleep(settle)
            probe.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)

    def _swap_overlapping(self, spec, argv: list[str] | None) -> str:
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


def _renice(pid: int, nice: int) -> None:
    """Every thread of ``pid`` to ``nice`` (Linux keeps it per thread; raising it is always allowed)."""
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except FileNotFoundError:
        return
    for tid in tasks:
        try:
            os.setpriority(os.PRIO_PROCESS, int(tid), nice)
        except (ProcessLookupError, PermissionError):
            pass           # the thread ended meanwhile, or lowering nice is not allowed here


def _may_renice() -> bool:
    """Whether this process may set a nice value back to 0 (root, or RLIMIT_NICE allows it)."""
    import resource

    soft = resource.getrlimit(resource.RLIMIT_NICE)[0]
    return os.geteuid() == 0 or soft == resource.RLIM_INFINITY or soft >= 20
