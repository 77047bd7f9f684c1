"""Table I of the paper: re-grasps of the next-grasp selectors against the known-shape optimum.

For each object, one known-shape dual-arm observation graph: grasp candidates on the
true surface (both arms), edges by handover IK + collisions, each node's reachable
views (view IK + collisions) and what they observe (ray casting the true mesh past
the holding hand). From `--starts` start nodes chosen by seed:
- every selector walks that graph (Algorithm 1 on the graph): it observes from the
  node it holds, finishes when the update ratio of the voxel-filtered cloud falls
  below r (Algorithm 3), and otherwise ranks the node's neighbors knowing only what
  it has observed so far (the partial cloud, its hull, the nodes' grasps and
  reachable views; never the true surface);
- the breadth-first search (Algorithm 4) searches the same graph for the fewest
  re-grasps reaching (a) every sample some node can see and (b) the coverage the
  selector reached. The selector's own walk is one of the walks the search
  considers, so (b) never exceeds the selector's re-grasps.
A second table runs the selectors on line from the first `--online-starts` starts, as
the robot does: candidates recomputed on the hull of the partial cloud (grasps that
are not nodes of the known-shape graph), a chosen grasp that finds nothing between
the fingers on the true object is a grasp failure and the next alternative is tried.

Usage: table1 --objects all --starts 7 --selectors paper,view_aware --out DIR   (no ROS needed)
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from ..core import finish
from ..core.grasps import GraspError, Hull, grasp_candidates
from ..core.graph import ObservationGraph
from ..core.optimum import bfs_optimum, dilate, neighbor_lists, simulate_observation
from ..core.planner import Planner, PlannerConfig
from ..core.selectors import HeldGrasp, SelectionContext, make_selector, selector_names
from ..core.view_sphere import NodeViews
from ..core.visibility import OcclusionScene

PAPER = {"optimum": 1.11, "heuristic": 2.77, "gap": 1.66, "shape_ratio": 0.987}


def parse_objects(spec: str) -> list[str]:
    """Object names from `--objects`: 'all' (the built-in objects), 'corpus', 'corpus:N' or a
    comma-separated list. Raises ValueError naming the unknown ones."""
    from regrasp_sim.core.corpus import expand_object_spec
    from regrasp_sim.core.objects import ObjectError
    try:
        return expand_object_spec(spec)
    except ObjectError as e:
        raise ValueError(str(e)) from e


def parse_selectors(spec: str) -> list[str]:
    """Selector names from `--selectors`: 'all' (every registered one) or a comma-separated list."""
    known = selector_names()
    names = known if spec.strip() == "all" else list(dict.fromkeys(s.strip() for s in spec.split(",") if s.strip()))
    bad = [s for s in names if s not in known]
    if bad or not names:
        raise ValueError(f"unknown selector(s) {bad}; known: {', '.join(known)}")
    return names


class ObjectBench:
    """Ground truth of one object and the simulated observation of a node."""

    def __init__(self, planner: Planner, obj, spacing: float, thr: float, seed: int):
        self.planner, self.obj, self.thr = planner, obj, thr
        from regrasp_common.core.metrics import sample_surface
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


# The known-shape graph's grasps keep their contact line within this distance (m) of the
# centroid, the candidates' own default (grasps.grasp_candidates): the true shape is known
# here, no stability model is asked, and grasps far off the center could not carry the
# object through a tour.
KNOWN_SHAPE_COM_OFFSET = 0.035


def known_shape_candidates(planner: Planner, samples: np.ndarray, seed: int) -> list:
    """The paper's candidates for the known-shape graph: antipodal grasps with the contacts
    at the pads, rims and edges included. The on-line planner's stable grasps (contacts deep
    in the hand, broad contact under every fingertip) crowd each other on the true object:
    two of them rarely fit on it together, and the graph was left almost without edges
    (mug 2 instead of 98, banana and toy airplane none)."""
    c = planner.config
    return grasp_candidates(samples, planner.grippers, planner.placement, c.max_candidates, seed, c.grasp_samples,
                            c.approaches, c.friction, max_com_offset=KNOWN_SHAPE_COM_OFFSET, depths=(0.0,),
                            min_support=0.0)


@dataclasses.dataclass
class KnownShapeGraph:
    """The known-shape observation graph of one object and what each node observes."""

    graph: ObservationGraph
    views: dict[int, NodeViews]        # reachable views per node (rest posture)
    seen: dict[int, np.ndarray]        # samples a node's views see (the raw partial cloud)
    observed: dict[int, np.ndarray]    # the same within thr (Algorithm 4's test)
    candidates: int
    candidate_seconds: float
    graph_seconds: float
    view_seconds: list[float]


def build_known_graph(planner: Planner, bench: ObjectBench, seed: int) -> KnownShapeGraph:
    t0 = time.perf_counter()
    cands = known_shape_candidates(planner, bench.samples, seed)
    t_cand = time.perf_counter() - t0
    nodes = planner.builder.nodes_from(cands)
    graph = planner.builder.build(nodes, bench.true_hull.points, bench.true_hull.centroid, seed=seed)
    t_graph = time.perf_counter() - t0
    q_rest = planner.rest_configuration()
    views, seen, observed, times = {}, {}, {}, []
    for n in graph.nodes:
        nv = planner.views.plan(n.arm, n.pose, n.width, bench.center, q_rest, bench.true_hull.points, seed=seed)
        times.append(nv.seconds)
        views[n.index] = nv
        cams = [v.camera_in_object[:3, 3] for v in nv.reachable]
        seen[n.index] = (bench.observe(HeldGrasp(n.pose, n.arm, n.width), cams) if cams
                         else np.zeros(len(bench.samples), bool))
        observed[n.index] = dilate(seen[n.index], bench.nbrs)
    return KnownShapeGraph(graph, views, seen, observed, len(cands), t_cand, t_graph, times)


def walk_graph(planner: Planner, bench: ObjectBench, kg: KnownShapeGraph, start: int, selector: str,
               seed: int, update_ratio: float, voxel: float, max_regrasps: int,
               finish_by_prediction: bool = True) -> dict:
    """Algorithm 1 of the paper on the known-shape graph: observe from the node held,
    finish by Algorithm 3, else hand over to the selector's first choice among its neighbors.

    The selector knows only what has been observed: the partial cloud (the true-surface
    samples seen so far), its convex hull, and the graph's nodes (grasps, arms, reachable
    views); which samples a candidate's views would see is ray cast against that hull
    and the candidate's hand, never the true surface. The update ratio is perception's
    (`voxel_map.update_ratio`) on voxel-filtered clouds, with exact voxels: simulated
    samples carry no registration noise. With `finish_by_prediction` (the executive's
    default) a selector that predicts the next update ratio (view_aware) also finishes
    when its best candidate would add less than r, as the executive does."""
    from regrasp_common.core.voxel_map import VoxelMap, update_ratio as algorithm3_ratio
    t0 = time.perf_counter()
    g = kg.graph
    sel = make_selector(selector)
    rng = np.random.default_rng(seed)
    node = start
    path = [start]
    history = [HeldGrasp(g.nodes[start].pose, g.nodes[start].arm, g.nodes[start].width)]
    P = VoxelMap(voxel)
    seen_all = np.zeros(len(bench.samples), bool)
    ratios, status = [], "DONE"
    while True:
        Pi = VoxelMap(voxel)
        pts = bench.samples[kg.seen[node]]
        Pi.insert(pts, np.zeros_like(pts))
        u, _ = algorithm3_ratio(P, Pi, radius_voxels=0)
        ratios.append(float(u))
        P.merge(Pi)
        seen_all |= kg.seen[node]
        if u < update_ratio:
            break
        if len(path) - 1 >= max_regrasps:
            status = "MAX_REGRASPS"
            break
        ranked = sel.rank(_walk_context(planner, kg, node, history, rng, bench.samples[seen_all]))
        if not ranked:
            status = "GAVE_UP"
            break
        pred = float(getattr(sel, "predicted_update_ratio", -1.0))
        if finish_by_prediction and len(path) > 1 and 0.0 <= pred < update_ratio:
            status = "DONE_PREDICTED"
            break
        node = int(ranked[0])
        n = g.nodes[node]
        path.append(node)
        history.append(HeldGrasp(n.pose, n.arm, n.width))
    covered = dilate(seen_all, bench.nbrs)
    return {"regrasps": len(path) - 1, "path": path, "status": status, "update_ratios": ratios,
            "observed": covered, "coverage": float(covered.mean()), "seconds": time.perf_counter() - t0}


def _walk_context(planner: Planner, kg: KnownShapeGraph, node: int, history: list[HeldGrasp],
                  rng: np.random.Generator, cloud: np.ndarray) -> SelectionContext:
    """What a selector may use at `node` of the known-shape graph, from the partial cloud only."""
    try:
        hull = Hull.of(cloud)
    except GraspError:
        hull = None     # too little seen for a hull: view-aware scoring falls back to the paper's order
    nodes = kg.graph.nodes

    def views_see(i: int, targets: np.ndarray) -> np.ndarray:
        cams = [v.camera_in_object[:3, 3] for v in kg.views[i].reachable]
        if not cams or hull is None:
            return np.zeros(len(targets), bool)
        gm = planner.grippers[nodes[i].arm]
        return simulate_observation(hull.points, hull.faces, targets, gm.pieces(gm.position_for_width(nodes[i].width)),
                                    nodes[i].pose, cams)

    return SelectionContext(kg.graph, node, history, rng, planner.placement, node_views=lambda i: kg.views[i],
                            model_points=cloud, hull=hull, observed_points=cloud, views_see=views_see)


def choose_starts(kg: KnownShapeGraph, starts: int, seed: int) -> list[int]:
    """`starts` nodes by seed among those that can hand over and see something."""
    ok = [n.index for n in kg.graph.nodes if kg.graph.degree(n.index) > 0 and kg.seen[n.index].any()]
    rng = np.random.default_rng(seed)
    return [int(i) for i in rng.permutation(ok)[:starts]] if ok else []


def _mean(xs) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else None


def run_object(planner: Planner, name: str, starts: int, seed: int, update_ratio: float,
               spacing: float, thr: float, voxel: float, max_regrasps: int, log=print,
               graph_dir: Path | None = None, selectors: tuple[str, ...] = ("paper",),
               online_starts: int = 0, finish_by_prediction: bool = True) -> dict:
    """Table I's row of one object: the graph, per start the optimum (a) and each selector's
    walk with the optimum (b) at its coverage; then the on-line runs of the first
    `online_starts` starts."""
    from regrasp_sim.core.objects import load_object
    obj = load_object(name)
    bench = ObjectBench(planner, obj, spacing, thr, seed)
    kg = build_known_graph(planner, bench, seed)
    graph = kg.graph
    if graph_dir is not None:
        graph_dir.mkdir(parents=True, exist_ok=True)
        graph.to_json(str(graph_dir / f"{name}.json"), {i: v.count for i, v in kg.views.items()})
        graph.to_dot(str(graph_dir / f"{name}.dot"))
    chosen = choose_starts(kg, starts, seed)
    depth = max(max_regrasps, 8)
    rows = []
    for s in chosen:
        coverable = np.zeros(len(bench.samples), bool)
        for i in graph.component(s):
            coverable |= kg.observed[i]
        opt = bfs_optimum(graph, kg.observed, s, max_depth=depth)
        row = {"start": s, "start_arm": graph.nodes[s].arm, "optimum_regrasps": opt.regrasps,
               "optimum_path": opt.path, "optimum_exhaustive": opt.exhaustive,
               "never_visible": opt.never_visible, "samples": opt.total_samples,
               "coverable": float(coverable.mean()), "selectors": {}}
        msg = [f"optimum {opt.regrasps}"]
        for sel in selectors:
            w = walk_graph(planner, bench, kg, s, sel, seed + s, update_ratio, voxel, max_regrasps,
                           finish_by_prediction)
            reached = int((w["observed"] & coverable).sum())
            b = bfs_optimum(graph, kg.observed, s, max_depth=max(depth, w["regrasps"]), min_samples=reached)
            row["selectors"][sel] = {
                "regrasps": w["regrasps"], "path": w["path"], "status": w["status"],
                "update_ratios": w["update_ratios"], "coverage": w["coverage"],
                "coverage_of_coverable": reached / max(int(coverable.sum()), 1),
                "optimum_regrasps": b.regrasps, "optimum_path": b.path, "optimum_exhaustive": b.exhaustive,
                "gap": None if b.regrasps is None else w["regrasps"] - b.regrasps, "seconds": w["seconds"]}
            msg.append(f"{sel} {w['regrasps']} ({w['status']}, {w['coverage'] * 100:.1f}%, optimum there {b.regrasps})")
        rows.append(row)
        log(f"  {name} start {s}: " + "; ".join(msg))
    per_sel = {}
    for sel in selectors:
        rs = [r["selectors"][sel] for r in rows]
        gaps = [x["gap"] for x in rs if x["gap"] is not None]
        per_sel[sel] = {"mean": _mean([x["regrasps"] for x in rs]),
                        "optimum_mean": _mean([x["optimum_regrasps"] for x in rs]),
                        "gap_mean": _mean(gaps), "gap_min": min(gaps) if gaps else None,
                        "coverage_mean": _mean([x["coverage"] for x in rs]),
                        "coverage_of_coverable_mean": _mean([x["coverage_of_coverable"] for x in rs])}
    online = run_online_table(planner, bench, kg, chosen[:online_starts], selectors, seed, update_ratio, voxel,
                              max_regrasps, log) if online_starts > 0 else None
    return {
        "object": name, "starts": len(rows), "graph_nodes": len(graph.nodes), "graph_edges": len(graph.edges),
        "candidates": kg.candidates, "candidate_seconds": kg.candidate_seconds,
        "graph_build_seconds": kg.graph_seconds,
        "view_seconds_per_node_median": float(np.median(kg.view_seconds)) if kg.view_seconds else None,
        "view_seconds_per_node_max": float(np.max(kg.view_seconds)) if kg.view_seconds else None,
        "reachable_views_median": float(np.median([v.count for v in kg.views.values()])) if kg.views else None,
        "optimum_mean": _mean([r["optimum_regrasps"] for r in rows]),
        "coverable_mean": _mean([r["coverable"] for r in rows]),
        "selectors": per_sel, "rows": rows, "online": online,
    }


def run_online_table(planner: Planner, bench: ObjectBench, kg: KnownShapeGraph, starts: list[int],
                     selectors, seed: int, update_ratio: float, voxel: float, max_regrasps: int, log=print) -> dict:
    """The second table: each selector on line (candidates on the partial cloud's hull, grasps
    checked against the true surface) from the known-shape graph's start nodes. The optimum
    at the coverage reached is the graph's and bounds nothing here: the on-line grasps are
    not its nodes."""
    q_rest = planner.rest_configuration()
    rows = []
    for s in starts:
        coverable = np.zeros(len(bench.samples), bool)
        for i in kg.graph.component(s):
            coverable |= kg.observed[i]
        row = {"start": s, "selectors": {}}
        for sel in selectors:
            on = run_online(planner, bench, kg.graph.nodes[s], seed + s, update_ratio, voxel, max_regrasps, q_rest,
                            selector=sel)
            reached = int((on["observed"] & coverable).sum())
            b = bfs_optimum(kg.graph, kg.observed, s, max_depth=max(max_regrasps, 8), min_samples=reached)
            row["selectors"][sel] = {"regrasps": on["regrasps"], "status": on["status"],
                                     "grasp_failures": on["failures"], "coverage": on["coverage"],
                                     "update_ratios": on["ratios"], "graph_optimum_regrasps": b.regrasps,
                                     "seconds": on["seconds"]}
            log(f"  on line, start {s}: {sel} {on['regrasps']} ({on['status']}, {on['failures']} grasp failures), "
                f"coverage {on['coverage'] * 100:.1f}%")
        rows.append(row)
    per_sel = {sel: {"mean": _mean([r["selectors"][sel]["regrasps"] for r in rows]),
                     "coverage_mean": _mean([r["selectors"][sel]["coverage"] for r in rows]),
                     "grasp_failures": int(sum(r["selectors"][sel]["grasp_failures"] for r in rows)),
                     "graph_optimum_mean": _mean([r["selectors"][sel]["graph_optimum_regrasps"] for r in rows])}
               for sel in selectors}
    return {"starts": len(rows), "selectors": per_sel, "rows": rows}


def run_online(planner: Planner, bench: ObjectBench, start, seed: int, update_ratio: float, voxel: float,
               max_regrasps: int, q: np.ndarray, selector: str = "paper") -> dict:
    """Algorithm 1 in simulation with the robot's on-line knowledge only."""
    from regrasp_common.core.voxel_map import VoxelMap, update_ratio as algorithm3_ratio
    t0 = time.perf_counter()
    held = HeldGrasp(start.pose, start.arm, start.width)
    history = [held]
    P = np.zeros((0, 3))
    vox_P = VoxelMap(voxel)
    seen_all = np.zeros(len(bench.samples), bool)
    regrasps, failures, ratios = 0, 0, []
    status = "DONE"
    rule = finish.rule_for(selector)
    while True:
        model = P if len(P) >= planner.config.min_model_points else None
        nv = planner.plan_views(held, q, model, seed=seed)
        cams = [v.camera_in_object[:3, 3] for v in nv.reachable]
        seen = bench.observe(held, cams) if cams else np.zeros(len(bench.samples), bool)
        vox_Pi = VoxelMap(voxel)
        vox_Pi.insert(bench.samples[seen], np.zeros((int(seen.sum()), 3)))
        u, _ = algorithm3_ratio(vox_P, vox_Pi, radius_voxels=0)
        ratios.append(u)
        seen_all |= seen
        vox_P.merge(vox_Pi)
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
def _fmt(v, pct: bool = False) -> str:
    if v is None:
        return "–"
    return f"{v * 100:.1f}%" if pct else f"{v:.2f}"


def _signed(v) -> str:
    if v is None:
        return "–"
    return f"{v:+d}" if isinstance(v, int) else f"{v:+.2f}"


def summarize(results: list[dict], selectors) -> dict:
    """Averages over the objects, and each selector's gap to the optimum at its coverage."""
    out = {"optimum_mean": _mean([r["optimum_mean"] for r in results]), "selectors": {}}
    for sel in selectors:
        gaps = [x["selectors"][sel]["gap"] for r in results for x in r["rows"]
                if x["selectors"][sel]["gap"] is not None]
        out["selectors"][sel] = {
            "mean": _mean([r["selectors"][sel]["mean"] for r in results]),
            "optimum_mean": _mean([r["selectors"][sel]["optimum_mean"] for r in results]),
            "gap_mean": _mean([r["selectors"][sel]["gap_mean"] for r in results]),
            "gap_min": min(gaps) if gaps else None,
            "starts_with_gap": len(gaps),
            "gap_to_full_optimum": (None if out["optimum_mean"] is None or
                                    _mean([r["selectors"][sel]["mean"] for r in results]) is None else
                                    _mean([r["selectors"][sel]["mean"] for r in results]) - out["optimum_mean"]),
            "coverage_mean": _mean([r["selectors"][sel]["coverage_mean"] for r in results]),
            "coverage_of_coverable_mean": _mean([r["selectors"][sel]["coverage_of_coverable_mean"] for r in results])}
    return out


def write_markdown(results: list[dict], path: Path, selectors, summary: dict | None = None) -> str:
    summary = summary or summarize(results, selectors)
    head = ["object", "nodes", "edges", "optimum (every coverable sample)"]
    for sel in selectors:
        head += [f"`{sel}`", f"optimum at `{sel}`'s coverage", f"gap `{sel}` (min)", f"shape ratio `{sel}`"]
    head += ["coverable"]
    lines = ["# Table I: number of re-grasps and acquired 3-D shape ratio (one known-shape graph per object)", "",
             "| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for r in results:
        cells = [r["object"], str(r["graph_nodes"]), str(r["graph_edges"]), _fmt(r["optimum_mean"])]
        for sel in selectors:
            x = r["selectors"][sel]
            cells += [_fmt(x["mean"]), _fmt(x["optimum_mean"]),
                      f"{_signed(x['gap_mean'])} ({_signed(x['gap_min'])})",
                      _fmt(x["coverage_mean"], True)]
        cells.append(_fmt(r["coverable_mean"], True))
        lines.append("| " + " | ".join(cells) + " |")
    cells = ["**average**", "", "", f"**{_fmt(summary['optimum_mean'])}**"]
    for sel in selectors:
        x = summary["selectors"][sel]
        cells += [f"**{_fmt(x['mean'])}**", f"**{_fmt(x['optimum_mean'])}**",
                  f"{_signed(x['gap_mean'])} ({_signed(x['gap_min'])})",
                  _fmt(x["coverage_mean"], True)]
    cells.append(_fmt(_mean([r["coverable_mean"] for r in results]), True))
    lines += ["| " + " | ".join(cells) + " |", ""]
    for sel in selectors:
        x = summary["selectors"][sel]
        if x["mean"] is None:
            continue
        lines.append(f"`{sel}`: {_fmt(x['mean'])} re-grasps at {_fmt(x['coverage_mean'], True)} shape ratio; "
                     f"{x['gap_to_full_optimum']:+.2f} against the optimum over every coverable sample, "
                     f"{_signed(x['gap_mean'])} against the optimum at its own coverage (smallest over "
                     f"{x['starts_with_gap']} starts: {_signed(x['gap_min'])}).")
    lines += [f"Paper: optimum {PAPER['optimum']:.2f}, heuristic {PAPER['heuristic']:.2f}, gap "
              f"+{PAPER['gap']:.2f} at {PAPER['shape_ratio'] * 100:.1f}% shape ratio.",
              "Re-grasps: means over the starts. Optimum: breadth-first search on the graph until every sample "
              "some node can see is observed within thr (never-visible samples excluded), or until the coverage "
              "the selector reached; gap = selector − optimum at its coverage, per start (≥ 0: the selector's "
              "walk is one the search considers). Selectors walk the same graph knowing only what they have "
              "observed and finish by the update ratio. Shape ratio: share of the true surface observed within "
              "thr; coverable: share some node of the start's component can see.",
              f"Starts per object: {', '.join(str(r['starts']) for r in results)}.", ""]
    if any(r.get("online") for r in results):
        on = [r for r in results if r.get("online")]
        head = ["object", "starts"]
        for sel in selectors:
            head += [f"`{sel}` on line", f"shape ratio `{sel}`", f"grasp failures `{sel}`",
                     f"graph optimum at `{sel}`'s coverage"]
        lines += ["## On-line variant (not Table I's protocol)", "",
                  "Each selector run as the robot runs it, from the first starts above: candidates recomputed on "
                  "the hull of the partial cloud (grasps that are not nodes of the known-shape graph), a chosen "
                  "grasp with nothing between the fingers on the true object is a grasp failure and the next "
                  "alternative is tried. The graph's optimum at the coverage reached is shown for reference "
                  "and bounds nothing here.", "",
                  "| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
        for r in on:
            cells = [r["object"], str(r["online"]["starts"])]
            for sel in selectors:
                x = r["online"]["selectors"][sel]
                cells += [_fmt(x["mean"]), _fmt(x["coverage_mean"], True), str(x["grasp_failures"]),
                          _fmt(x["graph_optimum_mean"])]
            lines.append("| " + " | ".join(cells) + " |")
        cells = ["**average**", ""]
        for sel in selectors:
            cells += [f"**{_fmt(_mean([r['online']['selectors'][sel]['mean'] for r in on]))}**",
                      _fmt(_mean([r["online"]["selectors"][sel]["coverage_mean"] for r in on]), True),
                      str(sum(r["online"]["selectors"][sel]["grasp_failures"] for r in on)),
                      _fmt(_mean([r["online"]["selectors"][sel]["graph_optimum_mean"] for r in on]))]
        lines += ["| " + " | ".join(cells) + " |", ""]
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return text


def write_plot(results: list[dict], path: Path, selectors) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [r["object"] for r in results]
    x = np.arange(len(names))
    k = 1 + 2 * len(selectors)
    w = 0.8 / k
    fig, ax = plt.subplots(figsize=(max(7, 1.3 * len(names)), 4.8))
    ax.bar(x - 0.4 + w / 2, [r["optimum_mean"] or 0 for r in results], w, color="0.3",
           label="optimum (every coverable sample)")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, sel in enumerate(selectors):
        c = colors[j % len(colors)]
        off = -0.4 + w / 2 + w * (1 + 2 * j)
        ax.bar(x + off, [r["selectors"][sel]["optimum_mean"] or 0 for r in results], w, color=c, alpha=0.4,
               hatch="//", label=f"optimum at {sel}'s coverage")
        ax.bar(x + off + w, [r["selectors"][sel]["mean"] or 0 for r in results], w, color=c, label=sel)
    ax.set_xticks(x, names, rotation=30, ha="right")
    ax.set_ylabel("re-grasps (mean over starts)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=min(k, 3), fontsize=8)
    ax.set_title("Table I: re-grasps on the known-shape observation graph")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", default="all", help="'all' (the nine built-ins), 'corpus' (the development corpus), 'corpus:N' or "
                         "built-in names, comma-separated")
    ap.add_argument("--starts", type=int, default=7, help="start nodes per object, chosen by seed (paper: 5-7)")
    ap.add_argument("--out", default="results/table1", help="output directory")
    ap.add_argument("--seed", type=int, default=0, help="seed of the surface samples, candidates and starts")
    ap.add_argument("--update-ratio", type=float, default=0.05, help="finish threshold r (Algorithm 3)")
    ap.add_argument("--thr", type=float, default=0.005, help="coverage distance threshold (m, Algorithm 4)")
    ap.add_argument("--spacing", type=float, default=0.004, help="true-surface sample spacing (m)")
    ap.add_argument("--voxel", type=float, default=0.005, help="voxel size of the update ratio (m)")
    ap.add_argument("--max-regrasps", type=int, default=8, help="a walk stops after this many re-grasps")
    ap.add_argument("--max-candidates", type=int, default=40, help="grasp candidates of the known-shape graph")
    ap.add_argument("--selectors", default="all",
                    help="comma-separated selectors walking the graph from the same starts, or 'all' (every "
                         f"registered one: {', '.join(selector_names())})")
    ap.add_argument("--online-starts", type=int, default=2,
                    help="the on-line variant (second table) from the first N starts (0: not run)")
    ap.add_argument("--finish-by-prediction", action=argparse.BooleanOptionalAction, default=True,
                    help="a selector predicting the next update ratio may finish when its best candidate "
                         "would add less than r (the executive's default)")
    args, _ros = ap.parse_known_args(argv)
    try:
        names = parse_objects(args.objects)
        selectors = tuple(parse_selectors(args.selectors))
        if args.starts < 1 or args.online_starts < 0 or args.max_regrasps < 1:
            raise ValueError("--starts and --max-regrasps must be >= 1, --online-starts >= 0")
        if not 0.0 < args.update_ratio < 1.0:
            raise ValueError(f"--update-ratio {args.update_ratio} must lie in (0, 1)")
    except ValueError as e:
        print(f"table1: {e}", file=sys.stderr)
        return 2
    from regrasp_common.core.robot import talos_srdf, talos_urdf
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    planner = Planner(talos_urdf(), talos_srdf(), PlannerConfig(max_candidates=args.max_candidates))
    results = []
    t0 = time.perf_counter()
    for name in names:
        t1 = time.perf_counter()
        print(f"{name}: building the known-shape graph ...", flush=True)
        r = run_object(planner, name, args.starts, args.seed, args.update_ratio, args.spacing, args.thr,
                       args.voxel, args.max_regrasps, graph_dir=out / "graphs", selectors=selectors,
                       online_starts=args.online_starts, finish_by_prediction=args.finish_by_prediction,
                       log=lambda m: print(m, flush=True))
        r["seconds"] = time.perf_counter() - t1
        print(f"{name}: {r['graph_nodes']} nodes / {r['graph_edges']} edges in {r['graph_build_seconds']:.1f} s; "
              f"optimum {_fmt(r['optimum_mean'])}, "
              + ", ".join(f"{s} {_fmt(r['selectors'][s]['mean'])}" for s in selectors)
              + f" ({r['seconds']:.0f} s)", flush=True)
        results.append(r)
    summary = summarize(results, selectors)
    data = {"args": vars(args), "seconds": time.perf_counter() - t0, "paper": PAPER, "summary": summary,
            "objects": results}
    (out / "table1.json").write_text(json.dumps(data, indent=1))
    print(write_markdown(results, out / "table1.md", selectors, summary))
    write_plot(results, out / "table1.png", selectors)
    print(f"wrote {out / 'table1.json'}, {out / 'table1.md'}, {out / 'table1.png'} ({data['seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
