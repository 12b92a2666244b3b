#!/usr/bin/env bash
# The main job: installs whatever is missing (scripts/setup.sh), then runs the stack in
# simulation (scripts/demo.py). Extra arguments go to demo.py, e.g.  scripts/run.sh --sim-seconds 30
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh" || exit 1
# shellcheck disable=SC1091
. "$ROOT/scripts/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export MPLBACKEND=Agg
exec python "$ROOT/scripts/demo.py" "$@"
