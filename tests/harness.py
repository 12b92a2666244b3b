"""Topic-level test harness: the stack as real processes, and a probe node in the test."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUN_STACK = REPO / "scripts" / "run_stack.py"


def start_node(module: str, name: str, params: str, log: Path, domain_id: int, *overrides: str) -> subprocess.Popen:
    """One node as its own process (``python -m module``) with ``params/<params>`` and ``-p`` overrides,
    on ``domain_id`` and loopback only, its output in ``log``; stop it with
    :func:`thor_wbc.ros.runner.stop_processes`. For tests of a node without the whole stack."""
    args = [sys.executable, "-u", "-m", module, "--ros-args", "-r", f"__node:={name}",
            "--params-file", str(REPO / "params" / params)]
    for o in overrides:
        args += ["-p", o]
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    with open(log, "wb") as out:
        return subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, env=env, cwd=REPO, start_new_session=True)


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for our purposes
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


class StackProcess:
    """``scripts/run_stack.py`` in a subprocess, on its own domain, logs under ``log_dir``."""

    def __init__(self, domain_id: int, log_dir: Path, args: list[str], ready_timeout: float = 90.0) -> None:
        self.domain_id = domain_id
        self.log_dir = log_dir
        self.args = args
        self.ready_timeout = ready_timeout
        self.proc: subprocess.Popen | None = None
        self.output: list[str] = []
        self.up_at: float | None = None
        """Unix time [s] at which the runner said every node is up and publishing."""

    def start(self) -> None:
        cmd = [sys.executable, "-u", str(RUN_STACK), "--domain-id", str(self.domain_id),
               "--log-dir", str(self.log_dir), "--ready-timeout", str(self.ready_timeout - 10), *self.args]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True, env=dict(os.environ))
        deadline = time.monotonic() + self.ready_timeout
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line and self.proc.poll() is not None:
                break
            self.output.append(line)
            if "nodes up and publishing" in line:
                self.up_at = time.time()
            if "[runner] running" in line:
                return
        raise AssertionError("stack did not come up:\n" + self.text() + self.node_logs())

    def text(self) -> str:
        return "".join(self.output)

    def node_logs(self) -> str:
        return "".join(f"\n--- {p.name} ---\n" + p.read_text(errors="replace")[-3000:]
                       for p in sorted(self.log_dir.glob("*.log")))

    def pids(self) -> dict[str, int]:
        return json.loads((self.log_dir / "pids.json").read_text())["nodes"]

    def wait(self, timeout: float) -> int:
        """Wait for the runner to exit; collect the rest of its output; return its exit code."""
        out, _ = self.proc.communicate(timeout=timeout)
        self.output.append(out)
        return self.proc.returncode

    def stop(self) -> None:
        """SIGTERM the runner, then make sure no process of the run is left."""
        if self.proc is None:
            return
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        try:
            pids = self.pids().values()
        except (OSError, ValueError):
            pids = ()
        for pid in pids:
            if pid_alive(pid):
                os.killpg(pid, signal.SIGKILL)


class Probe:
    """An rclpy node in the test process, on the test's domain."""

    def __init__(self, domain_id: int) -> None:
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[])
        self.node = rclpy.create_node("test_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def collect(self, topic: str, msg_type, qos_name: str = "stream", depth: int | None = None) -> list:
        """Subscribe with the contract's QoS (``depth`` overrides its history depth); return the list it fills."""
        import copy

        from thor_wbc.ros.qos import qos

        profile = qos(qos_name)
        if depth is not None:
            profile = copy.copy(profile)
            profile.depth = depth
        box: list = []
        self.node.create_subscription(msg_type, topic, box.append, profile)
        return box

    def spin_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
