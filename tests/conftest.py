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
# rosidl's field checks (off by default: an int assigned to a float64 field then goes out as its
# bit pattern, 1 → 5e-324): every test, and every node and script a test starts, runs with them
os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")
apply_local_ros_defaults(domain_id=1)  # and the stack's Fast DDS profile, for every subprocess too
sys.path.insert(0, str(Path(__file__).parent))
# the benchmarks (scripts/benchmarks, not part of the installed package); appended, so that
# scripts/operator.py and the like never shadow a module of the same name
sys.path.append(str(Path(__file__).resolve().parents[1] / "scripts"))

from harness import Probe, StackProcess  # noqa: E402


def _worker_domain_ids() -> list[int]:
    """This pytest process's ROS domain ids: under pytest-xdist (``scripts/test.sh`` runs a
    worker per core) worker k of n takes the ids 1..100 that are k modulo n, so two workers'
    stacks never share a domain; the start is offset by the pid, so that two test runs on one
    machine rarely meet either."""
    k = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0")[2:] or 0)
    n = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    ids = [d for d in range(1, 101) if d % n == k % n]
    start = os.getpid() % len(ids)
    return ids[start:] + ids[:start]


_WORKER_IDS = _worker_domain_ids()
_DOMAIN_IDS = itertools.cycle(_WORKER_IDS)
if "PYTEST_XDIST_WORKER" in os.environ:   # tests without the fixture (in-process nodes) too
    os.environ["ROS_DOMAIN_ID"] = str(_WORKER_IDS[-1])


def pytest_collection_modifyitems(config, items):
    """On pytest-xdist workers the tests marked ``slow`` run first, longest first (the marker's
    ``minutes``, as measured on a 2-core machine; default 1), so that the last test to start on
    a worker is a short one and the workers finish together (xdist's work stealing takes the
    tail of a busy worker's queue)."""
    if "PYTEST_XDIST_WORKER" in os.environ:
        def minutes(item) -> float:
            slow = item.get_closest_marker("slow")
            return 0.0 if slow is None else float(slow.kwargs.get("minutes", 1))
        items.sort(key=minutes, reverse=True)   # stable: file order within equal hints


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
