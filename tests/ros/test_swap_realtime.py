"""The controller of a stack standing in real time goes silent or is swapped (issue 21). A gap
below the documented limit (``runner.DAMPING_STAND_S``; the controller paused for half of it) is
safe damping and the robot stands; a warm swap (``swap_node.py --warm``) keeps the gaps below the
limit and the robot standing; a swap's gap (break before make) is safe damping, the robot falls
within 1 s, and the runner says so. ``--overlap`` is not tested here: on 2 cores two
controllers computing side by side for a second can make the robot fall."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.alone]
SWAP = Path(__file__).resolve().parents[2] / "scripts" / "swap_node.py"


def _sec(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _swap(probe, run, *args: str) -> str:
    """Run swap_node.py while the probe keeps collecting; its output."""
    proc = subprocess.Popen([sys.executable, str(SWAP), "--run", str(run.log_dir), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert probe.spin_until(lambda: proc.poll() is not None, 240), "swap_node.py did not return"
    out = proc.stdout.read()
    assert proc.returncode == 0, out + run.text()
    return out


def _stand_in_real_time(stack, probe):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped

    from benchmarks.loop.stages import README_REFERENCE_US, machine_reference_us

    scale = min(1.0, README_REFERENCE_US / machine_reference_us())   # as test_full_stack_stands_in_real_time
    run = stack("--nodes=sim_bridge,state_estimator,behavior,wbc_controller", "--realtime", "--rate-hz=250",
                f"--time-scale={scale:.3f}")
    com = probe.collect("/ground_truth/com", PointStamped, depth=5000)
    states = probe.collect("/drives/state", DiagnosticArray, "latched", depth=100)
    assert probe.spin_until(lambda: com and _sec(com[-1].header.stamp) > 2.0, 60), "the stack did not run 2 s"
    return run, com, states, scale


@pytest.mark.slow(minutes=2)
def test_a_controller_gap_below_the_documented_limit_is_safe_damping_and_the_robot_stands(stack, probe):
    from thor_wbc.ros.runner import DAMPING_STAND_S

    run, com, states, scale = _stand_in_real_time(stack, probe)
    pid = run.pids()["wbc_controller"]
    n_before, gap_wall = len(states), 0.5 * DAMPING_STAND_S / scale
    os.kill(pid, signal.SIGSTOP)                     # the controller silent: no command for the gap
    try:
        time.sleep(gap_wall)
    finally:
        os.kill(pid, signal.SIGCONT)
    t_resumed = _sec(com[-1].header.stamp)
    assert probe.spin_until(lambda: _sec(com[-1].header.stamp) > t_resumed + 3.0, 60), run.text()
    changes = [(st.status[0].level[0], st.status[0].message, float(st.status[0].values[0].value))
               for st in states[n_before:]]
    damped = [c for c in changes if c[0] >= 1]
    resumed = [c for c in changes if c[0] == 0 and damped and c[2] > damped[0][2]]
    z = min(m.point.z for m in com)
    print(f"controller paused {gap_wall:.2f} s wall ({0.5 * DAMPING_STAND_S:.2f} s sim): drives {changes}; "
          f"CoM min {z:.3f} m")
    assert damped and "timeout" in damped[0][1], f"the drives did not go to safe damping in the gap: {changes}"
    assert resumed, f"the drives did not come back to normal operation after the gap: {changes}"
    assert resumed[0][2] - damped[0][2] < DAMPING_STAND_S, f"the damping lasted beyond the limit: {changes}"
    assert z > 0.85, f"the CoM dropped to {z:.3f} m: the robot fell in a gap below the documented limit"


@pytest.mark.slow(minutes=2)
@pytest.mark.flaky(reruns=1)    # 7 of 7 stood, but the start-up's damping reached 0.3 s of the 0.4 s limit once
def test_the_controller_swapped_warm_in_real_time_has_a_gap_below_the_limit_and_the_robot_stands(stack, probe):
    from thor_wbc.ros.runner import DAMPING_STAND_S

    run, com, states, _ = _stand_in_real_time(stack, probe)
    n_before = len(states)
    out = _swap(probe, run, "--warm", "wbc_controller")
    assert "swapped wbc_controller (warm)" in out and "honours the contract" in out, out
    t_swapped = _sec(com[-1].header.stamp)
    assert probe.spin_until(lambda: _sec(com[-1].header.stamp) > t_swapped + 3.0, 60), run.text()
    changes = [(st.status[0].level[0], st.status[0].message, float(st.status[0].values[0].value))
               for st in states[n_before:]]
    episodes, start = [], None                       # (start, length) of each stretch in damping
    for level, _, t in changes:
        if level >= 1 and start is None:
            start = t
        elif level == 0 and start is not None:
            episodes.append((round(start, 3), round(t - start, 3)))
            start = None
    z = min(m.point.z for m in com)
    print(f"warm swap: damping episodes (start, length) {episodes}; CoM min {z:.3f} m; {out.strip()}")
    assert not changes or changes[-1][0] == 0, f"the drives did not come back to normal operation: {changes}"
    assert all(length < DAMPING_STAND_S for _, length in episodes), f"a gap beyond the limit: {changes}"
    assert z > 0.85, f"the CoM dropped to {z:.3f} m across the warm swap: the robot fell"
    run.stop()
    assert "swapped wbc_controller (warm)" in run.text()


@pytest.mark.slow(minutes=2)
def test_the_controller_swapped_in_real_time_leaves_the_drives_in_safe_damping_for_the_gap(stack, probe):
    from diagnostic_msgs.msg import DiagnosticArray

    run, com, _, _ = _stand_in_real_time(stack, probe)
    drives = probe.collect("/drives/diagnostics", DiagnosticArray, "status", depth=1000)
    assert probe.spin_until(lambda: drives, 10), "no /drives/diagnostics"
    n_before = len(drives)
    out = _swap(probe, run, "wbc_controller")
    assert "safe damping for that gap" in out and "--warm" in out, out
    levels = [d.status[0].level for d in drives[n_before:]]
    levels = [lv[0] if isinstance(lv, bytes) else lv for lv in levels]
    assert max(levels) >= 1, "the drives were not in safe damping while no controller ran"
    damped = next(d for d in drives[n_before:] if (d.status[0].level[0] if isinstance(d.status[0].level, bytes)
                                                    else d.status[0].level) >= 1)
    t_damped = _sec(damped.header.stamp)
    fell = next((m for m in com if _sec(m.header.stamp) > t_damped and m.point.z < 0.85), None)
    print(f"gap swap: damping reported at {t_damped:.2f} s, CoM below "
          f"0.85 m {'never' if fell is None else f'{_sec(fell.header.stamp) - t_damped:.2f} s later'}; {out.strip()}")
    # the limit the runner and docs/lockstep.md state: the standing robot stays up about 0.4 s in damping
    assert fell is not None and _sec(fell.header.stamp) - t_damped < 1.0, "the robot stood on in damping"
    run.stop()                                         # collects the runner's output
    assert "safe damping for that gap" in run.text()
