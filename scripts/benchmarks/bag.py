"""``bench.py bag``: lossless recording rate of the bag recorder for a 34-joint JointState stream.

A separate publisher process sends a fixed number of messages at each rate of a ladder; the
recorder (this process, the same :class:`~thor_wbc.ros.bag.BagRecorder` as
``scripts/record_bag.py``) writes them into an MCAP bag, which is then read back: the figure
is the highest rate whose bag holds every published message. Goal: ≥ 5 000 msg/s, zero loss.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks import BenchResult

DESCRIPTION = "bag recorder: lossless msg/s for a 34-joint JointState stream (goal >= 5000)"
TOPIC = "/bench/joint_states"
STREAM_PUBLISHER = Path(__file__).with_name("_stream_publisher.py")
"""The publisher process, run by path (``scripts/`` need not be on its ``sys.path``)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--rates", type=float, nargs="+", default=[1000, 2000, 5000, 7500, 10000])
    parser.add_argument("--seconds", type=float, default=3.0, help="stream length per rate")


def record_once(rate: float, seconds: float, bag_dir: Path) -> dict:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from thor_wbc.ros.bag import BagRecorder, read_bag

    count = int(rate * seconds)
    context = rclpy.Context()
    rclpy.init(context=context, args=[])
    node = rclpy.create_node("bench_bag_recorder", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    publisher = subprocess.Popen([sys.executable, str(STREAM_PUBLISHER), "--rate", str(rate),
                                  "--count", str(count), "--topic", TOPIC], stdout=subprocess.PIPE, text=True)
    recorder = BagRecorder(node, bag_dir, topics=[TOPIC])
    try:
        deadline = time.monotonic() + 20
        while not recorder.counts and time.monotonic() < deadline:
            recorder.discover()
            executor.spin_once(timeout_sec=0.05)
        t0 = None
        while publisher.poll() is None:
            executor.spin_once(timeout_sec=0.05)
            if t0 is None and recorder.counts.get(TOPIC) and recorder.counts[TOPIC].received:
                t0 = time.monotonic()
        idle_since, last = time.monotonic(), -1
        while time.monotonic() - idle_since < 0.5:  # drain until 0.5 s without a new message
            executor.spin_once(timeout_sec=0.05)
            now_count = recorder.counts[TOPIC].received if TOPIC in recorder.counts else 0
            if now_count != last:
                idle_since, last = time.monotonic(), now_count
        elapsed = max(1e-9, idle_since - (t0 or idle_since))
        counts = recorder.close()
    finally:
        if publisher.poll() is None:
            publisher.kill()
        out = publisher.communicate()[0]
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    in_bag = read_bag(bag_dir).counts().get(TOPIC, 0)
    c = counts.get(TOPIC)
    return {"rate": rate, "published": count, "received": c.received if c else 0, "in_bag": in_bag,
            "seq_lost": c.lost if c else None, "lost": count - in_bag,
            "recorder_msg_s": (c.received if c else 0) / elapsed,
            "publisher": out.strip()}


def run(args: argparse.Namespace) -> BenchResult:
    rows, results = [], []
    with tempfile.TemporaryDirectory(prefix="bench_bag_") as tmp:
        for i, rate in enumerate(args.rates):
            print(f"[bench bag] {rate:.0f} msg/s for {args.seconds:.0f} s ...", flush=True)
            r = record_once(rate, args.seconds, Path(tmp) / f"bag{i}")
            results.append(r)
            rows.append([f"{rate:.0f}", r["published"], r["in_bag"], r["lost"], r["seq_lost"],
                         f"{r['recorder_msg_s']:.0f}"])
    lossless = [r["rate"] for r in results if r["lost"] == 0 and r["seq_lost"] in (0, None)]
    best = max(lossless) if lossless else 0.0
    return BenchResult(
        title="Bag recorder: 34-joint sensor_msgs/JointState, MCAP via rosbags",
        columns=["rate msg/s", "published", "in bag", "lost", "lost (seq#)", "recorded msg/s"],
        rows=rows,
        figures={"lossless_rate_msg_s": best, "runs": results},
        goals={"lossless >= 5000 msg/s": (best >= 5000, f"highest lossless rate {best:.0f} msg/s")},
    )
