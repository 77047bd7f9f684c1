#!/usr/bin/env bash
# The whole test suite (unit, integration over DDS, end to end) of every package.
# Extra arguments go to pytest, e.g. scripts/run_tests.sh -m "not e2e" -x, or
# scripts/run_tests.sh src/regrasp_sim/test/test_world.py -x for one file.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
# Shared-memory segments of killed processes must not pile up between runs.
trap 'command -v fastdds >/dev/null && fastdds shm clean >/dev/null 2>&1 || true' EXIT
# Paths among the arguments name what to run (one file, one folder); without any, all of src.
# pytest exits 5 when it collects no test: that is a failure here too.
targets=(src)
for a in "$@"; do
  case "$a" in -*) ;; *) [ -e "$a" ] && targets=() ;; esac
done
python -m pytest "${targets[@]}" -ra --durations=20 "$@"
