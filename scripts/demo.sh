#!/usr/bin/env bash
# `make demo`: model the default object end to end and print a short summary.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OBJECT=${1:-mug}; OUT=${2:-results/demo}
set +e
# The live 3D view in the browser is on in the demo (REGRASP_VIEWER=0 turns it off).
REGRASP_VIEWER=${REGRASP_VIEWER:-1} "$ROOT/scripts/model_object.sh" "$OBJECT" "$OUT"
rc=$?
set -e
if [ -f "$OUT/summary.json" ]; then
  "${REGRASP_VENV:-$ROOT/.venv}/bin/python" - "$OUT/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
f = lambda v, fmt: "n/a" if v is None else format(v, fmt)
print()
print(f"object {s['object']}  status {s['status']}  selector {s['selector']}")
print(f"re-grasps {s['regrasps']}  grasp failures {s['grasp_failures']}  views {s['views_captured']}  points {s['points']}")
print(f"coverage {f(s['coverage'], '.3f')}  Chamfer-L1 {f(s['chamfer_l1_mm'], '.2f')} mm  F@5mm {f(s['f_score_5mm'], '.3f')}")
print(f"wall time {s['wall_time_s']:.1f} s  sim time {s['sim_time_s']:.1f} s")
print(f"outputs: {s.get('model_ply')}  {s.get('mesh_ply')}  {s.get('bag')}")
PY
fi
# The executive writes the session report at the end; a session that ended before writing
# one (the graph stopped) gets it here from whatever its directory holds.
if [ -f "$OUT/summary.json" ] && [ ! -f "$OUT/report.html" ]; then
  # shellcheck disable=SC1091
  (set +u; source "$ROOT/scripts/env.sh" >/dev/null; \
   "${REGRASP_VENV:-$ROOT/.venv}/bin/python" -m regrasp_executive.tools.make_report "$OUT" >/dev/null) || true
fi
if [ -f "$OUT/report.html" ]; then
  echo "report: $(cd "$OUT" && pwd)/report.html"
else
  echo "no report: $OUT has no summary.json (see the node logs)" >&2
fi
exit $rc
