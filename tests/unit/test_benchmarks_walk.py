"""bench.py walk: the summary of fabricated run records (no simulation): the published JSON keys,
the fastest successful speed per drive model, the paper gait and the option checks."""
from __future__ import annotations

import argparse
import json

import pytest

from benchmarks import BENCHMARKS
from benchmarks.walk import PAPER_KEYS, RUN_KEYS, add_arguments, blank_run, fastest_speed, gait_params, run, summarize


def _run(drive, duration, stride, success, speed, **extra):
    rec = blank_run(drive, duration, stride)
    rec.update(success=success, steps=10, speed_mps=speed, foothold_error_max_m=0.01, dcm_rms_m=0.008,
               peak_joint_speed_radps=2.0, peak_joint_speed_ratio=0.5, qp_fallback_ticks=3,
               qp_fallback_share=3 / 20000, toe_offs=4, wall_s=80.0, peak_joint="l_knee_pitch",
               reason="" if success else "fell 3.2 s after the goal", fell=not success, **extra)
    return rec


RUNS = [_run("sea", 3.5, 0.175, True, 0.05), _run("ideal", 3.5, 0.175, True, 0.06),
        _run("sea", 1.2, 0.25, True, 0.2), _run("ideal", 1.2, 0.25, True, 0.21),
        _run("sea", 0.8, 0.35, False, 0.4), _run("ideal", 0.6, 0.35, True, 0.55)]


def test_registered():
    assert "walk" in BENCHMARKS


def test_fastest_successful_speed_per_drive_ignores_failures():
    best = fastest_speed(RUNS)
    assert best["sea"]["speed_mps"] == 0.2, "the faster sea run fell"
    assert best["ideal"]["speed_mps"] == 0.55
    assert fastest_speed([_run("sea", 0.6, 0.35, False, 0.5)]) == {"sea": None, "ideal": None}


def test_json_carries_the_published_keys():
    result = summarize(RUNS, 10)
    line = result.json_line()
    assert "\n" not in line
    payload = json.loads(line)
    assert set(PAPER_KEYS) <= set(payload["paper_gait"])
    assert payload["paper_gait"]["success"] is True
    assert payload["paper_gait"]["qp_fallback_ticks"] == 3
    assert payload["fastest_speed_mps"] == {"sea": 0.2, "ideal": 0.55}
    assert len(payload["runs"]) == len(RUNS)
    for r in payload["runs"]:
        assert set(RUN_KEYS) <= set(r)
    assert payload["goals"]["paper gait (3.5 s, 0.175 m, SEA) walks to its goal"] is True
    table = result.table()
    assert table.count("\n") >= len(RUNS) + 3 and "fell 3.2 s" in table


def test_a_raised_run_and_a_sweep_without_the_paper_gait_still_summarize():
    failed = blank_run("sea", 0.6, 0.35)
    failed.update(reason="FootstepPlanError: step too long", wall_s=0.2)
    payload = json.loads(summarize([failed], 10).json_line())
    assert payload["paper_gait"] == {"success": False, "foothold_error_max_m": None, "dcm_rms_m": None,
                                     "qp_fallback_ticks": None, "qp_fallback_share": None}
    assert payload["fastest_speed_mps"] == {"sea": None, "ideal": None}
    assert payload["runs"][0]["success"] is False and "step too long" in payload["runs"][0]["reason"]
    assert "step too long" in summarize([failed], 10).table()


def test_gait_params_set_duration_stride_and_final_transfer():
    pp = gait_params(1.2, 0.25)
    fs = pp["footsteps"]
    assert (fs["step_duration"], fs["max_step_length"]) == (1.2, 0.25)
    assert fs["final_double_support_duration"] == pytest.approx(0.375 * 1.2)
    assert gait_params(3.5, 0.175)["footsteps"]["step_duration"] == 3.5, "the loaded params are not shared"


@pytest.mark.parametrize("argv", [["--drives", "sea,hydraulic"], ["--durations", "1.2,-1"], ["--strides", "x"],
                                  ["--steps", "1"]])
def test_bad_options_are_refused_before_simulating(argv):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    with pytest.raises(SystemExit):
        run(parser.parse_args(argv))


def test_json_line_is_strict_json_with_nan_and_infinity_as_null():
    import math

    from benchmarks import BenchResult

    result = BenchResult(title="t", columns=["a"], rows=[[1.0]],
                         figures={"x": math.nan, "cases": [{"safe_after": math.inf, "ok": 1.5}]}, goals={})
    payload = json.loads(result.json_line(), parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    assert payload["x"] is None and payload["cases"] == [{"safe_after": None, "ok": 1.5}]
