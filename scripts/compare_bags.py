#!/usr/bin/env python3
"""Compare two bags: per topic and field, max and RMS difference and the first stamp they differ.

    scripts/compare_bags.py out/run1/bag out/run2/bag                  # exit 0 when identical
    scripts/compare_bags.py A B --tolerance 1e-9 --png diff.png --topics /state/robot /joint_command
    scripts/compare_bags.py A B --json                                 # figures as JSON on the last line

Messages are matched by stamp; identical republications of a stamp count once; wall-clock fields
(solve times, drive diagnostics counters) and /rosout are not compared. Exit codes: 0 identical
(within the tolerance), 1 different, 2 bad input.
"""
from __future__ import annotations

from stack_env import ensure_stack_env

ensure_stack_env(__name__)   # run directly: re-executed in the stack's environment (scripts/env.sh)

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", type=Path, help="first bag (directory)")
    parser.add_argument("b", type=Path, help="second bag")
    parser.add_argument("--tolerance", type=float, default=0.0, help="largest |A-B| counted as equal")
    parser.add_argument("--topics", nargs="+", default=None, help="only these topics")
    parser.add_argument("--png", type=Path, default=None, help="plot of the largest differences")
    parser.add_argument("--json", action="store_true", help="one JSON object of the figures on the last line")
    args = parser.parse_args(argv)
    for bag in (args.a, args.b):
        if not (bag / "metadata.yaml").is_file():
            print(f"[compare] error: {bag} is not a bag directory (no metadata.yaml)", file=sys.stderr)
            return 2
    if not args.tolerance >= 0:
        print(f"[compare] error: --tolerance must be >= 0, got {args.tolerance}", file=sys.stderr)
        return 2
    from thor_wbc.ros.bag_compare import compare_bags, report_lines, summary

    print(f"[compare] A = {args.a}\n[compare] B = {args.b}", flush=True)
    diff = compare_bags(args.a, args.b, args.tolerance, args.topics)
    print("\n".join(report_lines(diff)))
    if args.png is not None:
        from thor_wbc.viz.diff_plot import plot_diff
        png = plot_diff(diff, args.png)
        print(f"[compare] plot: {png}" if png else "[compare] no plot: no scalar field differs")
    if args.json:
        print(json.dumps(summary(diff)))
    return 0 if diff.identical else 1


if __name__ == "__main__":
    sys.exit(main())
