#!/usr/bin/env bash
# Start every regrasp node the ROS way and stop them all together.
#
#   scripts/run_nodes.sh [--log-dir DIR] [--only pkg/exe[,pkg/exe...]] [--viewer] [--list]
#
# --viewer adds the live 3D view in the browser (regrasp_viewer viewer_node; its URL,
# "live view at http://...", is in the log dir's viewer_node.log); --list prints the node
# table (package executable config) and exits.
#
# Each node runs as `ros2 run <pkg> <exe> --ros-args --params-file <its config>` (the
# real ros2cli, or the project's stand-in where it is absent); --only may also name any
# other installed package's executable. One log per node in the log dir (default
# log/nodes/<date-time>), PIDs in <log dir>/pids.
# The graph gets a ROS domain no other graph on this machine uses (scripts/domain.sh):
# ROS_DOMAIN_ID as given (refused if another graph holds it), else 0 if free, else a free one.
# Ctrl-C / SIGTERM stops every node started (SIGINT, then SIGTERM, then SIGKILL per process
# group, 5 s each) and cleans Fast DDS shared-memory files; a further signal during the stop
# hastens it (the next signal at once), and the script leaves only when every node is gone.
# Extra ROS arguments for every node: REGRASP_ROS_ARGS="-p use_sim_time:=true".
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
# shellcheck disable=SC1091
source scripts/domain.sh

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
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "run_nodes.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
mkdir -p "$LOG_DIR"
: > "$LOG_DIR/pids"

regrasp_claim_domain || exit 1

PIDS=()
NAMES=()
stopping=0
hasten=0
# Wait up to 5 s for every node to be gone; a signal meanwhile (hasten) cuts it short.
wait_gone() {
  local seen=$hasten pid any
  for _ in $(seq 1 50); do
    any=0
    for pid in "${PIDS[@]}"; do kill -0 "$pid" 2>/dev/null && any=1; done
    [ $any = 0 ] && return 0
    [ $hasten != "$seen" ] && return 1
    sleep 0.1
  done
  return 1
}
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
    wait_gone || true
  done
  # Children that outlived their group leader.
  for pid in "${PIDS[@]}"; do kill -KILL -- -"$pid" 2>/dev/null || true; done
  for pid in "${PIDS[@]}"; do wait "$pid" 2>/dev/null || true; done
  command -v fastdds >/dev/null 2>&1 && fastdds shm clean >/dev/null 2>&1 || true
  echo "[run_nodes] all nodes stopped"
}
# A signal while a stop is under way must not end the script with nodes alive: it only
# hastens the stop (the trap returns into it), which then runs to its end.
on_signal() {
  if [ $stopping = 1 ]; then hasten=$((hasten + 1)); echo "[run_nodes] signal during the stop: hastening it"; return; fi
  stop_all
  exit 0
}
trap on_signal INT TERM
trap 'stop_all' EXIT

command -v ros2 >/dev/null 2>&1 || { echo "[run_nodes] ERROR: no 'ros2' command: run 'make setup'" >&2; exit 1; }
echo "[run_nodes] logs in $LOG_DIR (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"

SELECTED=()
for entry in "${ALL_NODES[@]}"; do
  read -r pkg exe cfg <<<"$entry"
  if [ -z "$ONLY" ] || [[ ",$ONLY," == *",$pkg/$exe,"* ]]; then SELECTED+=("$entry"); fi
done
if [ -n "$ONLY" ]; then
  IFS=, read -r -a wanted <<<"$ONLY"
  for w in "${wanted[@]}"; do
    case " ${ALL_NODES[*]} " in *" ${w%%/*} ${w#*/} "*) ;; *) SELECTED+=("${w%%/*} ${w#*/} -") ;; esac
  done
fi
for entry in "${SELECTED[@]}"; do
  read -r pkg exe cfg <<<"$entry"
  params="$ROOT/install/$pkg/share/$pkg/config/$cfg"
  args=(--ros-args)
  [ "$cfg" != - ] && [ -f "$params" ] && args+=(--params-file "$params")
  # shellcheck disable=SC2206
  [ -n "${REGRASP_ROS_ARGS:-}" ] && args+=(${REGRASP_ROS_ARGS})
  cmd=(ros2 run "$pkg" "$exe" "${args[@]}")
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
