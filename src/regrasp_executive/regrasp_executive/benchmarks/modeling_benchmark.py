"""Model every built-in object end to end with the real node graph and tabulate.

    modeling_benchmark [--objects all|mug,box] [--selector paper] [--seed 0] [--out DIR]

Starts the graph once with scripts/run_nodes.sh, runs one session per object through
/regrasp/start_modeling, and writes modeling.json and modeling.md (coverage,
Chamfer-L1, F@5 mm, re-grasps, grasp failures, wall time) in DIR, and index.html linking
each object's session report (DIR/<object>/report.html).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

TARGETS = {"coverage": 0.98, "f_score_5mm": 0.95, "wall_time_s": 180.0}


def _root() -> Path:
    env = os.environ.get("REGRASP_ROOT")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for p in here.parents:
        if (p / "scripts" / "run_nodes.sh").exists():
            return p
    raise RuntimeError("cannot find the workspace root (set REGRASP_ROOT)")


def run_session(obj: str, out: Path, selector: str, seed: int, timeout: float) -> dict:
    exe = _root() / "install" / "regrasp_executive" / "lib" / "regrasp_executive" / "start_modeling"
    cmd = [str(exe), obj, "--out", str(out), "--seed", str(seed), "--wait", "--timeout", str(timeout),
           "--service-timeout", "120"]
    if selector:
        cmd += ["--selector", selector]
    t0 = time.monotonic()
    with open(out.parent / f"{obj}.progress.txt", "w") as log:
        rc = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT)
    row = {"object": obj, "exit_code": rc, "bench_wall_s": round(time.monotonic() - t0, 1)}
    summary = out / "summary.json"
    if summary.exists():
        s = json.loads(summary.read_text())
        row.update({k: s.get(k) for k in ("status", "coverage", "chamfer_l1_mm", "f_score_5mm", "regrasps",
                                           "grasp_failures", "views_captured", "points", "wall_time_s",
                                           "sim_time_s", "update_ratio_final", "detail")})
    else:
        row["status"] = "NO_SUMMARY"
    return row


def markdown(rows: list[dict], meta: dict) -> str:
    f = lambda v, fmt: "–" if v is None else format(v, fmt)  # noqa: E731
    lines = [f"# End-to-end modeling benchmark ({meta['selector'] or 'default'} selector, seed {meta['seed']})", "",
             "| object | status | coverage | Chamfer-L1 (mm) | F@5mm | re-grasps | grasp failures | views | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['object']} | {r.get('status')} | {f(r.get('coverage'), '.3f')} | "
                     f"{f(r.get('chamfer_l1_mm'), '.2f')} | {f(r.get('f_score_5mm'), '.3f')} | "
                     f"{r.get('regrasps', '–')} | {r.get('grasp_failures', '–')} | {r.get('views_captured', '–')} | "
                     f"{f(r.get('wall_time_s'), '.1f')} |")
    agg = meta["aggregate"]
    lines += ["", f"Median coverage {f(agg['median_coverage'], '.3f')}, median F@5mm {f(agg['median_f_score'], '.3f')}, "
                  f"median wall time {f(agg['median_wall_time_s'], '.1f')} s; "
                  f"{agg['done']}/{len(rows)} DONE. Targets: coverage ≥ {TARGETS['coverage']}, "
                  f"F@5mm ≥ {TARGETS['f_score_5mm']}, wall ≤ {TARGETS['wall_time_s']:.0f} s per object."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default="all")
    ap.add_argument("--selector", default="")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="results/bench/modeling")
    ap.add_argument("--timeout", type=float, default=900.0, help="s per object")
    args = ap.parse_args(argv)
    from regrasp_sim.core.objects import list_objects
    objects = list_objects() if args.objects == "all" else args.objects.split(",")
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "ROS_DOMAIN_ID": os.environ.get("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))}
    os.environ.update(env)
    graph = subprocess.Popen([str(_root() / "scripts" / "run_nodes.sh"), "--log-dir", str(out / "logs")],
                             stdout=open(out / "run_nodes.txt", "w"), stderr=subprocess.STDOUT, env=env,
                             start_new_session=True)
    rows = []
    # Stopped with SIGTERM (a timeout, a kill): the graph is stopped too, not left running.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    try:
        for obj in objects:
            row = run_session(obj, out / obj, args.selector, args.seed, args.timeout)
            rows.append(row)
            print(f"{obj:<14} {row.get('status'):<10} coverage {row.get('coverage')} F@5 {row.get('f_score_5mm')} "
                  f"re-grasps {row.get('regrasps')} failures {row.get('grasp_failures')} "
                  f"wall {row.get('wall_time_s')} s", flush=True)
            if graph.poll() is not None:
                print("the node graph stopped; see logs", file=sys.stderr)
                break
    finally:
        try:
            os.killpg(graph.pid, signal.SIGTERM)
            graph.wait(60)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(graph.pid, signal.SIGKILL)
    vals = lambda k: [r[k] for r in rows if isinstance(r.get(k), (int, float))]  # noqa: E731
    med = lambda k: statistics.median(vals(k)) if vals(k) else None  # noqa: E731
    meta = {"selector": args.selector, "seed": args.seed, "objects": objects, "targets": TARGETS,
            "aggregate": {"median_coverage": med("coverage"), "median_f_score": med("f_score_5mm"),
                          "median_wall_time_s": med("wall_time_s"),
                          "mean_regrasps": statistics.mean(vals("regrasps")) if vals("regrasps") else None,
                          "done": sum(r.get("status") == "DONE" for r in rows)}}
    (out / "modeling.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    md = markdown(rows, meta)
    (out / "modeling.md").write_text(md)
    print(md)
    # Each session wrote its report.html (the executive): one index links them.
    from regrasp_executive.core.report import build_index
    reports = [out / r["object"] for r in rows if (out / r["object"] / "report.html").exists()]
    if reports:
        print(f"reports: {build_index(out, reports)}")
    return 0 if meta["aggregate"]["done"] == len(objects) else 1


if __name__ == "__main__":
    sys.exit(main())
