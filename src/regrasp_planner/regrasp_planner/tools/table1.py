"""Table I of the paper: re-grasps of the `paper` heuristic vs the known-shape optimum.

For each built-in object:
- the known-shape observation graph: grasp candidates on the true surface, edges by
  handover IK + collisions, each node's reachable views (view IK + collisions) and
  what they observe (ray casting the true mesh past the holding hand);
- for `--starts` start nodes: the BFS optimum (Algorithm 4) and an on-line run of
  the selector (Algorithm 1): candidates recomputed on the hull of what has been
  observed so far, finish when the update ratio falls below r (Algorithm 3); a
  chosen grasp that finds nothing between the fingers on the true object is a
  grasp failure and the next alternative is tried.

Usage: table1 --objects all --starts 5 --out DIR   (no ROS needed)
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from ..core import finish
from ..core.grasps import Hull, grasp_candidates
from ..core.optimum import bfs_optimum, dilate, neighbor_lists, simulate_observation
from ..core.planner import Planner, PlannerConfig
from ..core.selectors import HeldGrasp
from ..core.visibility import OcclusionScene


def voxel_keys(points: np.ndarray, size: float) -> set:
    if len(points) == 0:
        return set()
    return set(map(tuple, np.floor(points / size).astype(np.int64)))


class ObjectBench:
    """Ground truth of one object and the simulated observation of a node."""

    def __init__(self, planner: Planner, obj, spacing: float, thr: float, seed: int):
        self.planner, self.obj, self.thr = planner, obj, thr
        from regrasp_perception.core.evaluation import sample_surface
        # Outer surface only: faces buried inside other parts (a wing through a fuselage)
        # are no surface any view could see.
        self.samples = sample_surface(obj.vertices, obj.faces, spacing, seed, outer_only=True)
        self.nbrs = neighbor_lists(self.samples, thr)
        self.V, self.F = np.asarray(obj.vertices, float), np.asarray(obj.faces, np.int64)
        self.true_hull = Hull.of(self.V)
        self.center = 0.5 * (self.V.min(0) + self.V.max(0))
        self._mesh_scene = OcclusionScene([(self.V, self.F)])

    def observe(self, grasp: HeldGrasp, cams: list[np.ndarray]) -> np.ndarray:
        gm = self.planner.grippers[grasp.arm]
        pieces = gm.pieces(gm.position_for_width(grasp.width))
        return simulate_observation(self.V, self.F, self.samples, pieces, grasp.pose, cams)

    def grasp_holds(self, grasp: HeldGrasp) -> bool:
        """Simulated grasp-failure detection: is there true object between the pads?"""
        gm = self.planner.grippers[grasp.arm]
        c = grasp.pose[:3, :3] @ gm.grasp_center_for_width(grasp.width) + grasp.pose[:3, 3]
        u = grasp.pose[:3, :3] @ gm.closing_axis
        half = gm.max_width / 2
        hits = []
        for s in (1.0, -1.0):
            o = c + s * u * half
            t = self._mesh_scene.scene.cast_rays(self._mesh_scene._o3d.core.Tensor(
                np.r_[o, -s * u][None].astype(np.float32)))["t_hit"].numpy()[0]
            hits.append(t)
        return bool(np.isfinite(hits[0]) and np.isfinite(hits[1]) and hits[0] + hits[1] < 2 * half)


def known_shape_candidates(planner: Planner, samples: np.ndarray, seed: int) -> list:
    """The paper's candidates for the known-shape graph: antipodal grasps with the contacts
    at the pads, rims and edges included. The on-line planner's stable grasps (contacts deep
    in the hand, broad contact under every fingertip) crowd each other on the true object:
    two of them rarely fit on it together, and the graph was left almost without edges
    (mug 2 instead of 98, banana and toy airplane none)."""
    c = planner.config
    return grasp_candidates(samples, planner.grippers, planner.placement, c.max_candidates, seed, c.grasp_samples,
                            c.approaches, c.friction, max_com_offset=c.max_com_offset, depths=(0.0,),
                            min_support=0.0)


def run_object(planner: Planner, name: str, starts: int, seed: int, update_ratio: float,
               spacing: float, thr: float, voxel: float, max_regrasps: int, log=print,
               graph_dir: Path | None = None, others: tuple[str, ...] = ()) -> dict:
    """The optimum and the `paper` selector per start; `others` are further selectors run
    on line from the same starts (keys prefixed with their names)."""
    from regrasp_sim.core.objects import load_object
    obj = load_object(name)
    bench = ObjectBench(planner, obj, spacing, thr, seed)
    q_rest = planner.rest_configuration()
    # --- known-shape graph -------------------------------------------------------------
    t0 = time.perf_counter()
    cands = known_shape_candidates(planner, bench.samples, seed)
    t_cand = time.perf_counter() - t0
    nodes = planner.builder.nodes_from(cands)
    graph = planner.builder.build(nodes, bench.true_hull.points, bench.true_hull.centroid, seed=seed)
    t_graph = time.perf_counter() - t0
    # --- views and observations per node ------------------------------------------------
    observed, n_views, view_times = {}, {}, []
    for n in graph.nodes:
        g = HeldGrasp(n.pose, n.arm, n.width)
        nv = planner.views.plan(n.arm, n.pose, n.width, bench.center, q_rest, bench.true_hull.points,
                                seed=seed)
        view_times.append(nv.seconds)
        n_views[n.index] = nv.count
        cams = [v.camera_in_object[:3, 3] for v in nv.reachable]
        observed[n.index] = dilate(bench.observe(g, cams), bench.nbrs) if cams else np.zeros(len(bench.samples), bool)
    if graph_dir is not None:
        graph_dir.mkdir(parents=True, exist_ok=True)
        graph.to_json(str(graph_dir / f"{name}.json"), n_views)
        graph.to_dot(str(graph_dir / f"{name}.dot"))
    # --- starts: nodes that can hand over and see something --------------------------------
    rng = np.random.default_rng(seed)
    ok = [n.index for n in graph.nodes if graph.degree(n.index) > 0 and n_views[n.index] > 0]
    chosen = [int(i) for i in rng.permutation(ok)[:starts]] if ok else []
    rows = []
    for s in chosen:
        opt = bfs_optimum(graph, observed, s)
        on = run_online(planner, bench, graph.nodes[s], seed + s, update_ratio, voxel, max_regrasps, q_rest)
        comp = graph.component(s)
        coverable = np.zeros(len(bench.samples), bool)
        for i in comp:
            coverable |= observed[i]
        cov_vis = float((on["observed"] & coverable).sum() / max(coverable.sum(), 1))
        # Also: the fewest re-grasps that reach at least the heuristic's final coverage.
        opt_eq = bfs_optimum(graph, observed, s, target=cov_vis)
        rows.append({"start": s, "start_arm": graph.nodes[s].arm,
                     "optimum_regrasps": opt.regrasps, "optimum_path": opt.path,
                     "optimum_coverage_of_coverable": opt.coverage,
                     "optimum_regrasps_at_paper_coverage": opt_eq.regrasps,
                     "never_visible": opt.never_visible, "samples": opt.total_samples,
                     "paper_regrasps": on["regrasps"], "paper_status": on["status"],
                     "paper_grasp_failures": on["failures"],
                     "paper_coverage": on["coverage"], "paper_coverage_of_coverable": cov_vis,
                     "paper_seconds": on["seconds"], "paper_update_ratios": on["ratios"]})
        for sel in others:
            o = run_online(planner, bench, graph.nodes[s], seed + s, update_ratio, voxel, max_regrasps, q_rest,
                           selector=sel)
            rows[-1].update({f"{sel}_regrasps": o["regrasps"], f"{sel}_status": o["status"],
                             f"{sel}_grasp_failures": o["failures"], f"{sel}_coverage": o["coverage"],
                             f"{sel}_coverage_of_coverable":
                                 float((o["observed"] & coverable).sum() / max(coverable.sum(), 1)),
                             f"{sel}_seconds": o["seconds"]})
            log(f"  {name} start {s}: {sel} {o['regrasps']} ({o['status']}), coverage {o['coverage'] * 100:.1f}%")
        log(f"  {name} start {s}: optimum {opt.regrasps} (at equal coverage {opt_eq.regrasps}), paper {on['regrasps']} ({on['status']}), "
            f"coverage {on['coverage'] * 100:.1f}% (of coverable {cov_vis * 100:.1f}%)")
    opt_vals = [r["optimum_regrasps"] for r in rows if r["optimum_regrasps"] is not None]
    pap_vals = [r["paper_regrasps"] for r in rows]
    eq_vals = [r["optimum_regrasps_at_paper_coverage"] for r in rows
               if r["optimum_regrasps_at_paper_coverage"] is not None]
    extra = {}
    for sel in others:
        extra[f"{sel}_mean"] = float(np.mean([r[f"{sel}_regrasps"] for r in rows])) if rows else None
        extra[f"{sel}_coverage_mean"] = float(np.mean([r[f"{sel}_coverage"] for r in rows])) if rows else None
        extra[f"{sel}_coverage_of_coverable_mean"] = (
            float(np.mean([r[f"{sel}_coverage_of_coverable"] for r in rows])) if rows else None)
    return {
        **extra,
        "object": name, "starts": len(rows), "graph_nodes": len(graph.nodes), "graph_edges": len(graph.edges),
        "candidates": len(cands), "candidate_seconds": t_cand, "graph_build_seconds": t_graph,
        "view_seconds_per_node_median": float(np.median(view_times)) if view_times else None,
        "view_seconds_per_node_max": float(np.max(view_times)) if view_times else None,
        "reachable_views_median": float(np.median(list(n_views.values()))) if n_views else None,
        "optimum_mean": float(np.mean(opt_vals)) if opt_vals else None,
        "optimum_at_paper_coverage_mean": float(np.mean(eq_vals)) if eq_vals else None,
        "paper_mean": float(np.mean(pap_vals)) if pap_vals else None,
        "paper_coverage_mean": float(np.mean([r["paper_coverage"] for r in rows])) if rows else None,
        "paper_coverage_of_coverable_mean": float(np.mean([r["paper_coverage_of_coverable"] for r in rows]))
        if rows else None,
        "rows": rows,
    }


def run_online(planner: Planner, bench: ObjectBench, start, seed: int, update_ratio: float, voxel: float,
               max_regrasps: int, q: np.ndarray, selector: str = "paper") -> dict:
    """Algorithm 1 in simulation with the robot's on-line knowledge only."""
    t0 = time.perf_counter()
    held = HeldGrasp(start.pose, start.arm, start.width)
    history = [held]
    P = np.zeros((0, 3))
    vox_P: set = set()
    seen_all = np.zeros(len(bench.samples), bool)
    regrasps, failures, ratios = 0, 0, []
    status = "DONE"
    rule = finish.rule_for(selector)
    while True:
        model = P if len(P) >= planner.config.min_model_points else None
        nv = planner.plan_views(held, q, model, seed=seed)
        cams = [v.camera_in_object[:3, 3] for v in nv.reachable]
        seen = bench.observe(held, cams) if cams else np.zeros(len(bench.samples), bool)
        Pi = bench.samples[seen & ~seen_all]
        new = voxel_keys(bench.samples[seen], voxel) - vox_P
        u = len(new) / max(len(vox_P) + len(new), 1)
        ratios.append(u)
        seen_all |= seen
        vox_P |= new
        P = bench.samples[seen_all]
        # The executive's finish rule (core/finish.py): Algorithm 3 for the paper's selector.
        if rule == "update_ratio" and finish.measured(u, update_ratio, regrasps).finished:
            break
        if regrasps >= max_regrasps:
            if not finish.without_regrasp(u, update_ratio, regrasps, "the re-grasp limit").finished:
                status = "MAX_REGRASPS"
            break
        res = planner.plan_next_grasp(P, held, history, selector, seed + regrasps, q)
        if res.success and rule == "prediction" and finish.predicted(
                u, update_ratio, regrasps, [p.predicted_update_ratio for p in res.plans]).finished:
            break
        nxt = None
        for p in res.plans if res.success else []:
            cand = HeldGrasp(p.node.pose, p.node.arm, p.node.width, p.node.grasp_id)
            if bench.grasp_holds(cand):
                nxt = cand
                break
            failures += 1
        if nxt is None:
            if not finish.without_regrasp(u, update_ratio, regrasps, "no re-grasp").finished:
                status = "GAVE_UP"
            break
        held = nxt
        history.append(held)
        regrasps += 1
    covered = dilate(seen_all, bench.nbrs)
    return {"regrasps": regrasps, "status": status, "failures": failures, "ratios": ratios,
            "coverage": float(covered.mean()), "observed": covered, "seconds": time.perf_counter() - t0}


# -- outputs ----------------------------------------------------------------------------------
def write_markdown(results: list[dict], path: Path, others: tuple[str, ...] = ()) -> str:
    names = [r["object"] for r in results]

    def fmt(v, pct=False):
        if v is None:
            return "–"
        return f"{v * 100:.1f}%" if pct else f"{v:.2f}"

    opt = [r["optimum_mean"] for r in results]
    pap = [r["paper_mean"] for r in results]
    cov = [r["paper_coverage_mean"] for r in results]
    covv = [r["paper_coverage_of_coverable_mean"] for r in results]

    def avg(xs):
        xs = [x for x in xs if x is not None]
        return float(np.mean(xs)) if xs else None

    lines = ["# Table I: number of re-grasps and acquired 3-D shape ratio", "",
             "| method | " + " | ".join(names) + " | average |",
             "|---" * (len(names) + 2) + "|",
             "| breadth first search (optimum) | " + " | ".join(fmt(x) for x in opt) + f" | {fmt(avg(opt))} |",
             "| optimum reaching the heuristic's coverage | "
             + " | ".join(fmt(r["optimum_at_paper_coverage_mean"]) for r in results)
             + f" | {fmt(avg([r['optimum_at_paper_coverage_mean'] for r in results]))} |",
             "| heuristic (paper, Algorithm 2) | " + " | ".join(fmt(x) for x in pap) + f" | {fmt(avg(pap))} |",
             "| shape ratio (heuristic) | " + " | ".join(fmt(x, True) for x in cov) + f" | {fmt(avg(cov), True)} |",
             "| shape ratio of the coverable part | " + " | ".join(fmt(x, True) for x in covv)
             + f" | {fmt(avg(covv), True)} |"]
    for sel in others:
        m = [r.get(f"{sel}_mean") for r in results]
        c = [r.get(f"{sel}_coverage_mean") for r in results]
        cv = [r.get(f"{sel}_coverage_of_coverable_mean") for r in results]
        lines += [f"| selector `{sel}` (on line) | " + " | ".join(fmt(x) for x in m) + f" | {fmt(avg(m))} |",
                  f"| shape ratio (`{sel}`) | " + " | ".join(fmt(x, True) for x in c) + f" | {fmt(avg(c), True)} |",
                  f"| shape ratio of the coverable part (`{sel}`) | " + " | ".join(fmt(x, True) for x in cv)
                  + f" | {fmt(avg(cv), True)} |"]
    lines += [
          "| never-visible samples (of all) | "
          + " | ".join(f"{r['rows'][0]['never_visible']}/{r['rows'][0]['samples']}" if r["rows"] else "–"
                       for r in results) + " | |",
          "| graph nodes / edges | " + " | ".join(f"{r['graph_nodes']}/{r['graph_edges']}" for r in results)
          + " | |",
          "| graph build (s) | " + " | ".join(f"{r['graph_build_seconds']:.1f}" for r in results) + " | |",
          "| view planning per node, median (s) | "
          + " | ".join(fmt(r["view_seconds_per_node_median"]) for r in results) + " | |",
          ""]
    gap = [p - o for p, o in zip(pap, opt) if p is not None and o is not None]
    if gap:
        lines.append(f"Gap heuristic - optimum: {np.mean(gap):+.2f} re-grasps on average "
                     f"(paper: +1.66, shape ratio 98.7%).")
    eq = [r["optimum_at_paper_coverage_mean"] for r in results]
    gap2 = [p - o for p, o in zip(pap, eq) if p is not None and o is not None]
    if gap2:
        lines.append(f"Gap heuristic - optimum at the heuristic's coverage: {np.mean(gap2):+.2f} re-grasps.")
    lines.append("Optimum: BFS until every sample some node can see is observed within thr "
                 "(never-visible samples excluded; means over the starts where a sequence exists "
                 "within 8 re-grasps); heuristic: on line, finish by update ratio.")
    lines.append(f"Starts per object: {', '.join(str(r['starts']) for r in results)}.")
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return text


def write_plot(results: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [r["object"] for r in results]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(names)), 4.6))
    ax.bar(x - 0.27, [r["optimum_mean"] or 0 for r in results], 0.27, label="optimum (BFS, all coverable)")
    ax.bar(x, [r["optimum_at_paper_coverage_mean"] or 0 for r in results], 0.27,
           label="optimum at the heuristic's coverage")
    ax.bar(x + 0.27, [r["paper_mean"] or 0 for r in results], 0.27, label="paper heuristic (on line)")
    ax.set_xticks(x, names, rotation=30, ha="right")
    ax.set_ylabel("re-grasps (mean over starts)")
    ax2 = ax.twinx()
    ax2.plot(x, [100 * (r["paper_coverage_mean"] or 0) for r in results], "k.-", label="shape ratio")
    ax2.set_ylim(0, 105)
    ax2.set_ylabel("shape ratio of the heuristic (%)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.28), ncol=3, fontsize=8)
    ax.set_title("Table I: re-grasps, optimum vs paper heuristic")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", default="all",
                    help="'all' (the nine built-ins), 'corpus' (the development corpus), 'corpus:N' or "
                         "built-in names, comma-separated")
    ap.add_argument("--starts", type=int, default=5, help="start grasps per object (paper: 5-7)")
    ap.add_argument("--out", default="results/table1", help="output directory")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--update-ratio", type=float, default=0.05, help="finish threshold r (Algorithm 3)")
    ap.add_argument("--thr", type=float, default=0.005, help="coverage distance threshold (m)")
    ap.add_argument("--spacing", type=float, default=0.004, help="true-surface sample spacing (m)")
    ap.add_argument("--voxel", type=float, default=0.005, help="voxel size of the update ratio (m)")
    ap.add_argument("--max-regrasps", type=int, default=8)
    ap.add_argument("--max-candidates", type=int, default=40)
    ap.add_argument("--selectors", default="paper",
                    help="comma-separated selectors run on line from the same starts; 'paper' is always run "
                         "(e.g. paper,view_aware)")
    args, _ros = ap.parse_known_args(argv)
    from regrasp_sim.core.corpus import expand_object_spec
    from regrasp_sim.core.objects import ObjectError
    from regrasp_sim.core.robot_description import talos_srdf, talos_urdf
    try:
        names = expand_object_spec(args.objects)
    except ObjectError as e:
        print(f"table1: {e}", file=sys.stderr)
        return 2
    from ..core.selectors import selector_names
    others = tuple(s.strip() for s in args.selectors.split(",") if s.strip() and s.strip() != "paper")
    bad = [s for s in others if s not in selector_names()]
    if bad:
        print(f"unknown selector(s) {bad}; known: {', '.join(selector_names())}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    planner = Planner(talos_urdf(), talos_srdf(), PlannerConfig(max_candidates=args.max_candidates))
    results = []
    t0 = time.perf_counter()
    for name in names:
        print(f"{name}: building the known-shape graph ...", flush=True)
        r = run_object(planner, name, args.starts, args.seed, args.update_ratio, args.spacing, args.thr,
                       args.voxel, args.max_regrasps, graph_dir=out / "graphs", others=others)
        print(f"{name}: {r['graph_nodes']} nodes / {r['graph_edges']} edges in {r['graph_build_seconds']:.1f} s, "
              f"views {r['view_seconds_per_node_median']:.3f} s/node; optimum {r['optimum_mean']}, "
              f"paper {r['paper_mean']}", flush=True)
        results.append(r)
    summary = {"args": vars(args), "seconds": time.perf_counter() - t0, "objects": results}
    opt = [r["optimum_mean"] for r in results if r["optimum_mean"] is not None and r["paper_mean"] is not None]
    pap = [r["paper_mean"] for r in results if r["optimum_mean"] is not None and r["paper_mean"] is not None]
    if opt:
        summary["gap_mean"] = float(np.mean(pap) - np.mean(opt))
    (out / "table1.json").write_text(json.dumps(summary, indent=1))
    print(write_markdown(results, out / "table1.md", others))
    write_plot(results, out / "table1.png")
    print(f"wrote {out / 'table1.json'}, {out / 'table1.md'}, {out / 'table1.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
