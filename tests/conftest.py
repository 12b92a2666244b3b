"""Shared pytest setup.

Every test run stays on this machine's loopback (localhost-only discovery) and each
topic-level test gets its own ROS_DOMAIN_ID, so tests never see each other's traffic nor
anybody else's. Fixtures:

* ``domain_id``: a fresh domain id for the test, exported into ``os.environ``.
* ``stack``: starts ``scripts/run_stack.py`` (each node its own process) and always tears
  it down, also when the test fails; see :class:`harness.StackProcess`.
* ``probe``: an rclpy node in the test process on the test's domain for pub/sub.
"""
from __future__ import annotations

import itertools
import os
import sys
from pathlib import Path

import pytest

from thor_wbc.ros.env import apply_local_ros_defaults  # noqa: E402

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
apply_local_ros_defaults(domain_id=1)  # and the stack's Fast DDS profile, for every subprocess too
sys.path.insert(0, str(Path(__file__).parent))
# the benchmarks (scripts/benchmarks, not part of the installed package); appended, so that
# scripts/operator.py and the like never shadow a module of the same name
sys.path.append(str(Path(__file__).resolve().parents[1] / "scripts"))

from harness import Probe, StackProcess  # noqa: E402

_DOMAIN_IDS = itertools.cycle(range(1 + os.getpid() % 50, 101))


@pytest.fixture
def domain_id() -> int:
    value = next(_DOMAIN_IDS)
    os.environ["ROS_DOMAIN_ID"] = str(value)
    return value


@pytest.fixture
def stack(domain_id: int, tmp_path: Path):
    started: list[StackProcess] = []

    def start(*args: str, **kwargs) -> StackProcess:
        proc = StackProcess(domain_id, tmp_path / f"run{len(started)}", list(args), **kwargs)
        started.append(proc)
        proc.start()
        return proc

    yield start
    for proc in started:
        proc.stop()


@pytest.fixture
def probe(domain_id: int):
    p = Probe(domain_id)
    yield p
    p.close()
