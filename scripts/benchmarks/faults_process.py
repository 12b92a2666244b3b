"""Process faults of the fault campaign: a node killed (and restarted by the runner) or the
simulator stalled, on the whole stack as separate processes (``scripts/run_stack.py``).

Each case starts its own stack on its own ROS domain, lets it stand ``SETTLE`` s of sim time,
acts (SIGKILL one node; SIGSTOP the simulator for ``STALL_S`` s), and watches ``WATCH`` s of
sim time after it: the ground-truth CoM (a fall: below ``FALL_COM_Z``), the drives' mode on
``/drives/state`` and the runner's own words. Outcomes as in :mod:`benchmarks.faults`.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from benchmarks.faults import actual_text

REPO = Path(__file__).resolve().parents[2]
SETTLE, WATCH, STALL_S = 2.0, 3.0, 1.0
FALL_COM_Z = 0.85
DOMAIN_BASE = 200                      # the campaign's own ROS domains, one per case
NODES = "--nodes=sim_bridge,state_estimator,behavior,wbc_controller"


@dataclass(frozen=True)
class ProcessCase:
    name: str
    expected: str                       # "stands" or "safe"
    kill: str = ""                      # the node SIGKILLed
    stall: bool = False                 # sim_bridge stopped for STALL_S wall seconds
    args: tuple[str, ...] = ()          # run_stack.py arguments beyond the nodes
    safe_within: float = 0.0            # "safe": bound on the time to safe mode [s]


PROCESS_CASES = (
    ProcessCase("state estimator killed, restarted (lockstep)", "stands", kill="state_estimator",
                args=("--restart=state_estimator",)),
    ProcessCase("behaviour killed, restarted (lockstep)", "stands", kill="behavior", args=("--restart=behavior",)),
    # the drives' own command timeout (sim_bridge command_timeout 0.05 s) plus one period
    ProcessCase("controller killed (real time, 250 Hz)", "safe", kill="wbc_controller",
                args=("--realtime", "--rate-hz=250"), safe_within=0.06),
    ProcessCase(f"sim time stalls {STALL_S:g} s (sim_bridge stopped, lockstep)", "stands", stall=True),
)


def _expected_text(case: ProcessCase) -> str:
    return {"stands": "keeps standing, no safe mode",
            "safe": f"safe damping within {case.safe_within * 1000:.0f} ms, reported"}[case.expected]


def _sec(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def trial(case: ProcessCase, index: int, domain: int | None = None) -> dict:
    """Run one case on a fresh stack (on ``domain``, default ``DOMAIN_BASE + index``); the same
    keys as :func:`benchmarks.faults.trial`."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped

    from thor_wbc.ros.qos import qos

    domain = DOMAIN_BASE + index if domain is None else domain
    log_dir = Path(tempfile.mkdtemp(prefix="thor_faults_"))
    cmd = [sys.executable, "-u", str(REPO / "scripts" / "run_stack.py"), NODES, *case.args,
           "--domain-id", str(domain), "--log-dir", str(log_dir)]
    runner = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              start_new_session=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    out: list[str] = []
    try:
        node = rclpy.create_node("fault_campaign_probe", context=context)
        com: list[tuple[float, float]] = []
        states: list[tuple[float, int, str]] = []
        node.create_subscription(PointStamped, "/ground_truth/com",
                                 lambda m: com.append((_sec(m.header.stamp), m.point.z)), qos("stream"))
        node.create_subscription(DiagnosticArray, "/drives/state", lambda m: states.append(
            (_sec(m.header.stamp), m.status[0].level[0], m.status[0].message)), qos("latched"))
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)

        def spin_until(cond, timeout: float) -> bool:
            end = time.monotonic() + timeout
            while time.monotonic() < end and runner.poll() is None:
                executor.spin_once(timeout_sec=0.05)
                if cond():
                    return True
            return cond()

        if not spin_until(lambda: com and com[-1][0] > SETTLE, 180):
            raise RuntimeError(f"{case.name}: the stack did not stand {SETTLE} s; logs in {log_dir}")
        pids = _pids(log_dir)
        t0 = com[-1][0]
        if case.kill:
            os.kill(pids[case.kill], signal.SIGKILL)
        if case.stall:
            os.killpg(pids["sim_bridge"], signal.SIGSTOP)
            time.sleep(STALL_S)
            os.killpg(pids["sim_bridge"], signal.SIGCONT)
        spin_until(lambda: com[-1][0] > t0 + WATCH, 120)
    finally:
        rclpy.try_shutdown(context=context)
        if runner.poll() is None:
            runner.send_signal(signal.SIGINT)
        try:
            out.append(runner.communicate(timeout=60)[0] or "")
        except subprocess.TimeoutExpired:
            os.killpg(runner.pid, signal.SIGKILL)
            out.append(runner.communicate()[0] or "")
    after = [z for t, z in com if t > t0]
    fell_at = next((t for t, z in com if t > t0 and z < FALL_COM_Z), None)
    safe_at = next(((t, msg) for t, level, msg in states if t >= t0 and level >= 1), None)
    to_safe = safe_at[0] - t0 if safe_at else math.nan
    lines = "".join(out).splitlines()
    said = ([line.strip() for line in lines if "[runner] restarted" in line]
            or [line.strip() for line in lines if "exited with" in line or "died" in line])
    told = "; ".join(([safe_at[1]] if safe_at else ["nothing: drives ok"]) + said[:1])
    stood = fell_at is None and safe_at is None and len(after) > 0
    safe = safe_at is not None and (fell_at is None or fell_at >= safe_at[0])
    ok = {"stands": stood, "safe": safe and to_safe <= case.safe_within}[case.expected]
    return {"case": case.name, "support": "double (stack)", "expected": _expected_text(case),
            "actual": actual_text(fell_at is not None, to_safe, safe_at[1] if safe_at else ""),
            "fell": fell_at is not None, "fall_after": fell_at - t0 if fell_at is not None else math.nan,
            "safe_after": to_safe, "told": told, "as_expected": ok,
            "min_com_height": min(after) if after else math.nan, "log_dir": str(log_dir)}


def _pids(log_dir: Path) -> dict[str, int]:
    return json.loads((log_dir / "pids.json").read_text())["nodes"]
