"""Every script of scripts/ runs as a program from a plain shell, without ``. scripts/env.sh``:
it re-executes itself in the stack's environment (scripts/stack_env.py)."""
from __future__ import annotations

import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# the program and arguments that load what the script needs (thor_msgs, rclpy, the benchmarks)
COMMANDS = [["bench.py", "sim", "--help"], ["bench.py", "--list"], ["demo.py", "--help"],
            ["gen_interface_doc.py", "--check"], ["gen_message_doc.py", "--check"], ["gen_parameter_doc.py", "--check"], ["operator.py", "--help"],
            ["plot_dcm_plan.py", "--help"], ["record_bag.py", "--help"], ["replay_bag.py", "--help"],
            ["reset_robot.py", "--help"], ["run_stack.py", "--help"], ["check_layers.py"],
            ["compare_bags.py", "--help"], ["swap_node.py", "--help"]]


def _plain_env() -> dict[str, str]:
    """A login shell's environment: no venv, no ROS setup, the system's python3 first."""
    keep = {"HOME", "LANG", "TERM", "USER", "TMPDIR"}
    env = {k: v for k, v in os.environ.items() if k in keep}
    env["PATH"] = "/usr/local/bin:/usr/bin:/bin"
    return env


def test_every_script_runs_directly_without_the_environment_sourced():
    modules = {"stack_env.py", "lock_requirements.py", "demo_scenarios.py", "demo_operator.py",
               "generated_doc.py"}   # imported by scripts, not run
    scripts = {p.name for p in (ROOT / "scripts").glob("*.py")} - modules
    assert scripts == {c[0] for c in COMMANDS}, "a script without a command here: add one"

    def run(cmd):
        return cmd, subprocess.run([str(ROOT / "scripts" / cmd[0]), *cmd[1:]], env=_plain_env(), cwd="/",
                                   capture_output=True, text=True, timeout=120)

    with ThreadPoolExecutor(4) as pool:
        for cmd, r in pool.map(run, COMMANDS):
            assert r.returncode == 0, f"{' '.join(cmd)}: exit {r.returncode}\n{r.stdout[-800:]}\n{r.stderr[-1500:]}"


def test_a_clone_that_is_not_set_up_says_how_to_set_it_up(tmp_path):
    clone = tmp_path / "repo"
    (clone / "scripts").mkdir(parents=True)
    (clone / "scripts" / "stack_env.py").write_text((ROOT / "scripts" / "stack_env.py").read_text())
    (clone / "scripts" / "tool.py").write_text(
        "from stack_env import ensure_stack_env\nensure_stack_env(__name__)\nprint('ran')\n")
    r = subprocess.run(["python3", str(clone / "scripts" / "tool.py")], env=_plain_env(), capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 1 and "run scripts/setup.sh first" in r.stderr and "ran" not in r.stdout, r
