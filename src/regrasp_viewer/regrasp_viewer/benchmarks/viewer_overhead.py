"""What the live viewer costs a session: the same session (object, seed) run with and
without it by scripts/model_object.sh, alternating, and the wall times compared.

    ros2 run regrasp_viewer viewer_benchmark [--object mug] [--seed 0] [--repeats 1] [--out DIR] [--tabulate]

Prints one line per run and the median overhead over the pairs that did the same work
(same end, views and re-grasps), writes viewer_overhead.json. The graph's sessions of one
seed rarely do the same work twice (the planner's wall-clock budget and the wall-time pacing
of motions decide between near-equal choices), so a second estimate holds the work fixed:
the sessions without the viewer did so many calls of each port (a view captured, a grasp
planned, a motion...), and the overhead is what those calls cost at the mean durations
measured with the viewer against the same calls at the durations without it (the time
between calls, the executive's own, counted per session). The target is < 5 %; on a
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
    return read_session(out, viewer, rc)


def read_session(out: Path, viewer: bool, rc: int | None = None) -> dict:
    """One run's line from its session directory (summary.json)."""
    summary = out / "summary.json"
    s = json.loads(summary.read_text()) if summary.exists() else {}
    return {"viewer": viewer, "rc": rc, "status": s.get("status"), "wall_time_s": s.get("wall_time_s"),
            "views": s.get("views_captured"), "regrasps": s.get("regrasps"),
            "port_calls": s.get("port_calls") or []}


def call_costs(runs: list[dict]) -> tuple[dict, dict, float]:
    """Over `runs`: calls per session of each port, their mean duration (s), and the mean time
    per session outside the calls."""
    n, total, between = {}, {}, []
    for r in runs:
        inside = 0.0
        for call in r.get("port_calls") or []:
            port, t0, t1 = f"{call[0]}/{call[1]}", float(call[2]), float(call[3])
            n[port] = n.get(port, 0) + 1
            total[port] = total.get(port, 0.0) + (t1 - t0)
            inside += t1 - t0
        between.append(float(r["wall_time_s"]) - inside)
    k = max(len(runs), 1)
    return ({p: c / k for p, c in n.items()}, {p: total[p] / n[p] for p in n},
            statistics.mean(between) if between else 0.0)


def same_work_overhead(off: list[dict], on: list[dict]) -> dict | None:
    """The sessions without the viewer's calls, costed at the durations with and without it;
    None when a port the sessions without it called was never called with it."""
    off, on = [r for r in off if r.get("wall_time_s")], [r for r in on if r.get("wall_time_s")]
    if not off or not on:
        return None
    calls, cost_off, between_off = call_costs(off)
    _, cost_on, between_on = call_costs(on)
    if any(p not in cost_on for p in calls):
        return None
    t_off = between_off + sum(c * cost_off[p] for p, c in calls.items())
    t_on = between_on + sum(c * cost_on[p] for p, c in calls.items())
    slowest = sorted(((c * (cost_on[p] - cost_off[p]), p) for p, c in calls.items()), reverse=True)[:3]
    return {"wall_off_s": t_off, "wall_on_s": t_on, "overhead": t_on / t_off - 1.0,
            "largest_increases_s": [[p, round(d, 3)] for d, p in slowest]}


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
        print("[viewer_benchmark] no pair of sessions did the same work (end, views, re-grasps)", file=sys.stderr)
    fixed = same_work_overhead([r for r in runs if not r["viewer"]], [r for r in runs if r["viewer"]])
    if fixed is not None:
        result["same_work"] = fixed
        print(f"[viewer_benchmark] the same work (the calls of the sessions without the viewer): "
              f"{fixed['wall_off_s']:.1f} s without, {fixed['wall_on_s']:.1f} s with the viewer: overhead "
              f"{100 * fixed['overhead']:+.1f} % (target < 5 %)")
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
        # Read again from the session directories (what the runs record may have grown since).
        runs = [read_session(out / f"{k // 2}_{'viewer' if r['viewer'] else 'plain'}", r["viewer"], r.get("rc"))
                for k, r in enumerate(old["runs"])]
        result = summarize(old["object"], old["seed"], runs)
        (out / "viewer_overhead.json").write_text(json.dumps(result, indent=2))
        return 0 if "overhead" in result or "same_work" in result else 1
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
    return 0 if "overhead" in result or "same_work" in result else 1


if __name__ == "__main__":
    sys.exit(main())
