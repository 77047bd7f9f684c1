#!/usr/bin/env bash
# Start modeling on a running graph: `ros2 service call` where ros2cli exists,
# the project's start_modeling tool otherwise (same request, same fields).
#   scripts/start_modeling.sh OBJECT [--selector NAME] [--seed N] [--out DIR] [--wait]
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
[ $# -ge 1 ] || { sed -n '2,4p' "$0"; exit 2; }
exec "$ROOT/install/regrasp_executive/lib/regrasp_executive/start_modeling" "$@"
