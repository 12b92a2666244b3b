"""The recorder loses nothing over 60 s of the full standing stack while a CPU hog saturates
every core (issue 23)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.alone]
RECORD = Path(__file__).resolve().parents[2] / "scripts" / "record_bag.py"
STREAMS = ("/joint_states", "/imu", "/ft/left", "/ft/right", "/clock", "/state/robot", "/state/odom",
           "/behavior/status", "/joint_command", "/wbc/diagnostics", "/ground_truth/com")


@pytest.mark.slow(minutes=2)
def test_the_recorder_loses_nothing_over_60_s_of_the_full_stack_beside_a_cpu_hog(stack, tmp_path):
    stack("--nodes=sim_bridge,state_estimator,behavior,wbc_controller,planner")
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 2)]
    try:
        rec = subprocess.run([sys.executable, str(RECORD), "-o", str(tmp_path / "bag"), "--duration", "60"],
                             capture_output=True, text=True, timeout=180)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    out = rec.stdout + rec.stderr
    print(out)
    assert rec.returncode == 0, out                           # 4: loss proven
    rows = {line.split()[0]: line.split() for line in rec.stdout.splitlines() if line.startswith("/")}
    for topic in STREAMS:
        received, expected, lost = rows[topic][2:5]
        assert lost == "0" and received == expected, rows[topic]
        assert int(received) > 1000, f"{topic}: only {received} messages in 60 s: the stack hardly ran"
    for topic in ("/behavior/contacts", "/behavior/references", "/planner/status"):   # latched, before we started
        assert rows[topic][2] != "0", rows[topic]
