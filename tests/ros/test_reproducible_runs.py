"""Two lockstep runs of the same scenario record the same messages, one of them beside a CPU hog;
a recorded run replayed through the estimator and through the controller alone reproduces their
outputs exactly, beside a CPU hog; a changed estimator parameter shows where the outputs part.

Through the README's main entry point (``scripts/demo.py``: five node processes, SEA drives over
the emulated CAN bus, the recorder in its own process), compared by ``scripts/compare_bags.py``
and ``scripts/replay_bag.py --through``: every topic, stamps and data, wall-clock fields excepted
(listed by the report).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from thor_wbc.ros.runner import stop_processes

pytestmark = pytest.mark.ros
SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"
HOG = "import time\nend = time.monotonic() + 900\nwhile time.monotonic() < end:\n    pass\n"


def _demo(out: Path, domain: int, scenario: str = "stand_push") -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(SCRIPTS / "demo.py"), "--scenario", scenario, "--no-video",
                             "--drive-mode", "sea", "--out", str(out), "--domain-id", str(domain)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _replay(bag: Path, node: str, out: Path, domain: int, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPTS / "replay_bag.py"), str(bag), "--through", node, "-o", str(out),
                           *extra], capture_output=True, text=True, timeout=900,
                          env={**os.environ, "ROS_DOMAIN_ID": str(domain)})


@pytest.mark.alone              # its CPU hog and two stacks at once would starve the other worker's tests
@pytest.mark.slow(minutes=9)
def test_two_runs_give_identical_bags_and_a_replay_through_a_node_reproduces_it(domain_id, tmp_path):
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
    figures = json.loads(res.stdout.strip().splitlines()[-1])
    assert figures["identical"] and figures["first_difference_s"] is None
    robot = figures["topics"]["/state/robot"]
    assert robot["matched"] > 7000, robot           # 15 s at 500 Hz, compared sample by sample
    for topic in ("/joint_states", "/joint_command", "/wbc/diagnostics", "/behavior/status", "/behavior/contacts",
                  "/sim/pushes"):
        assert figures["topics"][topic]["matched"] > 0, topic

    # the same bag through the estimator and through the controller alone, a CPU hog beside them
    bag = tmp_path / "a" / "bag"
    hog = subprocess.Popen([sys.executable, "-c", HOG], start_new_session=True)
    try:
        for node, outputs in (("state_estimator", ("/state/robot", "/state/odom")),
                              ("wbc_controller", ("/joint_command", "/wbc/diagnostics"))):
            res = _replay(bag, node, tmp_path / node, domain_id)
            print(res.stdout[-3000:])
            assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
            assert "IDENTICAL" in res.stdout and (tmp_path / node / "report.txt").is_file()
            for topic in outputs:
                row = next(line for line in res.stdout.splitlines() if line.startswith(topic + " "))
                assert int(row.split()[1]) > 7000, row             # matched messages
        # one Kalman noise value changed: the report names the fields and the first divergent stamp
        res = _replay(bag, "state_estimator", tmp_path / "changed", domain_id,
                      "--param", "kalman.leg_joints.measurement_noise:=4.0e-3")
        print(res.stdout[-3000:])
        assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
        assert "DIFFERENT: first difference at t=0.0020 s" in res.stdout
        assert (tmp_path / "changed" / "diff.png").stat().st_size > 10_000
        bad = _replay(bag, "state_estimator", tmp_path / "typo", domain_id, "--param", "kalman.joint.r:=1")
        assert bad.returncode == 3 and "has no parameter ['kalman.joint.r']" in bad.stderr, bad.stderr
    finally:
        stop_processes([hog])


@pytest.mark.alone
@pytest.mark.slow(minutes=5)
def test_two_runs_of_a_walk_give_identical_bags_beside_a_cpu_hog(domain_id, tmp_path):
    """A goal, its plan, a replan at every step (the behaviour holds for it), footsteps and touchdowns."""
    hog = subprocess.Popen([sys.executable, "-c", HOG], start_new_session=True)
    runs = []
    try:
        runs = [_demo(tmp_path / "a", domain_id, "walk_short"), _demo(tmp_path / "b", domain_id + 100, "walk_short")]
        for proc in runs:
            out, _ = proc.communicate(timeout=900)
            assert proc.returncode == 0, out
    finally:
        stop_processes([hog, *runs])
    res = subprocess.run([sys.executable, str(SCRIPTS / "compare_bags.py"), str(tmp_path / "a" / "bag"),
                          str(tmp_path / "b" / "bag"), "--json"], capture_output=True, text=True, timeout=600)
    print(res.stdout)
    assert res.returncode == 0, res.stdout + res.stderr
    topics = json.loads(res.stdout.strip().splitlines()[-1])["topics"]
    assert topics["/planner/footsteps"]["matched"] >= 3, "a goal plan and replans"
    assert topics["/planner/replan_request"]["matched"] >= 2
    assert topics["/state/robot"]["matched"] > 2000
