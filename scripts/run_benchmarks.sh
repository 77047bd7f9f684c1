#!/usr/bin/env bash
# Every benchmark; each prints its table and writes JSON under OUT (default results/bench).
#   scripts/run_benchmarks.sh [OUT] [--only NAME[,NAME]]   names: sim perception table1 modeling
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
OUT=${1:-results/bench}; shift || true
ONLY=""
[ "${1:-}" = "--only" ] && ONLY=$2
mkdir -p "$OUT"
BENCHES=(
  "sim regrasp_sim sim_benchmark --out $OUT/sim"
  "perception regrasp_executive perception_benchmark --out $OUT/perception"
  "table1 regrasp_planner table1 --objects all --starts 5 --out $OUT/table1"
  "modeling regrasp_executive modeling_benchmark --objects all --out $OUT/modeling"
)
status=0
for b in "${BENCHES[@]}"; do
  read -r name pkg exe args <<<"$b"
  if [ -n "$ONLY" ] && [[ ",$ONLY," != *",$name,"* ]]; then continue; fi
  path="install/$pkg/lib/$pkg/$exe"
  if [ ! -x "$path" ]; then echo "[bench] $name: $path missing (make build)"; status=1; continue; fi
  echo "[bench] $name: $path $args"
  # shellcheck disable=SC2086
  "$path" $args || { echo "[bench] $name failed"; status=1; }
done
exit $status
