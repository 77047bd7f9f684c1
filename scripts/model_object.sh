#!/usr/bin/env bash
# Model one object end to end: start the graph, start modeling, show progress,
# leave model.ply, mesh.ply, summary.json and bag/ in OUTDIR, stop every node.
#   scripts/model_object.sh OBJECT OUTDIR [--selector NAME] [--seed N] [--threshold R] [--timeout S]
# OBJECT: a built-in name (mug), a development-corpus object (corpus:N) or a mesh path.
# Exits 0 only when the session ends DONE; otherwise non-zero with the reason.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[ $# -ge 2 ] || { sed -n '2,5p' "$0" >&2; exit 2; }
OBJECT=$1; OUT=$2; shift 2
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
# A misspelt object is reported before any node starts.
python3 -c 'import sys
from regrasp_sim.core.corpus import expand_object_spec
from regrasp_sim.core.objects import ObjectError
try:
    names = expand_object_spec(sys.argv[1])
except ObjectError as e:
    sys.exit(f"[model_object] {e}")
if len(names) != 1:
    sys.exit(f"[model_object] one object at a time, not {len(names)} ({sys.argv[1]}): see modeling_benchmark")' "$OBJECT"
# A domain of our own: another graph on this machine must not answer our calls.
# shellcheck disable=SC1091
source "$ROOT/scripts/domain.sh"
regrasp_claim_domain --auto || exit 1

# REGRASP_VIEWER=1 (make demo's default): the live 3D view too; its URL is printed below.
VIEWER_ARGS=(); [ "${REGRASP_VIEWER:-0}" = 1 ] && VIEWER_ARGS=(--viewer)
"$ROOT/scripts/run_nodes.sh" --log-dir "$OUT/logs" "${VIEWER_ARGS[@]}" > "$OUT/logs.run_nodes.txt" 2>&1 &
RUN_PID=$!
if [ "${REGRASP_VIEWER:-0}" = 1 ]; then
  # The viewer logs its URL once its web server is up (up to 60 s; the session does not wait).
  ( for _ in $(seq 1 600); do
      url=$(grep -o 'live view at http[^ ]*' "$OUT/logs/viewer_node.log" 2>/dev/null | head -1)
      [ -n "$url" ] && { echo "[model_object] $url"; exit 0; }
      sleep 0.1
    done ) &
  URL_PID=$!
fi
cleanup() {
  [ -n "${URL_PID:-}" ] && kill "$URL_PID" 2>/dev/null || true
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
