"""Two lockstep runs of the same scenario record the same messages, one of them beside a CPU hog.

Through the README's main entry point (``scripts/demo.py``: five node processes, SEA-free ideal
drives, the recorder in its own process), compared by ``scripts/compare_bags.py``: every topic,
stamps and data, wall-clock fields excepted (listed by the report).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from thor_wbc.ros.runner import stop_processes

pytestmark = pytest.mark.ros
SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"
HOG = "import time\nend = time.monotonic() + 900\nwhile time.monotonic() < end:\n    pass\n"


def _demo(out: Path, domain: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(SCRIPTS / "demo.py"), "--scenario", "stand_push", "--no-video",
                             "--out", str(out), "--domain-id", str(domain)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


@pytest.mark.slow(minutes=5)
def test_two_runs_of_a_scenario_give_identical_bags_also_beside_a_cpu_hog(domain_id, tmp_path):
    hog = subprocess.Popen([sys.executable, "-c", HOG], start_new_session=True)
    runs = []
    try:
        runs = [_demo(tmp_path / "a", domain_id), _demo(tmp_path / "b", domain_id + 100)]
        outs = []
        for proc in runs:
            try:
                out, _ = proc.communicate(timeout=900)
            except subprocess.TimeoutExpired:
                stop_processes([proc])
                out, _ = proc.communicate()
                pytest.fail("a demo run did not finish in 900 s:\n" + out)
            outs.append(out)
            assert proc.returncode == 0, out
    finally:
        stop_processes([hog, *runs])
    assert all("on a gated simulator" in out for out in outs), outs[0]
    res = subprocess.run([sys.executable, str(SCRIPTS / "compare_bags.py"), str(tmp_path / "a" / "bag"),
                          str(tmp_path / "b" / "bag"), "--json"], capture_output=True, text=True, timeout=600)
    print(res.stdout)
    assert res.returncode == 0, res.stdout + res.stderr
    import json
    figures = json.loads(res.stdout.strip().splitlines()[-1])
    assert figures["identical"] and figures["first_difference_s"] is None
    robot = figures["topics"]["/state/robot"]
    assert robot["matched"] > 7000, robot           # 15 s at 500 Hz, compared sample by sample
    for topic in ("/joint_states", "/joint_command", "/wbc/diagnostics", "/behavior/status", "/behavior/contacts",
                  "/sim/pushes"):
        assert figures["topics"][topic]["matched"] > 0, topic
