#!/usr/bin/env bash
# Model one object end to end: start the graph, start modeling, show progress,
# leave model.ply, mesh.ply, summary.json and bag/ in OUTDIR, stop every node.
#   scripts/model_object.sh OBJECT OUTDIR [--selector NAME] [--seed N] [--threshold R] [--timeout S]
# Exits 0 only when the session ends DONE; otherwise non-zero with the reason.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[ $# -ge 2 ] || { sed -n '2,5p' "$0" >&2; exit 2; }
OBJECT=$1; OUT=$2; shift 2
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
# A domain of our own: another graph on this machine must not answer our calls.
# shellcheck disable=SC1091
source "$ROOT/scripts/domain.sh"
regrasp_claim_domain --auto || exit 1

"$ROOT/scripts/run_nodes.sh" --log-dir "$OUT/logs" > "$OUT/logs.run_nodes.txt" 2>&1 &
RUN_PID=$!
cleanup() {
  if kill -0 $RUN_PID 2>/dev/null; then
    kill -TERM $RUN_PID 2>/dev/null || true
    wait $RUN_PID 2>/dev/null || true
  fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

echo "[model_object] nodes starting (logs: $OUT/logs)"
set +e
"$ROOT/install/regrasp_executive/lib/regrasp_executive/start_modeling" "$OBJECT" --out "$OUT" --wait \
  --service-timeout 120 "$@"
rc=$?
set -e
if [ $rc -ne 0 ] && ! kill -0 $RUN_PID 2>/dev/null; then
  echo "[model_object] the node graph stopped early:" >&2
  tail -20 "$OUT/logs.run_nodes.txt" >&2
fi
exit $rc
