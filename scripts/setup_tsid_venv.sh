#!/usr/bin/env bash
# Create the separate venv for the TSID peer of `scripts/bench.py wbc` (idempotent).
#
# TSID cannot share the main venv: the only tsid wheel that installs here (1.7.1) needs
# pin 3.4 while the stack uses pin 4.1 (see /work/shared/notes/ros2-jazzy-from-pip.md).
# Usage: scripts/setup_tsid_venv.sh            -> <repo>/.venv-tsid
set -euo pipefail
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${REPO_ROOT}/.venv-tsid"
PYTHON="${PYTHON:-python3.11}"
PINS=(tsid==1.7.1 pin==3.4.0 cmeel-urdfdom==4.0.1 cmeel-tinyxml2==10.0.0 cmeel-boost==1.87.0.1
      eigenpy==3.10.3 "numpy<2.3")

if [ -x "${VENV}/bin/python" ] && "${VENV}/bin/python" -c "from tsid import tsid_pywrap; import pinocchio" 2>/dev/null; then
  echo "TSID venv ready: ${VENV}"
  exit 0
fi
command -v "${PYTHON}" >/dev/null || PYTHON=python3
"${PYTHON}" -m venv "${VENV}"
"${VENV}/bin/python" -m pip install --quiet --upgrade pip
"${VENV}/bin/python" -m pip install --quiet "${PINS[@]}"
"${VENV}/bin/python" -c "from tsid import tsid_pywrap; import pinocchio; print('tsid', tsid_pywrap.__file__, 'pin', pinocchio.__version__)"
echo "TSID venv ready: ${VENV}"
