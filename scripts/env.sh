# Source this file to get the stack's environment in a shell:  . scripts/env.sh
# (venv, thor_msgs from ros2_ws/install, localhost-only ROS 2 discovery, a private domain id).
_THOR_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export VIRTUAL_ENV="${THOR_VENV:-$_THOR_ROOT/.venv}"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# shellcheck disable=SC1091
set +u; . "$_THOR_ROOT/ros2_ws/install/setup.bash"; set -u 2>/dev/null || true
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# reliable writers repair lost samples within 0.1 s (see the file); a user's own profile wins
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-${FASTDDS_DEFAULT_PROFILES_FILE:-$_THOR_ROOT/params/fastdds_profile.xml}}"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
export THOR_STACK_ENV="$_THOR_ROOT"   # scripts/stack_env.py: this environment is in place
unset _THOR_ROOT
