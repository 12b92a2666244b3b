#!/usr/bin/env bash
# The stack's test command: installs whatever is missing (scripts/setup.sh), then runs pytest.
#   scripts/test.sh            every tier: tests/unit, tests/sim (in-process simulation), tests/ros (spawned nodes)
#   scripts/test.sh --fast     the unit tier only (no node processes, no closed-loop runs; about 35 s)
# Extra arguments go to pytest, e.g.  scripts/test.sh -k bag -x   or   scripts/test.sh tests/sim
# Two phases: every test not marked "alone" on one pytest-xdist worker per core (THOR_TEST_WORKERS,
# 0 = in this process; each worker has its own ROS domains, tests/conftest.py), then the tests
# marked "alone" (they assert on wall-clock timing) one after another on an otherwise idle machine.
# pytest's exit 5 ("no tests ran") is turned into a failure when neither phase ran a test.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
FAST=0
if [ "${1:-}" = "--fast" ]; then FAST=1; shift; fi
bash "$ROOT/scripts/setup.sh" || exit 1
# the operator page's browser test drives Debian's chromium (tests/ros/test_operator_page.py)
if [ "$FAST" -eq 0 ] && ! command -v chromium >/dev/null 2>&1; then
  echo "[test] installing Debian's chromium for the operator page's browser test (apt-get)" >&2
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo -n"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get install -y -q --no-install-recommends chromium >/dev/null \
    || { $SUDO apt-get update -q >/dev/null && $SUDO apt-get install -y -q --no-install-recommends chromium >/dev/null; } \
    || { echo "[test] cannot install chromium (apt-get install chromium as root, then run again)" >&2; exit 1; }
fi
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$((RANDOM % 100 + 1))}"
export MPLBACKEND=Agg
cd "$ROOT"
WORKERS="${THOR_TEST_WORKERS:-$(nproc)}"
if [ "$FAST" -eq 1 ]; then
  python -m pytest -n "$WORKERS" tests/unit "$@"
  rc=$?
  [ "$rc" -eq 5 ] && { echo "[test] pytest collected no tests: treated as a failure" >&2; exit 1; }
  exit "$rc"
fi
echo "[test] phase 1: every test not marked 'alone', on $WORKERS workers" >&2
python -m pytest -n "$WORKERS" --dist worksteal -m "not alone" "$@"
rc1=$?
echo "[test] phase 2: the tests marked 'alone' (wall-clock timing), one at a time" >&2
python -m pytest -m alone "$@"
rc2=$?
if [ "$rc1" -eq 5 ] && [ "$rc2" -eq 5 ]; then
  echo "[test] pytest collected no tests: treated as a failure" >&2
  exit 1
fi
for rc in "$rc1" "$rc2"; do
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 5 ]; then exit "$rc"; fi
done
exit 0
