#!/usr/bin/env bash
# The stack's test command: installs whatever is missing (scripts/setup.sh), then runs pytest.
# Extra arguments go to pytest, e.g.  scripts/test.sh -k bag -x
# pytest's exit 5 ("no tests ran") is turned into a failure.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh" || exit 1
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$((RANDOM % 100 + 1))}"
export MPLBACKEND=Agg
cd "$ROOT"
python -m pytest "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "[test] pytest collected no tests: treated as a failure" >&2
  exit 1
fi
exit "$rc"
