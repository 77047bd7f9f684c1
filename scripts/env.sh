# Source me (bash): the venv, ROS 2 (wheels or /opt/ros/jazzy), the built
# workspace and the middleware settings every regrasp process shares.
# Usage: source scripts/env.sh
_regrasp_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export REGRASP_ROOT="$_regrasp_root"
# The venv setup.sh made (REGRASP_VENV as given to setup.sh, default .venv).
_regrasp_venv="${REGRASP_VENV:-$REGRASP_ROOT/.venv}"
if [ ! -f "$_regrasp_venv/.regrasp-stamp" ]; then
  echo "regrasp: the workspace is not set up; run 'make setup' first" >&2
  return 1 2>/dev/null || exit 1
fi
_regrasp_mode=wheels
case "$(cut -d' ' -f1 "$_regrasp_venv/.regrasp-stamp")" in native) _regrasp_mode=native ;; esac
set +u
if [ "$_regrasp_mode" = native ]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
fi
# shellcheck disable=SC1091
source "$_regrasp_venv/bin/activate"
if [ "$_regrasp_mode" = wheels ]; then
  # The wheels install ROS into the venv prefix; ament and CMake must look there.
  case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
  case ":${CMAKE_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;; esac
fi
if [ -f "$REGRASP_ROOT/install/local_setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$REGRASP_ROOT/install/local_setup.bash"
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Large clouds need a big shared-memory segment (docs/troubleshooting.md).
export FASTRTPS_DEFAULT_PROFILES_FILE="$REGRASP_ROOT/scripts/fastdds_profile.xml"
export FASTDDS_DEFAULT_PROFILES_FILE="$REGRASP_ROOT/scripts/fastdds_profile.xml"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
export PYTHONUNBUFFERED=1
unset _regrasp_root _regrasp_mode _regrasp_venv
