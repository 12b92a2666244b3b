"""bench.py loop: it reads each node's counts and core time from the LoopStats line the node logs
at shutdown (the two formats must stay in step), and times the stages in one process."""
from __future__ import annotations

import math

from thor_wbc.bench.loop import _CORE, _STATS, in_process_stages_us
from thor_wbc.controller.closed_loop import ClosedLoop
from thor_wbc.nodes.queues import LoopStats


def test_bench_parses_the_nodes_shutdown_summary():
    stats = LoopStats()
    stats.answered, stats.skipped = 12, 3
    for section in ("sample", "core", "publish state"):
        with stats.timed(section):
            sum(range(1000))
    line = f"[INFO] [1.0] [state_estimator]: state_estimator: {stats.summary()}; 0 incomplete dropped"
    assert _STATS.findall(line) == [("12", "3")]
    (core_us,) = _CORE.findall(line)
    assert f"core {core_us} us x1" in line
    # "publish core ..."-like section names do not match: only the section named "core"
    assert _CORE.findall("answered 1 samples, skipped 0 stale, 0 decimated; mean wall time: "
                         "publish core 5 us x1") == []


def test_in_process_stage_timing_covers_every_node_and_leaves_the_classes_alone():
    stages = in_process_stages_us(seconds=0.1)
    assert set(stages) == {"sim_bridge", "state_estimator", "behavior", "wbc_controller"}
    assert all(math.isfinite(us) and us > 0.0 for us in stages.values()), stages
    assert stages["wbc_controller"] > stages["behavior"], "the QP tick is the controller's stage"
    loop = ClosedLoop("ideal")
    try:
        assert "step" not in vars(loop.estimator), "only the timed loop's instances were wrapped"
    finally:
        loop.close()


def test_cpus_option_is_checked_when_parsed(capsys):
    import argparse

    import pytest

    from thor_wbc.bench.loop import add_arguments

    parser = argparse.ArgumentParser(prog="bench.py loop")
    add_arguments(parser)
    args = parser.parse_args(["--cpus", "state_estimator=0", "--cpus", "behavior=0"])
    assert args.cpus == [{"state_estimator": {0}}, {"behavior": {0}}]
    for bad, why in (("planner=0", "not one of the nodes started"), ("state_estimator=99", "not all available"),
                     ("state_estimator", "NODE=CPUS")):
        with pytest.raises(SystemExit):
            parser.parse_args(["--cpus", bad])
        assert why in capsys.readouterr().err


def test_drive_mode_option_reaches_the_simulator(monkeypatch):
    """``--drive-mode sea`` runs the simulator with SEA drives (its override), the default keeps the params'."""
    import argparse

    import pytest

    from thor_wbc.bench import loop
    from thor_wbc.ros import runner

    parser = argparse.ArgumentParser(prog="bench.py loop")
    loop.add_arguments(parser)
    assert parser.parse_args([]).drive_mode is None
    with pytest.raises(SystemExit):
        parser.parse_args(["--drive-mode", "magic"])
    seen = []

    class Stop(Exception):
        pass

    def fake_runner(specs, *args, **kwargs):
        seen.append({s.name: dict(s.overrides) for s in specs})
        raise Stop

    monkeypatch.setattr(runner, "StackRunner", fake_runner)
    for drive_mode in ("sea", None):
        with pytest.raises(Stop):
            loop._measure("lockstep", 1.0, 1, drive_mode=drive_mode)
    assert seen[0]["sim_bridge"]["drive_mode"] == "sea"
    assert "drive_mode" not in seen[1].get("sim_bridge", {})
