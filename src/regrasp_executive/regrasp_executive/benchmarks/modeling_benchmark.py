"""Model objects end to end with the real node graph and tabulate each outcome and its cause.

    modeling_benchmark [--objects all|corpus|corpus:3|mug,box] [--selector paper] [--seed 0] [--out DIR]
    modeling_benchmark --tabulate --out DIR      (rebuild the table and plot of an earlier run)

Starts the graph once with scripts/run_nodes.sh, runs one session per object through
/regrasp/start_modeling, and writes modeling.json, modeling.md and modeling.png
(coverage, Chamfer-L1, F@5 mm, re-grasps, grasp failures, wall time, the failure's
cause, plan_next_grasp call times) in DIR, after every object: an interrupted run
leaves the objects done so far tabulated; and index.html linking each object's session
report (DIR/<object>/report.html).
"""
from __future__ import annotations

import argparse
import ast
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

from regrasp_executive.core.domains import claim

TARGETS = {"coverage": 0.98, "f_score_5mm": 0.95, "wall_time_s": 180.0}
SUMMARY_FIELDS = ("status", "coverage", "chamfer_l1_mm", "f_score_5mm", "regrasps", "grasp_failures",
                  "views_captured", "points", "wall_time_s", "sim_time_s", "update_ratio_final", "detail")


def _root() -> Path:
    env = os.environ.get("REGRASP_ROOT")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for p in here.parents:
        if (p / "scripts" / "run_nodes.sh").exists():
            return p
    raise RuntimeError("cannot find the workspace root (set REGRASP_ROOT)")


def _session_dir_name(obj: str) -> str:
    """A directory name for an object name or mesh path (corpus:3 -> corpus_3)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(obj).stem if "/" in obj else obj)


def run_session(obj: str, out: Path, selector: str, seed: int, timeout: float) -> dict:
    exe = _root() / "install" / "regrasp_executive" / "lib" / "regrasp_executive" / "start_modeling"
    cmd = [str(exe), obj, "--out", str(out), "--seed", str(seed), "--wait", "--timeout", str(timeout),
           "--service-timeout", "120"]
    if selector:
        cmd += ["--selector", selector]
    t0 = time.monotonic()
    progress = out.parent / f"{out.name}.progress.txt"
    with open(progress, "w") as log:
        rc = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT)
    if rc == 3:   # still running after the timeout: stop it, or the next object finds the executive busy
        _cancel_session(out / "summary.json", 120.0)
    return collect_row(obj, out, progress, rc, round(time.monotonic() - t0, 1))


def _cancel_session(summary: Path, wait_s: float) -> None:
    import rclpy
    from std_srvs.srv import Trigger
    rclpy.init()
    node = rclpy.create_node("modeling_benchmark_cancel")
    try:
        client = node.create_client(Trigger, "/regrasp/cancel")
        if client.wait_for_service(timeout_sec=10.0):
            future = client.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
        deadline = time.monotonic() + wait_s
        while not summary.exists() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.5)   # the session saves its partial model, then the summary
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def collect_row(obj: str, out: Path, progress: Path, rc: int | None, bench_wall_s: float | None) -> dict:
    """One table row from what the session left: summary.json, or the refusal start_modeling printed."""
    row = {"object": obj, "exit_code": rc, "bench_wall_s": bench_wall_s, "session_dir": out.name}
    from regrasp_sim.core import corpus
    if corpus.is_corpus_name(obj):
        row["kind"] = corpus.corpus_kind(corpus.corpus_index(obj))
    summary = read_json(out / "summary.json")
    refusal = refusal_message(progress.read_text(errors="replace") if progress.exists() else "")
    if summary is not None:
        row.update({k: summary.get(k) for k in SUMMARY_FIELDS})
        calls = plan_call_times(summary)
        row["plan_calls"] = len(calls)
        row["plan_call_s"] = [round(c, 3) for c in calls]
    else:
        row["status"] = "REFUSED" if refusal is not None else ("TIMEOUT" if rc == 3 else "NO_SUMMARY")
    if refusal is not None:
        row["refusal"] = refusal
    row["within_targets"] = within_targets(row)
    row["cause"] = failure_cause(summary, refusal, rc)
    return row


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def refusal_message(progress: str) -> str | None:
    """The executive's answer when start_modeling's request was rejected (None if accepted)."""
    for line in progress.splitlines():
        if line.startswith("accepted=False"):
            m = re.search(r"message=(.*)$", line)
            if not m:
                return ""
            try:
                return str(ast.literal_eval(m.group(1)))
            except (ValueError, SyntaxError):
                return m.group(1)
    return None


def within_targets(row: dict) -> bool:
    return (row.get("status") == "DONE" and (row.get("coverage") or 0.0) >= TARGETS["coverage"]
            and (row.get("f_score_5mm") or 0.0) >= TARGETS["f_score_5mm"])


def failure_cause(summary: dict | None, refusal: str | None = None, exit_code: int | None = None) -> str:
    """A failure's cause in a word (or a few), from what the session recorded; "" when the
    session ended DONE within the targets.

    Read from summary.json's status, detail (the reason the executive gave for its last
    state), re-grasp count, coverage and F-score; a request the executive rejected has
    no summary, only its message."""
    if refusal is not None:
        return f"refused: {refusal}" if refusal else "refused"
    if summary is None:
        return "timeout" if exit_code == 3 else "no summary"
    status, detail = summary.get("status"), str(summary.get("detail") or "")
    if status == "DONE":
        if (summary.get("coverage") or 0.0) < TARGETS["coverage"]:
            return "stopped short"
        if (summary.get("f_score_5mm") or 0.0) < TARGETS["f_score_5mm"]:
            return "inaccurate"
        return ""
    if status == "GAVE_UP":
        if detail.startswith("re-grasp limit"):
            return "re-grasp limit"
        if detail.startswith("no grasp candidate left"):
            return "no second grasp" if not summary.get("regrasps") else "no next grasp"
        if detail.startswith("every handover candidate failed"):
            return "handovers failed"
        return "gave up"
    if detail.startswith("object lost:"):
        if "moved in the" in detail:
            return "moved at handover"
        return "dropped"
    reset = re.match(r"fault: (?:sim )?reset: (.*)", detail, re.S)
    if reset:
        why = reset.group(1)
        if "slipped" in why:
            return "slipped at reset"
        if "node(s) gone" in why or "timed out" in why or "not available" in why:
            return "fault"
        return f"refused: {why}"
    if "reachable views" in detail:
        return "no views"
    if "cancel" in detail:
        return "timeout" if exit_code == 3 else "cancelled"
    if detail.startswith("internal error"):
        return "internal error"
    return "fault"


def plan_call_times(summary: dict) -> list[float]:
    """Seconds of each plan_next_grasp call: the time the session spent in PLAN_NEXT_GRASP
    (one planner call and its service round trip) until its next state, from the
    recorded transitions."""
    tr = summary.get("transitions") or []
    return [float(b["t"]) - float(a["t"]) for a, b in zip(tr[:-1], tr[1:]) if a.get("to") == "PLAN_NEXT_GRASP"]


_PLANNER_LOG = re.compile(r"plan_next_grasp: .*\(([0-9.]+) s\)\s*$")


def planner_log_times(log: Path) -> list[float]:
    """The planner node's own timing of each call (its log, all sessions of the run)."""
    try:
        return [float(m.group(1)) for m in map(_PLANNER_LOG.search, log.read_text(errors="replace").splitlines()) if m]
    except OSError:
        return []


def _short(text: str, n: int = 70) -> str:
    text = " ".join(text.split()).replace("|", "/")
    return text if len(text) <= n else text[:n - 1] + "…"


def markdown(rows: list[dict], meta: dict) -> str:
    f = lambda v, fmt: "–" if v is None else format(v, fmt)  # noqa: E731
    lines = [f"# End-to-end modeling benchmark ({meta['selector'] or 'default'} selector, seed {meta['seed']})", "",
             f"{len(rows)} of {len(meta['objects'])} objects run"
             + (f" (node parameters overridden: `{meta['ros_args']}`)" if meta.get("ros_args") else "") + ".", "",
             "| object | status | coverage | Chamfer-L1 (mm) | F@5mm | re-grasps | grasp failures | views | wall (s) "
             "| cause |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cause = _short(r.get("cause") or "") or ("–" if r.get("within_targets") else "")
        name = f"{r['object']} ({r['kind']})" if r.get("kind") else r["object"]
        lines.append(f"| {name} | {r.get('status')} | {f(r.get('coverage'), '.3f')} | "
                     f"{f(r.get('chamfer_l1_mm'), '.2f')} | {f(r.get('f_score_5mm'), '.3f')} | "
                     f"{r.get('regrasps', '–')} | {r.get('grasp_failures', '–')} | {r.get('views_captured', '–')} | "
                     f"{f(r.get('wall_time_s'), '.1f')} | {cause} |")
    agg = meta["aggregate"]
    lines += ["", f"Median coverage {f(agg['median_coverage'], '.3f')}, median F@5mm {f(agg['median_f_score'], '.3f')}, "
                  f"median wall time {f(agg['median_wall_time_s'], '.1f')} s; "
                  f"{agg['done']}/{len(rows)} DONE, {agg['within_targets']}/{len(rows)} within the targets. "
                  f"Targets: coverage ≥ {TARGETS['coverage']}, "
                  f"F@5mm ≥ {TARGETS['f_score_5mm']}, wall ≤ {TARGETS['wall_time_s']:.0f} s per object."]
    if agg["causes"]:
        lines += ["", "Causes: " + ", ".join(f"{k} {v}" for k, v in agg["causes"].items()) + "."]
    pc = agg["plan_next_grasp"]
    if pc["calls"]:
        lines += ["", f"plan_next_grasp: {pc['calls']} calls, median {pc['median_s']:.2f} s, max {pc['max_s']:.2f} s "
                      "(time in PLAN_NEXT_GRASP, with the service round trip)"
                  + (f"; the planner's own timing median {pc['planner_median_s']:.2f} s, max "
                     f"{pc['planner_max_s']:.2f} s over {pc['planner_calls']} calls" if pc.get("planner_calls") else "")
                  + "."]
    return "\n".join(lines) + "\n"


def aggregate(rows: list[dict], planner_times: list[float]) -> dict:
    vals = lambda k: [r[k] for r in rows if isinstance(r.get(k), (int, float))]  # noqa: E731
    med = lambda k: statistics.median(vals(k)) if vals(k) else None  # noqa: E731
    causes: dict[str, int] = {}
    for r in rows:
        if r.get("cause"):
            key = r["cause"].split(":")[0]
            causes[key] = causes.get(key, 0) + 1
    calls = [c for r in rows for c in r.get("plan_call_s") or []]
    plan = {"calls": len(calls), "median_s": statistics.median(calls) if calls else None,
            "max_s": max(calls) if calls else None}
    if planner_times:
        plan.update({"planner_calls": len(planner_times), "planner_median_s": statistics.median(planner_times),
                     "planner_max_s": max(planner_times)})
    return {"median_coverage": med("coverage"), "median_f_score": med("f_score_5mm"),
            "median_wall_time_s": med("wall_time_s"),
            "mean_regrasps": statistics.mean(vals("regrasps")) if vals("regrasps") else None,
            "done": sum(r.get("status") == "DONE" for r in rows),
            "within_targets": sum(bool(r.get("within_targets")) for r in rows),
            "causes": dict(sorted(causes.items(), key=lambda kv: -kv[1])), "plan_next_grasp": plan}


def plot(rows: list[dict], meta: dict, path: Path) -> None:
    """Per object: coverage and F@5mm against their targets, colored by cause; and the causes' counts."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    names = [r["object"] for r in rows]
    causes = sorted({(r.get("cause") or "within targets").split(":")[0] for r in rows})
    # tab10 without its green, which the eye takes for "within targets"
    palette = [plt.get_cmap("tab10")(k) for k in (0, 1, 3, 4, 5, 6, 7, 8, 9)]
    failures = [c for c in causes if c != "within targets"]
    color = {c: palette[i % len(palette)] for i, c in enumerate(failures)}
    color["within targets"] = "#2e8b57"
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(max(8.0, 0.28 * len(rows) + 5), 4.8),
                                  gridspec_kw={"width_ratios": [max(len(rows), 3), 6]})
    x = np.arange(len(rows))
    cov = [r.get("coverage") or 0.0 for r in rows]
    fsc = [r.get("f_score_5mm") or 0.0 for r in rows]
    cols = [color[(r.get("cause") or "within targets").split(":")[0]] for r in rows]
    ax.bar(x, cov, 0.8, color=cols)
    ax.plot(x, fsc, "k.", label="F@5mm")
    ax.axhline(TARGETS["coverage"], color="k", lw=0.8, ls="--", label=f"coverage target {TARGETS['coverage']}")
    ax.axhline(TARGETS["f_score_5mm"], color="gray", lw=0.8, ls=":", label=f"F@5mm target {TARGETS['f_score_5mm']}")
    ax.set_xticks(x, names, rotation=90, fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("coverage (bars), F@5mm (dots)")
    ax.legend(loc="lower left", fontsize=7)
    ax.set_title(f"modeling benchmark, seed {meta['seed']}: {meta['aggregate']['within_targets']}/{len(rows)} "
                 "within the targets", fontsize=9)
    counts = [sum((r.get("cause") or "within targets").split(":")[0] == c for r in rows) for c in causes]
    ax2.barh(np.arange(len(causes)), counts, color=[color[c] for c in causes])
    ax2.set_yticks(np.arange(len(causes)), causes, fontsize=8)
    ax2.invert_yaxis()
    ax2.set_xlabel("objects")
    ax2.set_title("outcome / cause", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_outputs(out: Path, rows: list[dict], meta: dict) -> str:
    """modeling.json, modeling.md and modeling.png for the rows so far (atomic JSON)."""
    meta["aggregate"] = aggregate(rows, planner_log_times(out / "logs" / "planner_node.log"))
    tmp = out / "modeling.json.tmp"
    tmp.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    tmp.replace(out / "modeling.json")
    md = markdown(rows, meta)
    (out / "modeling.md").write_text(md)
    if rows:
        try:
            plot(rows, meta, out / "modeling.png")
        except Exception as e:  # the table must not be lost to a plotting problem
            print(f"plot failed: {type(e).__name__}: {e}", file=sys.stderr)
    return md


def tabulate(out: Path) -> int:
    """Rebuild the rows (cause, call times) of an earlier run from its session directories."""
    old = read_json(out / "modeling.json")
    if old is None:
        print(f"no modeling.json in {out}", file=sys.stderr)
        return 2
    rows = [collect_row(r["object"], out / r.get("session_dir", _session_dir_name(r["object"])),
                        out / f"{r.get('session_dir', _session_dir_name(r['object']))}.progress.txt",
                        r.get("exit_code"), r.get("bench_wall_s")) for r in old["rows"]]
    print(write_outputs(out, rows, old["meta"]))
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default="all",
                    help="'all' (the nine built-ins), 'corpus' (the development corpus), 'corpus:N', "
                         "built-in names or mesh paths, comma-separated")
    ap.add_argument("--selector", default="")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="results/bench/modeling")
    ap.add_argument("--timeout", type=float, default=900.0, help="s per object")
    ap.add_argument("--tabulate", action="store_true",
                    help="only rebuild modeling.json/.md/.png from the sessions of an earlier run in --out")
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    if args.tabulate:
        return tabulate(out)
    from regrasp_sim.core.corpus import expand_object_spec
    from regrasp_sim.core.objects import ObjectError
    try:
        objects = expand_object_spec(args.objects)
    except ObjectError as e:
        print(f"modeling_benchmark: {e}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    if "ROS_DOMAIN_ID" not in os.environ:
        # Held until this process ends; run_nodes.sh sees it was claimed for it.
        domain = claim()
        os.environ["ROS_DOMAIN_ID"] = str(domain.domain)
    env = dict(os.environ)
    graph = subprocess.Popen([str(_root() / "scripts" / "run_nodes.sh"), "--log-dir", str(out / "logs")],
                             stdout=open(out / "run_nodes.txt", "w"), stderr=subprocess.STDOUT, env=env,
                             start_new_session=True)
    rows = []
    # Parameter overrides the nodes ran with (run_nodes.sh passes REGRASP_ROS_ARGS to every node).
    meta = {"selector": args.selector, "seed": args.seed, "objects": objects, "targets": TARGETS,
            "ros_args": os.environ.get("REGRASP_ROS_ARGS", "")}
    # Stopped with SIGTERM (a timeout, a kill): the graph is stopped too, not left running.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    try:
        for obj in objects:
            row = run_session(obj, out / _session_dir_name(obj), args.selector, args.seed, args.timeout)
            rows.append(row)
            print(f"{obj:<14} {row.get('status'):<10} coverage {row.get('coverage')} F@5 {row.get('f_score_5mm')} "
                  f"re-grasps {row.get('regrasps')} failures {row.get('grasp_failures')} "
                  f"wall {row.get('wall_time_s')} s  {row.get('cause') or ''}", flush=True)
            write_outputs(out, rows, meta)
            if graph.poll() is not None:
                print("the node graph stopped; see logs", file=sys.stderr)
                break
    finally:
        try:
            os.killpg(graph.pid, signal.SIGTERM)
            graph.wait(60)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(graph.pid, signal.SIGKILL)
    print(write_outputs(out, rows, meta))
    # Each session wrote its report.html (the executive): one index links them.
    from regrasp_executive.core.report import build_index
    reports = [out / r["object"] for r in rows if (out / r["object"] / "report.html").exists()]
    if reports:
        print(f"reports: {build_index(out, reports)}")
    return 0 if meta["aggregate"]["done"] == len(objects) else 1


if __name__ == "__main__":
    sys.exit(main())
