"""Run a script of ``scripts/`` in the stack's environment however it was started.

``scripts/env.sh`` puts the venv, the interfaces built into ``ros2_ws/install`` (``thor_msgs``)
and the local ROS 2 defaults into a shell. A script started without it (``scripts/bench.py sim``
from a fresh shell, or the venv's python without the ROS setup) re-executes itself once under
that environment instead of failing on a missing module. It runs under whatever ``python3`` the
shebang found, before anything else is imported, and so uses ``os`` and ``sys`` alone (``pathlib``
would import ``operator``, which ``scripts/operator.py`` shadows for a script in ``scripts/``).
"""
from __future__ import annotations

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
MARK = "THOR_STACK_ENV"
"""Set by ``scripts/env.sh`` to the repository it belongs to."""


def ensure_stack_env(module_name: str) -> None:
    """Called first by each script with its ``__name__``: when run as a program outside the
    stack's environment, re-execute it inside (a module imported by another, e.g. a test, is
    left alone). Exits with a message when ``scripts/setup.sh`` has not been run."""
    if module_name != "__main__" or os.environ.get(MARK) == ROOT:
        return
    venv = os.environ.get("THOR_VENV", os.path.join(ROOT, ".venv"))
    if not (os.path.exists(os.path.join(venv, "bin", "python"))
            and os.path.exists(os.path.join(ROOT, "ros2_ws", "install", "setup.bash"))):
        sys.exit(f"{sys.argv[0]}: the stack is not installed in {ROOT}: run scripts/setup.sh first")
    script = os.path.realpath(sys.argv[0])
    os.execvp("bash", ["bash", "-c", f'. "{ROOT}/scripts/env.sh" && exec python "$@"', "bash",
                       script, *sys.argv[1:]])
