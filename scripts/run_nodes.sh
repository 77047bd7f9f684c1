#!/usr/bin/env bash
# Start every regrasp node the ROS way and stop them all together.
#
#   scripts/run_nodes.sh [--log-dir DIR] [--only pkg/exe[,pkg/exe...]] [--viewer] [--list]
#
# --viewer adds the live 3D view in the browser (regrasp_viewer viewer_node; it prints
# its URL); --list prints the node table (package executable config) and exits.
#
# Each node runs as `ros2 run <pkg> <exe> --ros-args --params-file <its config>`;
# where ros2cli is not installed (the PyPI-wheel environment) the same installed
# executable install/<pkg>/lib/<pkg>/<exe> runs with the same arguments.
# One log per node in the log dir (default log/nodes/<date-time>), PIDs in
# <log dir>/pids. Ctrl-C / SIGTERM stops every node started (SIGINT, then SIGTERM,
# then SIGKILL per process group) and cleans Fast DDS shared-memory files.
# Extra ROS arguments for every node: REGRASP_ROS_ARGS="-p use_sim_time:=true".
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh

# package executable config-file
ALL_NODES=(
  "regrasp_sim sim_node sim.yaml"
  "regrasp_perception perception_node perception.yaml"
  "regrasp_planner planner_node planner.yaml"
  "regrasp_executive executive_node executive.yaml"
  "regrasp_viewer state_publisher_node state_publisher.yaml"
)
VIEWER_NODE="regrasp_viewer viewer_node viewer.yaml"
LOG_DIR="$ROOT/log/nodes/$(date +%Y%m%d-%H%M%S)"
ONLY=""
while [ $# -gt 0 ]; do
  case "$1" in
    --log-dir) LOG_DIR=$2; shift 2 ;;
    --only) ONLY=$2; shift 2 ;;
    --viewer) ALL_NODES+=("$VIEWER_NODE"); shift ;;
    --list) printf '%s\n' "${ALL_NODES[@]}"; exit 0 ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "run_nodes.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
mkdir -p "$LOG_DIR"
: > "$LOG_DIR/pids"

PIDS=()
NAMES=()
stopping=0
stop_all() {
  [ $stopping = 1 ] && return
  stopping=1
  echo "[run_nodes] stopping ${#PIDS[@]} node(s)"
  local pid sig
  for sig in INT TERM KILL; do
    local alive=0
    for pid in "${PIDS[@]}"; do
      kill -0 "$pid" 2>/dev/null || continue
      kill -"$sig" -- -"$pid" 2>/dev/null || kill -"$sig" "$pid" 2>/dev/null || true
      alive=1
    done
    [ $alive = 0 ] && break
    for _ in $(seq 1 50); do  # up to 5 s per signal
      local any=0
      for pid in "${PIDS[@]}"; do kill -0 "$pid" 2>/dev/null && any=1; done
      [ $any = 0 ] && break
      sleep 0.1
    done
  done
  # Children that outlived their group leader.
  for pid in "${PIDS[@]}"; do kill -KILL -- -"$pid" 2>/dev/null || true; done
  command -v fastdds >/dev/null 2>&1 && fastdds shm clean >/dev/null 2>&1 || true
  echo "[run_nodes] all nodes stopped"
}
trap 'stop_all; exit 0' INT TERM
trap 'stop_all' EXIT

if command -v ros2 >/dev/null 2>&1 && ros2 run --help >/dev/null 2>&1; then
  RUNNER=ros2
else
  RUNNER=direct
fi
echo "[run_nodes] logs in $LOG_DIR (runner: $RUNNER, ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0})"

for entry in "${ALL_NODES[@]}"; do
  read -r pkg exe cfg <<<"$entry"
  if [ -n "$ONLY" ] && [[ ",$ONLY," != *",$pkg/$exe,"* ]]; then continue; fi
  exe_path="$ROOT/install/$pkg/lib/$pkg/$exe"
  module="$ROOT/src/$pkg/$pkg/$exe.py"
  params="$ROOT/install/$pkg/share/$pkg/config/$cfg"
  if [ ! -x "$exe_path" ]; then
    echo "[run_nodes] ERROR: $exe_path missing: run 'make build'" >&2; exit 1
  fi
  if [ ! -f "$module" ]; then
    echo "[run_nodes] skipping $pkg/$exe: not implemented yet ($module missing)"; continue
  fi
  args=(--ros-args)
  [ -f "$params" ] && args+=(--params-file "$params")
  # shellcheck disable=SC2206
  [ -n "${REGRASP_ROS_ARGS:-}" ] && args+=(${REGRASP_ROS_ARGS})
  if [ $RUNNER = ros2 ]; then cmd=(ros2 run "$pkg" "$exe" "${args[@]}"); else cmd=("$exe_path" "${args[@]}"); fi
  # setsid: each node leads its own process group, so a stop reaches its children.
  setsid "${cmd[@]}" > "$LOG_DIR/$exe.log" 2>&1 < /dev/null &
  pid=$!
  PIDS+=("$pid"); NAMES+=("$pkg/$exe")
  echo "$pid $pkg/$exe" >> "$LOG_DIR/pids"
  echo "[run_nodes] started $pkg/$exe (pid $pid): ${cmd[*]}"
done
[ ${#PIDS[@]} -gt 0 ] || { echo "[run_nodes] no node to start" >&2; exit 1; }

# Report nodes that exit on their own; leave when none is left.
declare -A reported=()
while :; do
  left=0
  for i in "${!PIDS[@]}"; do
    if kill -0 "${PIDS[$i]}" 2>/dev/null; then left=1
    elif [ -z "${reported[$i]:-}" ]; then
      reported[$i]=1
      echo "[run_nodes] ${NAMES[$i]} (pid ${PIDS[$i]}) exited; see $LOG_DIR/${NAMES[$i]#*/}.log"
    fi
  done
  [ $left = 1 ] || { echo "[run_nodes] every node has exited"; exit 1; }
  sleep 0.5 & wait $! || true
done
