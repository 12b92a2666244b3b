#!/usr/bin/env bash
# Idempotent, self-contained setup of the stack on Debian 12 with Python 3.11, g++ and cmake:
#   1. a venv (.venv) with the exact versions of requirements.lock (ROS 2 Jazzy from pip wheels),
#   2. this repository installed into it in editable mode,
#   3. the interface package msgs/ (thor_msgs) built with colcon in ros2_ws/.
# Re-running when nothing changed returns in about a second (a stamp of the inputs is kept).
# Usage: scripts/setup.sh [--force]
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${THOR_VENV:-$ROOT/.venv}"
WS="$ROOT/ros2_ws"
log() { printf '[setup] %s\n' "$*" >&2; }
die() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }

# --- prerequisites ---------------------------------------------------------------------------
PY=""
for cand in python3.11 python3; do
  if command -v "$cand" >/dev/null 2>&1 && "$cand" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
    PY="$(command -v "$cand")"; break
  fi
done
[ -n "$PY" ] || die "Python 3.11 is required (the ROS 2 Jazzy wheels are cp311). Install python3.11 and re-run."
command -v g++ >/dev/null 2>&1 || die "g++ is required to build msgs/ (apt-get install g++)."
command -v cmake >/dev/null 2>&1 || die "cmake is required to build msgs/ (apt-get install cmake)."
"$PY" -c 'import venv, ensurepip' 2>/dev/null || die "the Python venv module is missing (apt-get install python3.11-venv)."

# --- off-screen rendering (MP4 of runs): EGL + Mesa from Debian, installed when missing ------------
if ! ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    log "installing Debian's EGL/Mesa libraries for off-screen rendering (libegl1 libgl1-mesa-dri)"
    (apt-get install -y -qq libegl1 libgl1-mesa-dri >/dev/null 2>&1 \
      || { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq libegl1 libgl1-mesa-dri >/dev/null 2>&1; }) \
      || log "warning: could not install libegl1/libgl1-mesa-dri: runs will have no video"
  else
    log "warning: libegl1/libgl1-mesa-dri missing and not root: runs will have no video (apt-get install them)"
  fi
fi

# --- fast path: nothing changed --------------------------------------------------------------------
# Two stamps: the Python environment (requirements.lock, pyproject.toml, this script) and the
# interface build (msgs/); a message change rebuilds only msgs/.
hash_of() { (cd "$ROOT" && cat "$@" | sha256sum | cut -d' ' -f1); }
PY_HASH="$(hash_of requirements.lock pyproject.toml scripts/setup.sh)"
MSG_HASH="$(hash_of msgs/package.xml msgs/CMakeLists.txt msgs/msg/*.msg msgs/srv/*.srv msgs/action/*.action)"
PY_STAMP="$VENV/.thor-python-stamp"
MSG_STAMP="$WS/.thor-msgs-stamp"
py_done() { [ -f "$PY_STAMP" ] && [ "$(cat "$PY_STAMP")" = "$PY_HASH" ]; }
msg_done() { [ -f "$MSG_STAMP" ] && [ "$(cat "$MSG_STAMP")" = "$MSG_HASH" ] && [ -f "$WS/install/setup.bash" ]; }
if [ "${1:-}" = "--force" ]; then rm -f "$PY_STAMP" "$MSG_STAMP"; fi
if py_done && msg_done; then
  exit 0
fi
START=$SECONDS

# --- 1. venv with pinned packages -----------------------------------------------------------------
if ! py_done; then
  if [ ! -x "$VENV/bin/python" ]; then
    log "creating venv $VENV"
    "$PY" -m venv "$VENV"
  fi
  log "installing pinned Python packages (requirements.lock)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -U "pip>=24"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$ROOT/requirements.lock"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps -e "$ROOT" >"$VENV/.thor-editable.log" 2>&1 \
    || { cat "$VENV/.thor-editable.log" >&2; die "installing this repository into the venv failed"; }
  echo "$PY_HASH" > "$PY_STAMP"
  rm -f "$MSG_STAMP"  # new wheels: rebuild the interfaces against them
fi

# --- 2. the wheels' hard-coded include paths --------------------------------------------------------
# The ROS wheels were built in a manylinux container; their exported CMake targets name that
# container's Python and numpy include directories (/opt/python/cp311-cp311/...), and CMake refuses
# targets whose include paths do not exist. We rewrite those paths inside this venv only (no files
# outside the venv are touched), to the venv's real ones. Idempotent: a rewritten file no longer matches.
PY_INC="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
NP_INC="$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')"
mapfile -t BAD < <(grep -rl --include='*.cmake' '/opt/python/cp311-cp311' "$VENV/share" "$VENV/lib" 2>/dev/null || true)
if [ "${#BAD[@]}" -gt 0 ]; then
  log "rewriting the wheels' build-machine include paths in ${#BAD[@]} CMake files"
  sed -i -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#${NP_INC}#g" \
         -e "s#/opt/python/cp311-cp311/include/python3.11#${PY_INC}#g" "${BAD[@]}"
fi

# --- 3. build msgs/ with colcon ---------------------------------------------------------------------
if msg_done; then
  log "done in $((SECONDS - START)) s"
  exit 0
fi
log "building thor_msgs with colcon in ros2_ws/"
mkdir -p "$WS"
(
  export VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH"
  export CMAKE_PREFIX_PATH="$VENV" AMENT_PREFIX_PATH="$VENV"
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  cd "$WS"
  colcon --log-base log build --base-paths "$ROOT/msgs" --build-base build --install-base install \
    --event-handlers console_cohesion- status- summary+ \
    --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF >"$WS/colcon-build.log" 2>&1 \
    || { tail -n 40 "$WS/colcon-build.log" >&2; die "colcon build of msgs/ failed (full log: $WS/colcon-build.log)"; }
)
echo "$MSG_HASH" > "$MSG_STAMP"
log "done in $((SECONDS - START)) s"
