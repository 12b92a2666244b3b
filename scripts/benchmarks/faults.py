"""Fault campaign: drive, CAN and sensor faults injected into the standing robot, expected and actual outcome.

Each case is a fresh in-process closed loop with SEA drives over the emulated CAN bus
(:class:`sim_bridge.closed_loop.ClosedLoop`): stand ``--settle`` s (in double or single support),
inject the fault (:class:`thor_wbc.canbus.drive_endpoint.FaultInjection`, or a sensor stream
turned NaN or frozen at its last value on the way to the estimator) for ``--fault-time``
s, clear it, watch ``--observe`` s. Reported per case: survived or fell, the time from the
injection to the drives' safe mode (``mode_state``, what ``/drives/state`` publishes) and what
the operator is told (its message). The expected outcome of each case is written in
:data:`CASES` before it runs: ``stands`` (no fall, no safe mode), ``safe`` (safe damping at
most :data:`SAFE_WITHIN` after the injection, reported; the robot may then fall: a standing
robot stays up about 0.4 s in damping), ``stands_or_safe`` (either, but never a fall before
a reported safe stop) or ``degraded`` (the lost drive alone limp, reported within the bound,
no fall). ``as_expected`` compares the two.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass

from benchmarks import BenchResult
from sim_bridge.closed_loop import ClosedLoop

DESCRIPTION = ("fault campaign: CAN loss and delay, silent drives, a bus off, NaN and frozen sensor streams; "
               "expected vs actual outcome")

WALK_GOAL = (1.0, 0.0)
"""``walking``: the stance-centre goal walked to [m] (default gait, params/behavior.yaml)."""
WALK_LEAD = 2.0
"""``walking``: sim seconds walked before the fault [s]: the first step's single support (1.31-3.5 s)."""

SAFE_WITHIN = 0.03
"""Expected bound on the time to safe mode after a drive falls silent [s]: the host's
``can_feedback_timeout`` (0.02 s) plus one control period of detection and slack."""


@dataclass(frozen=True)
class Case:
    name: str
    expected: str                       # "stands", "safe", "stands_or_safe" or "degraded"
    loss_rate: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    silent: str = ""                    # "" | "leg" | "arm" | "bus<k>"
    sensor: str = ""                    # "" | "imu" | "ft_left" | "encoders"
    sensor_fault: str = ""              # "nan" | "frozen" (the stream holds its last value)
    safe_within: float = 0.0            # "safe": the bound on the time to safe mode [s] (0: SAFE_WITHIN)

    @property
    def safe_bound(self) -> float:
        return self.safe_within or SAFE_WITHIN


CASES = (
    Case("CAN frame loss 0.1 %", "stands", loss_rate=0.001),
    Case("CAN frame loss 1 %", "stands", loss_rate=0.01),
    Case("CAN frame loss 5 %", "stands", loss_rate=0.05),
    # a round trip fails with p = 1 - 0.8^2 = 0.36: ten in a row (the 20 ms feedback timeout) has
    # p = 3.6e-5 per drive and period, about once every 4 s over 15 drives at 500 Hz; a longer
    # timeout would let a truly silent drive go unnoticed longer (the silent cases below)
    Case("CAN frame loss 20 %", "stands_or_safe", loss_rate=0.20),
    Case("CAN delay 0.5 ms", "stands", delay_s=0.0005),
    Case("CAN delay 1 ms", "stands", delay_s=0.001),
    Case("CAN delay 2 ms", "stands", delay_s=0.002),
    Case("CAN delay jitter 0-2 ms", "stands", jitter_s=0.002),
    # a silent leg drive latches all drives into damping; an arm drive (limp_on_loss) goes limp
    # alone and the rest runs on (sim_bridge.sea_path.CanSeaDrives)
    Case("a leg drive silent (left knee)", "safe", silent="leg"),
    Case("an arm drive silent (left elbow)", "degraded", silent="arm"),
    Case("bus 0 off (every drive on it silent)", "safe", silent="bus0"),
    Case("bus 2 off (the left arm's drives silent)", "degraded", silent="bus2"),
    # a NaN sample is refused by the estimator: the supervisor stops the robot safely
    Case("IMU NaN", "safe", sensor="imu", sensor_fault="nan"),
    Case("left sole F/T NaN", "safe", sensor="ft_left", sensor_fault="nan"),
    Case("joint encoders NaN", "safe", sensor="encoders", sensor_fault="nan"),
    # frozen: imu_frozen_samples / encoders_frozen_samples (10 = 20 ms) before the estimate is
    # invalid (thor_wbc.estimation.frozen), then as NaN
    Case("IMU frozen", "safe", sensor="imu", sensor_fault="frozen", safe_within=0.06),
    Case("joint encoders frozen", "safe", sensor="encoders", sensor_fault="frozen", safe_within=0.06),
    # standing does not balance on the F/T (contact detection only), and it is not checked for frozen
    Case("left sole F/T frozen", "stands", sensor="ft_left", sensor_fault="frozen"),
)

SENSOR_FIELDS = {"imu": ("imu_quat", "imu_gyro"), "ft_left": ("ft_left",),
                 "encoders": ("joint_position", "joint_velocity")}


class SensorFault:
    """Turns one sensor stream NaN or frozen (its value when the fault began) on the way from the
    simulator to the estimator, while :attr:`active`."""

    def __init__(self, loop: ClosedLoop, case: Case) -> None:
        self.fields, self.kind, self.active = SENSOR_FIELDS[case.sensor], case.sensor_fault, False
        self._held: dict[str, object] = {}
        self._read = loop._sensor_input
        loop._sensor_input = self

    def __call__(self):
        si = self._read()
        if self.active:
            for name in self.fields:
                arr = getattr(si, name)
                if self.kind == "nan":
                    arr[:] = math.nan
                else:
                    arr[:] = self._held.setdefault(name, arr.copy())
        return si


def add_arguments(parser) -> None:
    parser.add_argument("--support", choices=("double", "single", "walking", "both", "all"), default="all",
                        help="standing in double or single support, walking, both standing ones, or all three")
    parser.add_argument("--cases", default="", help="comma-separated case numbers (1-based; default all)")
    parser.add_argument("--process", choices=("yes", "no", "only"), default="yes",
                        help="also (yes), not (no) or only (only) the process faults on the whole stack: a node "
                             "killed and restarted, the simulator stalled (benchmarks.faults_process)")
    parser.add_argument("--settle", type=float, default=1.0, help="standing before the fault [s]")
    parser.add_argument("--fault-time", type=float, default=2.0, help="how long the fault lasts [s]")
    parser.add_argument("--observe", type=float, default=1.0, help="watched after the fault is cleared [s]")


def _silent_nodes(loop: ClosedLoop, which: str) -> set[int]:
    layout = loop.sim.drives.layout
    if which.startswith("bus"):
        return {d.node for d in layout.on_bus(int(which[3:]))}
    joint = {"leg": "l_knee_pitch", "arm": "l_elbow_pitch"}[which]
    j = layout.joint_names.index(joint)
    return {d.node for d in layout.drives if j in d.joints}


def trial(args, case: Case, support: str) -> dict:
    loop = ClosedLoop("sea")
    try:
        if support == "single":
            if not loop.reach_single_support("left", settle=args.settle):
                raise RuntimeError(f"could not reach single support: {loop.behavior.status}")
            loop.run(0.3)
        elif support == "walking":
            loop.run(args.settle)
            loop.walk_to(WALK_GOAL[0], WALK_GOAL[1], 0.0)
            loop.run(WALK_LEAD)                  # the fault comes mid-walk
            if loop.stats.fell or loop.behavior.status.state == "safe":
                raise RuntimeError(f"the walk failed before the fault: {loop.behavior.status}")
        else:
            loop.run(args.settle)
        faults = loop.sim.drives.faults
        t0 = loop.sim.time
        faults.loss_rate, faults.delay_s, faults.jitter_s = case.loss_rate, case.delay_s, case.jitter_s
        if case.silent:
            faults.silent_nodes = _silent_nodes(loop, case.silent)
        sensor = SensorFault(loop, case) if case.sensor else None
        if sensor:
            sensor.active = True
        safe_at: list[float] = []
        told: list[str] = []

        def watch(lp: ClosedLoop) -> None:
            level, message = lp.sim.drives.mode_state()
            if level and not safe_at:
                safe_at.append(lp.sim.time)
                told.append(message)

        loop.run(args.fault_time, stop_on_fall=False, on_tick=watch)
        faults.loss_rate, faults.delay_s, faults.jitter_s, faults.silent_nodes = 0.0, 0.0, 0.0, set()
        if sensor:
            sensor.active = False
        st = loop.run(args.observe, stop_on_fall=False, on_tick=watch)
        to_safe = safe_at[0] - t0 if safe_at else math.nan
        stood = not st.fell and not safe_at
        safe = bool(safe_at) and (not st.fell or st.fall_time >= safe_at[0])   # never a fall before it
        degraded = bool(told) and told[0].startswith("degraded") and not st.fell and to_safe <= case.safe_bound
        ok = {"stands": stood, "safe": safe and to_safe <= case.safe_bound, "stands_or_safe": stood or safe,
              "degraded": degraded}[case.expected]
        return {"case": case.name, "support": support, "expected": _expected_text(case),
                "actual": actual_text(st.fell, to_safe, told[0] if told else ""),
                "fell": st.fell, "fall_after": st.fall_time - t0 if st.fell else math.nan,
                "safe_after": to_safe, "told": _told(told, loop),
                "as_expected": ok, "min_pelvis_height": st.min_pelvis_height}
    finally:
        loop.close()


def actual_text(fell: bool, to_safe: float, drives_said: str) -> str:
    """The outcome in words, as the table's "expected" column reads."""
    mode = ("no safe mode" if math.isnan(to_safe) else
            f"{'degraded' if drives_said.startswith('degraded') else 'safe damping'} after {to_safe * 1e3:.0f} ms")
    return f"{'fell' if fell else 'stood'}, {mode}"


def _told(drives: list[str], loop: ClosedLoop) -> str:
    """What the operator sees: the drives' first safe-mode message, and the behaviour's status
    when it went safe (its reason)."""
    st = loop.behavior.status
    text = drives[0] if drives else "nothing: drives ok"
    return f"{text}; behaviour {st.state}: {st.message}" if st.state == "safe" else text


def _expected_text(case: Case) -> str:
    return {"stands": "keeps standing, no safe mode",
            "safe": f"safe damping within {case.safe_bound * 1000:.0f} ms, reported",
            "stands_or_safe": "keeps standing, or safe damping reported before any fall",
            "degraded": f"keeps standing, the lost drive limp, reported within {case.safe_bound * 1000:.0f} ms"
            }[case.expected]


def run(args) -> BenchResult:
    picked = [int(x) for x in args.cases.split(",") if x.strip()] if args.cases else list(range(1, len(CASES) + 1))
    bad = [k for k in picked if not 1 <= k <= len(CASES)]
    if bad:
        raise SystemExit(f"--cases: no case {bad}; there are {len(CASES)}")
    supports = {"both": ("double", "single"), "all": ("double", "single", "walking")}.get(args.support,
                                                                                        (args.support,))
    results = []
    trials = [] if args.process == "only" else [(s, lambda c=CASES[k - 1], s=s: trial(args, c, s))
                                                for s in supports for k in picked]
    if args.process != "no":
        from benchmarks.faults_process import PROCESS_CASES
        from benchmarks.faults_process import trial as process_trial

        trials += [("stack", lambda c=c, i=i: process_trial(c, i)) for i, c in enumerate(PROCESS_CASES)]
    for support, run_trial in trials:
        r = run_trial()
        results.append(r)
        safe = "never" if math.isnan(r["safe_after"]) else f"after {r['safe_after'] * 1000:.0f} ms"
        print(f"[faults] {support:7s} {r['case']:45s} {'as expected' if r['as_expected'] else 'NOT AS EXPECTED'}: "
              f"{'fell' if r['fell'] else 'stood'}, safe mode {safe}", file=sys.stderr, flush=True)
    rows = [[r["support"], r["case"], r["expected"], "fell" if r["fell"] else "stood",
             r["safe_after"] * 1000 if not math.isnan(r["safe_after"]) else math.nan, r["told"][:110],
             "yes" if r["as_expected"] else "NO"] for r in results]
    n_ok = sum(r["as_expected"] for r in results)
    return BenchResult(
        title=f"Fault campaign: SEA drives over CAN, fault for {args.fault_time:g} s, "
              f"then {args.observe:g} s watched",
        columns=["support", "fault", "expected", "actual", "safe after [ms]", "operator told", "as expected"],
        rows=rows,
        figures={"cases": results, "as_expected": n_ok, "total": len(results)},
        goals={"every case as expected": (n_ok == len(results), f"{n_ok} of {len(results)}")})
