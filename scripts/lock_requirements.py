#!/usr/bin/env python3
"""Regenerate requirements.lock from requirements.in with pip's resolver (no install).

``pip freeze`` is not usable for this: the ROS wheels register sub-distributions
(``rclpy``, ``std_msgs``, ...) that do not exist on the package index.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEADER = """# Exact versions of every Python package of the stack, resolved from requirements.in.
# Regenerate: .venv/bin/pip install --dry-run --ignore-installed --report r.json -r requirements.in
# and list r.json's install[].metadata name==version (scripts/lock_requirements.py).
"""


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "report.json"
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--dry-run", "--ignore-installed",
                        "--report", str(report), "-r", str(ROOT / "requirements.in")], check=True)
        items = sorted((i["metadata"]["name"], i["metadata"]["version"]) for i in json.loads(report.read_text())["install"])
    (ROOT / "requirements.lock").write_text(HEADER + "".join(f"{n}=={v}\n" for n, v in items))
    print(f"wrote {len(items)} pins to requirements.lock")
    return 0


if __name__ == "__main__":
    sys.exit(main())
