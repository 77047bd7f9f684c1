"""What the live viewer costs a session: the same session (object, seed) run with and
without it by scripts/model_object.sh, alternating, and the wall times compared.

    ros2 run regrasp_viewer viewer_benchmark [--object mug] [--seed 0] [--repeats 1] [--out DIR] [--tabulate]

Prints one line per run and the median overhead over the pairs that did the same work
(same end, views and re-grasps), writes viewer_overhead.json. The target is < 5 %; on a
machine shared with other work the spread of a single pair is larger than that, so
repeats > 1 are what the median is for. A browser tab is not opened: the viewer
encodes and serves the scene whether or not a page is connected, and a connected page
renders in the browser's process, not in the session's.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path


def _root() -> Path:
    env = os.environ.get("REGRASP_ROOT")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[4]


def run_session(root: Path, obj: str, seed: int, out: Path, viewer: bool) -> dict:
    env = dict(os.environ, REGRASP_VIEWER="1" if viewer else "0")
    cmd = [str(root / "scripts" / "model_object.sh"), obj, str(out), "--seed", str(seed)]
    rc = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT).returncode
    summary = out / "summary.json"
    s = json.loads(summary.read_text()) if summary.exists() else {}
    return {"viewer": viewer, "rc": rc, "status": s.get("status"), "wall_time_s": s.get("wall_time_s"),
            "views": s.get("views_captured"), "regrasps": s.get("regrasps")}


def _work(r: dict) -> tuple:
    return (r["status"], r["views"], r["regrasps"])


def summarize(obj: str, seed: int, runs: list[dict]) -> dict:
    """The overhead over the pairs (runs in order: without, with the viewer) that did the
    same work; prints its line."""
    # Wall times compare only where both sessions of a pair did the same work (same end,
    # views and re-grasps): on a loaded machine the planner's wall-clock budget can end one
    # session earlier than its twin, and that difference is not the viewer's.
    same = [(p, v) for p, v in zip(runs[0::2], runs[1::2])
            if p["status"] and p["wall_time_s"] and v["wall_time_s"] and _work(p) == _work(v)]
    off = [p["wall_time_s"] for p, _ in same]
    on = [v["wall_time_s"] for _, v in same]
    result = {"object": obj, "seed": seed, "runs": runs, "target_overhead": 0.05,
              "pairs_compared": len(same)}
    if off and on:
        result["median_wall_off_s"], result["median_wall_on_s"] = statistics.median(off), statistics.median(on)
        result["overhead"] = result["median_wall_on_s"] / result["median_wall_off_s"] - 1.0
        print(f"[viewer_benchmark] session wall time without the viewer {result['median_wall_off_s']:.1f} s, "
              f"with it {result['median_wall_on_s']:.1f} s: overhead {100 * result['overhead']:+.1f} % "
              f"(target < 5 %; {len(same)} of {len(runs) // 2} pairs did the same work)")
    else:
        print("[viewer_benchmark] no pair of sessions did the same work (end, views, re-grasps): "
              "no overhead measured", file=sys.stderr)
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--object", default="mug")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1, help="pairs of sessions (without, with the viewer)")
    ap.add_argument("--out", default="results/bench/viewer")
    ap.add_argument("--tabulate", action="store_true", help="summarize the runs of an earlier --out again, run nothing")
    a = ap.parse_args(argv)
    root, out = _root(), Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    if a.tabulate:
        old = json.loads((out / "viewer_overhead.json").read_text())
        result = summarize(old["object"], old["seed"], old["runs"])
        (out / "viewer_overhead.json").write_text(json.dumps(result, indent=2))
        return 0 if "overhead" in result else 1
    runs = []
    for k in range(a.repeats):
        for viewer in (False, True):
            r = run_session(root, a.object, a.seed, out / f"{k}_{'viewer' if viewer else 'plain'}", viewer)
            runs.append(r)
            print(f"[viewer_benchmark] {a.object} seed {a.seed} viewer {'on ' if viewer else 'off'}: "
                  f"{r['status']} wall {r['wall_time_s']} s, {r['views']} views, {r['regrasps']} re-grasps",
                  flush=True)
    result = summarize(a.object, a.seed, runs)
    (out / "viewer_overhead.json").write_text(json.dumps(result, indent=2))
    return 0 if "overhead" in result else 1


if __name__ == "__main__":
    sys.exit(main())
