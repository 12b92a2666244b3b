#!/usr/bin/env python3
"""Replay a rosbag2 bag onto the ROS graph, or through one node and compare what it answers.

    scripts/replay_bag.py out/bags/run1                     # all topics, real time
    scripts/replay_bag.py out/bags/run1 --rate 0.5 --topics /joint_states /imu /clock
    scripts/replay_bag.py out/demo/bag --through state_estimator -o out/replay      # same outputs?
    scripts/replay_bag.py out/demo/bag --through state_estimator --param kalman.joint.q_acc:=10 -o out/r2
    scripts/replay_bag.py out/demo/bag --through wbc_controller --swap "python3 my_controller.py" -o out/r3

Recorded /clock is replayed like any topic, so nodes on sim time follow the bag's time.
``--through NODE`` starts NODE alone (or the ``--swap`` command in its place), feeds it the bag's
inputs for it sample by sample in lockstep (each sample once the previous one is answered, so the
result does not depend on the load), records its outputs into OUT/bag and compares them with the
recorded ones: per topic and field, max and RMS difference and the first divergent stamp
(OUT/report.txt, OUT/diff.png). Exit code 0 when they are identical (within --tolerance), 1 if not.
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import sys
from pathlib import Path

from thor_wbc.ros.env import apply_local_ros_defaults


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("--rate", type=float, default=1.0, help="time scale (2 = twice as fast)")
    parser.add_argument("--topics", nargs="+", default=None, help="only these topics")
    parser.add_argument("--wait-subscribers", type=float, default=0.0, metavar="SECONDS",
                        help="before playing, wait up to this long for a subscriber on every topic")
    parser.add_argument("--through", choices=("state_estimator", "wbc_controller"), default=None,
                        help="replay through this node alone and compare its outputs with the recorded ones")
    parser.add_argument("--swap", default=None, metavar="COMMAND", help="with --through: run COMMAND as the node")
    parser.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                        help="with --through: a parameter override for the node (repeatable)")
    parser.add_argument("-o", "--output", type=Path, default=None, help="with --through: output folder (new)")
    parser.add_argument("--tolerance", type=float, default=0.0, help="with --through: largest |A-B| counted as equal")
    args = parser.parse_args(argv)
    if args.through is not None:
        return _through(args)
    if not args.bag.exists():
        print(f"[replay] error: no bag at {args.bag}", file=sys.stderr)
        return 2
    if not args.rate > 0:
        print(f"[replay] error: --rate must be > 0 (got {args.rate})", file=sys.stderr)
        return 2
    apply_local_ros_defaults()
    import rclpy

    from thor_wbc.ros.bag import BagReplayer, read_bag

    contents = read_bag(args.bag, args.topics)
    missing = sorted(set(args.topics or ()) - set(contents.types))
    if missing:
        print(f"[replay] error: topics not in the bag: {missing}; it has {sorted(contents.types)}", file=sys.stderr)
        return 2
    rclpy.init(args=[])
    node = rclpy.create_node("bag_replayer")
    replayer = BagReplayer(node, contents, rate=args.rate)
    if args.wait_subscribers > 0:
        left = replayer.wait_for_subscribers(args.wait_subscribers)
        if left:
            print(f"[replay] warning: no subscriber on {left}", flush=True)
    print(f"[replay] {len(contents.messages)} messages on {len(contents.types)} topics at rate {args.rate}",
          flush=True)
    published = replayer.play(progress=lambda i, n: print(f"[replay] {i}/{n}", flush=True))
    print("[replay] done: " + ", ".join(f"{t} {n}" for t, n in sorted(published.items())), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _through(args) -> int:
    import shlex

    from thor_wbc.ros.replay_through import ReplayError

    out = args.output
    if out is None or out.exists():
        print(f"[replay] error: --through needs -o OUT, a folder that does not exist yet (got {out})", file=sys.stderr)
        return 2
    if not (args.bag / "metadata.yaml").is_file():
        print(f"[replay] error: no bag at {args.bag}", file=sys.stderr)
        return 2
    overrides = {}
    for item in args.param:
        name, sep, value = item.partition(":=")
        if not sep or not name:
            print(f"[replay] error: --param takes NAME:=VALUE, got {item!r}", file=sys.stderr)
            return 2
        overrides[name] = value
    domain = int(apply_local_ros_defaults()["ROS_DOMAIN_ID"])
    try:
        identical = replay_through(args.bag, args.through, out, shlex.split(args.swap) if args.swap else None,
                                   overrides, args.tolerance, domain)
    except ReplayError as exc:
        print(f"[replay] error: {exc}", file=sys.stderr)
        return 3
    return 0 if identical else 1


def replay_through(bag: Path, node_name: str, out: Path, swap, overrides: dict,
                   tolerance: float, domain_id: int, say=print) -> bool:
    """Replay ``bag`` through ``node_name`` (or ``swap``) into ``out``; print and write the comparison;
    True when its outputs equal the recorded ones within ``tolerance``."""
    import time

    import rclpy

    from thor_wbc.params import PARAMS_DIR
    from thor_wbc.ros.bag import read_bag
    from thor_wbc.ros.bag_compare import compare_bags, report_lines
    from thor_wbc.ros.replay_through import THROUGH, ThroughReplayer, check_overrides, write_bag
    from thor_wbc.ros.runner import ProcessSpec, StackRunner, default_command
    from thor_wbc.viz.diff_plot import plot_diff

    through = THROUGH[node_name]
    if swap is None:
        check_overrides(node_name, overrides)
    contents = read_bag(bag, (*through.sample, *through.side, *through.outputs))
    out.mkdir(parents=True)
    spec = ProcessSpec(node_name, swap or default_command(node_name), swapped=swap is not None, overrides=overrides)
    runner = StackRunner([spec], sorted(PARAMS_DIR.glob("*.yaml")), out / "logs", domain_id, say=say)
    rclpy.init(args=[])
    node = rclpy.create_node("bag_replay_through")
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin() -> None:
        executor.spin_once(timeout_sec=0.005)
        runner.check()

    writer, write = write_bag(out / "bag")
    try:
        replayer = ThroughReplayer(node, spin, contents, through, write)
        say(f"[replay] {len(replayer.stamps)} samples of {list(through.sample)} and {len(replayer.side)} side "
            f"messages through {node_name}{' (swapped: ' + ' '.join(swap) + ')' if swap else ''}")
        runner.start()
        replayer.wait_connected()
        t0 = time.monotonic()
        answered = replayer.play(lambda i, n: say(f"[replay]   {i}/{n} samples"))
        say(f"[replay] {answered} samples answered in {time.monotonic() - t0:.1f} s; outputs "
            + ", ".join(f"{t} {n}" for t, n in replayer.out_counts.items()))
    finally:
        writer.close()
        runner.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    diff = compare_bags(bag, out / "bag", tolerance, list(through.outputs))
    lines = [f"[replay] A = {bag} (recorded), B = {out / 'bag'} (replayed through {node_name})", *report_lines(diff)]
    png = plot_diff(diff, out / "diff.png", labels=("recorded", "replayed"))
    lines.append(f"[replay] plot: {png}" if png else "[replay] no plot: no scalar field differs")
    (out / "report.txt").write_text("\n".join(lines) + "\n")
    say("\n".join(lines))
    return diff.identical


if __name__ == "__main__":
    sys.exit(main())
