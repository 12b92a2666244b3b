"""bench.py loop: it reads each node's counts and core time from the stats record the node writes
at shutdown (the same figures as its log line), and times the stages in one process."""
from __future__ import annotations

import math

from benchmarks.loop.stack import node_figures
from benchmarks.loop.stages import in_process_stages_us
from sim_bridge.closed_loop import STAGES, ClosedLoop
from thor_wbc.params import PARAMS_DIR
from thor_wbc.ros.node_stats import STATS_DIR_ENV, read_stats_record, stats_record_path
from thor_wbc.ros.queues import LoopStats


def test_the_nodes_shutdown_record_reads_back_with_the_figures_of_its_log_line(tmp_path, monkeypatch):
    stats = LoopStats()
    stats.answered, stats.skipped, stats.decimated = 12, 3, 2
    for section in ("sample", "core", "publish core"):
        with stats.timed(section):
            sum(range(1000))
    monkeypatch.setenv(STATS_DIR_ENV, str(tmp_path))
    path = stats.write_record("state_estimator", dropped=1, rejected=0, down_samples=0)
    assert path == stats_record_path(tmp_path, "state_estimator") == tmp_path / "state_estimator.stats.json"
    assert len(path.read_text().splitlines()) == 1, "one JSON line"
    record = read_stats_record(tmp_path, "state_estimator")
    assert record == stats.record("state_estimator", dropped=1, rejected=0, down_samples=0)
    assert (record["node"], record["answered"], record["skipped"], record["decimated"]) == ("state_estimator", 12, 3, 2)
    assert record["dropped"] == 1
    line = stats.summary()
    assert line.startswith("answered 12 samples, skipped 3 stale, 2 decimated; "), "the log line stays"
    for name, section in record["sections"].items():
        assert section["calls"] == 1 and section["mean_us"] == section["total_ns"] / 1e3
        assert f"{name} {section['mean_us']:.0f} us x1" in line
    skipped, core_ms = node_figures(tmp_path, ["state_estimator", "sim_bridge"])
    assert skipped == {"state_estimator": 3, "sim_bridge": None}, "a node without a record: no figure"
    assert core_ms["state_estimator"] == record["sections"]["core"]["mean_us"] * 1e-3, "the section named core only"
    assert core_ms["sim_bridge"] is None


def test_no_record_unless_asked_and_the_runner_asks_for_one_next_to_the_logs(tmp_path, monkeypatch):
    import pytest

    from thor_wbc.ros.runner import StackRunner

    monkeypatch.delenv(STATS_DIR_ENV, raising=False)
    assert LoopStats().write_record("behavior") is None
    assert read_stats_record(tmp_path, "behavior") is None
    with pytest.raises(ValueError, match="skipped"):
        LoopStats().record("behavior", skipped=1)
    runner = StackRunner([], sorted(PARAMS_DIR.glob("*.yaml")), tmp_path / "logs", 1, say=lambda *_: None)
    assert runner.env[STATS_DIR_ENV] == str((tmp_path / "logs").absolute()), "the records go next to the logs"


def test_in_process_stage_timing_covers_every_node_through_the_loops_own_hook():
    stages = in_process_stages_us(seconds=0.1)
    assert set(stages) == {"sim_bridge", "state_estimator", "behavior", "wbc_controller"}
    assert all(math.isfinite(us) and us > 0.0 for us in stages.values()), stages
    assert stages["wbc_controller"] > stages["behavior"], "the QP tick is the controller's stage"
    loop = ClosedLoop("ideal")
    try:
        assert loop.stage_ns is None, "not timed unless asked"
        times = loop.time_stages()
        loop.run(0.01)
        assert set(times) == set(STAGES) and all(min(v) > 0 for v in times.values()), times
        assert {s: len(v) for s, v in times.items()} == {"sim": 5, "estimator": 5, "behavior": 4, "controller": 5}, \
            "every tick of 10 ms at 500 Hz; the first one starts the behaviour instead of stepping it"
        assert "step" not in vars(loop.estimator), "no instance is wrapped"
    finally:
        loop.close()


def test_cpus_option_is_checked_when_parsed(capsys):
    import argparse

    import pytest

    from benchmarks.loop import add_arguments

    parser = argparse.ArgumentParser(prog="bench.py loop")
    add_arguments(parser)
    args = parser.parse_args(["--cpus", "state_estimator=0", "--cpus", "behavior=0"])
    assert args.cpus == [{"state_estimator": {0}}, {"behavior": {0}}]
    for bad, why in (("planner=0", "not one of the nodes started"), ("state_estimator=99", "not all available"),
                     ("state_estimator", "NODE=CPUS")):
        with pytest.raises(SystemExit):
            parser.parse_args(["--cpus", bad])
        assert why in capsys.readouterr().err


def test_drive_mode_option_reaches_the_simulator():
    """``--drive-mode sea`` runs the simulator with SEA drives (its override), the default keeps the params'."""
    import argparse

    import pytest

    import benchmarks.loop as loop
    from benchmarks.loop.stack import stack_specs

    parser = argparse.ArgumentParser(prog="bench.py loop")
    loop.add_arguments(parser)
    assert parser.parse_args([]).drive_mode is None
    with pytest.raises(SystemExit):
        parser.parse_args(["--drive-mode", "magic"])
    seen = [{s.name: dict(s.overrides) for s in stack_specs("lockstep", drive_mode=drive_mode)[0]}
            for drive_mode in ("sea", None)]
    assert seen[0]["sim_bridge"]["drive_mode"] == "sea"
    assert "drive_mode" not in seen[1].get("sim_bridge", {})


def test_physics_rates_are_whole_numbers_of_physics_steps():
    from benchmarks.loop.rates import physics_rates, physics_step

    dt = physics_step()
    assert dt == 0.0005, "the model's 2 kHz physics (params/sim_bridge.yaml: 4 steps per 500 Hz period)"
    rates = physics_rates(dt, 500.0, 100.0)
    assert rates[:5] == [500.0, 400.0, 1 / 0.003, 1 / 0.0035, 250.0] and rates[-1] == 100.0
    assert all(a > b for a, b in zip(rates, rates[1:]))
    assert physics_rates(dt, 450.0, 300.0) == [400.0, 1 / 0.003], "only rates inside the bounds"
    assert physics_rates(dt, 3000.0, 1500.0) == [2000.0], "not above the physics rate"


def test_highest_sustained_bisects_below_a_failing_goal_rate():
    from benchmarks.loop.rates import highest_sustained

    rates = [500.0, 400.0, 333.0, 286.0, 250.0, 222.0, 200.0, 182.0, 167.0]
    for limit in (*rates, 0.0):                      # the machine keeps up at rates <= limit
        tried = []

        def sustained(hz, _limit=limit):
            tried.append(hz)
            return hz <= _limit

        best = highest_sustained(rates, sustained)
        assert best == (limit or None), (limit, tried)
        assert tried[0] == 500.0, "the goal rate first"
        assert len(tried) <= 5 and len(set(tried)) == len(tried), tried
        if limit == 500.0:
            assert tried == [500.0], "one run when the goal rate keeps up"
    assert highest_sustained([], lambda hz: True) is None


def test_keeps_up_needs_rate_answers_and_standing():
    from benchmarks.loop.verdict import keeps_up

    run = {"rate_hz": 495.0, "control_rate_hz": 500.0, "time_scale": 1.0, "answered_fraction": 0.97,
           "standing": True}
    assert keeps_up(run)
    for change in ({"rate_hz": 480.0}, {"answered_fraction": 0.95}, {"standing": False}):
        assert not keeps_up({**run, **change}), change
    assert keeps_up({**run, "rate_hz": 245.0, "time_scale": 0.5}), "the rate is scaled with the time scale"


def test_why_behind_names_the_saturated_cpu():
    from benchmarks.loop.verdict import why_behind

    cpus = {"sim_bridge": [0], "state_estimator": [0], "behavior": [0], "wbc_controller": [1]}
    run = {"rate_hz": 495.0, "control_rate_hz": 500.0, "time_scale": 1.0, "answered_fraction": 0.99,
           "samples_per_s": 500.0, "standing": True, "cpus": cpus, "core_ms": {"wbc_controller": 0.8}}
    assert why_behind(run) == "", "a run that kept up needs no reason"
    sim = why_behind({**run, "rate_hz": 415.0, "samples_per_s": 420.0})
    assert sim.startswith("the simulator fell behind the wall clock (420 of 500 sensor samples/s)")
    assert "(on CPU 0, shared with behavior, state_estimator)" in sim and "--cpus" in sim
    chain = why_behind({**run, "rate_hz": 450.0, "answered_fraction": 0.9})
    assert chain.startswith("the chain answered 90% of the samples")
    assert "(the controller on CPU 1, its core 0.80 ms per tick of a 2.00 ms period)" in chain
    assert "(the controller unpinned, its core" in why_behind({**run, "answered_fraction": 0.9, "cpus": {}})
    assert why_behind({**run, "standing": False}).startswith("the robot fell")


def test_sustained_search_excludes_fixed_rates():
    import argparse

    import pytest

    from benchmarks.loop import add_arguments

    parser = argparse.ArgumentParser(prog="bench.py loop")
    add_arguments(parser)
    assert parser.parse_args(["--sustained"]).sustained
    with pytest.raises(SystemExit):
        parser.parse_args(["--sustained", "--rates", "250"])


def test_window_counts_samples_by_stamp_even_when_the_probe_lost_some():
    from benchmarks.loop.stack import window_counts

    period = 2_000_000
    sensors = [k * period for k in range(100) if k % 7 != 3]     # the probe lost every 7th
    commands = [k * period for k in range(100) if k % 4 != 0]    # a quarter not answered
    samples, answered = window_counts(sensors, commands, 10 * period, 90 * period)
    assert samples == 80
    assert answered == sum(1 for k in range(11, 91) if k % 4 != 0) == 60
    assert window_counts(sensors, commands, 5, 5) == (0, 0) and window_counts([1], commands, 0, 9) == (0, 0)


def test_each_hop_runs_from_a_topic_its_node_takes_to_one_it_sends():
    """The controller's latency starts at the estimate, which it ticks beside the behaviour's step
    in both modes (in lockstep with the answer to the previous sample)."""
    from benchmarks.loop.stack import NODE_HOPS
    from thor_wbc.ros.interfaces import NODES as contracts

    for node, source, sink in NODE_HOPS:
        c = contracts[node]
        assert source in {t.name for t in c.subscribes} and sink in {t.name for t in c.publishes}
    assert dict((n, a) for n, a, _ in NODE_HOPS)["wbc_controller"] == "/state/robot"


def test_rates_are_snapped_to_whole_physics_steps_or_refused_with_the_nearest():
    import pytest

    from benchmarks.loop.rates import physics_rate

    assert physics_rate(333.333, 0.0005) == 1.0 / (6 * 0.0005)
    assert physics_rate(500, 0.0005) == 500.0
    with pytest.raises(ValueError, match=r"450 Hz is not a whole number of 0.5 ms physics steps; "
                                         r"rates near it: 666.667, 500, 400 Hz"):
        physics_rate(450, 0.0005)
    for bad in (0.0, -250.0, float("nan")):
        with pytest.raises(ValueError, match="must be a positive number"):
            physics_rate(bad, 0.0005)


def test_repeated_real_time_runs_are_judged_by_their_median():
    import argparse

    import pytest

    from benchmarks.loop import add_arguments
    from benchmarks.loop.verdict import median_run

    runs = [{"answered_fraction": a, "rate_hz": 500 * a} for a in (0.93, 0.78, 0.98)]
    chosen = median_run(runs)
    assert chosen["answered_fraction"] == 0.93 and chosen["rate_hz"] == pytest.approx(465)
    assert chosen["answered_runs"] == [0.93, 0.78, 0.98]
    assert median_run(runs[:2])["answered_fraction"] == 0.93, "of two, the better"
    parser = argparse.ArgumentParser(prog="bench.py loop")
    add_arguments(parser)
    assert parser.parse_args([]).repeat == 1 and parser.parse_args(["--repeat", "3"]).repeat == 3
    with pytest.raises(SystemExit):
        parser.parse_args(["--repeat", "0"])
