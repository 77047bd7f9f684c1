"""Write the session report (report.html) of a results directory.

    make_report DIR

DIR is a session's output directory (summary.json beside model.ply, the bag, ...): its
report.html is written there. Any other directory (a modeling_benchmark output) gets one
report per session directory under it and an index.html linking them. Prints the paths.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", help="a session's output directory or a directory of sessions")
    a = ap.parse_args(argv)
    from regrasp_executive.core import report
    root = Path(a.dir)
    if not root.is_dir():
        print(f"make_report: '{root}' is not a directory", file=sys.stderr)
        return 2
    if (root / "summary.json").exists():
        sessions = [root]
    else:
        sessions = sorted(p.parent for p in root.rglob("summary.json"))
    if not sessions:
        print(f"make_report: no summary.json in or under '{root}': not a results directory", file=sys.stderr)
        return 2
    failed = 0
    for d in sessions:
        try:
            print(report.build_session_report(d), flush=True)
        except Exception as e:   # one broken session does not stop the others
            failed += 1
            print(f"make_report: {d}: {type(e).__name__}: {e}", file=sys.stderr)
    if len(sessions) > 1 or sessions[0] != root:
        print(report.build_index(root, [d for d in sessions if (d / "report.html").exists()]))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
