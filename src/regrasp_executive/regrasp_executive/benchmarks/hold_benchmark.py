"""Does the stability model agree with the sim? Predicted hold margin against the sim's hold test.

For each object: grasp candidates on its whole surface (the planner's sampler, the model
seen all round), each scored by the planner's stability model (`core/stability.py`, the
object's true mass as the wrist would measure it, the center of mass bounded from the
hull); a spread of them is then placed in the sim's left hand (`TalosWorld.reset` with that
grasp) and put through the sim's hold test (the arm swung as on a view tour, then gravity
turned through every direction in the hand). Outcome: held (moved less than the test's
3 mm / 3 deg), slipped (moved more, still between the pads) or fell. The confusion table
counts predicted holds (margin >= grasps.min_hold_margin) against held.

    ros2 run regrasp_executive hold_benchmark --objects corpus --per-object 4 --out DIR

Writes DIR/hold_benchmark.json (every trial) and prints the table. Tune on the corpus, not
on the built-in objects (they are the benchmark).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def trials_for(name: str, planner, world, per_object: int, seed: int, min_margin: float,
               mass_scales=(1.0,)) -> list[dict]:
    from regrasp_planner.core.grasps import GraspError, Hull, grasp_candidates
    from regrasp_planner.core.stability import GripModel, com_estimate, hold_margin
    from regrasp_sim.core.objects import load_object

    import dataclasses
    true = load_object(name)
    obj = true
    pts = obj.sample_surface(0.003, seed=seed)
    c = planner.config
    try:
        hull = Hull.of(pts)
        cands = grasp_candidates(pts, planner.grippers, planner.placement, c.max_candidates, seed, c.grasp_samples,
                                 c.approaches, c.friction, hull=hull, max_com_offset=np.inf, min_support=0.0,
                                 weak_fallback=False, depths=c.grasp_depths)
    except GraspError as e:
        return [{"object": name, "error": str(e)}]
    gm = planner.grippers["left"]
    grip = GripModel.of(gm)
    com, com_error = com_estimate(hull, pts)
    scored = []
    for g in cands:
        pose, back = placeable(world, pts, np.asarray(g.pose, float), gm.approach_axis)
        if pose is not None:
            scored.append((hold_margin(pts, pose, gm, g.width, grip, obj.mass, com, com_error), g, pose, back))
    if not scored:
        return [{"object": name, "error": "no candidate the sim's reset can place"}]
    scored.sort(key=lambda hg: hg[0].margin)
    # A spread over the margins (the weakest, the firmest and between), not the best few.
    pick = np.unique(np.round(np.linspace(0, len(scored) - 1, min(per_object, len(scored)))).astype(int))
    out = []
    for k in pick:
        _, g, pose, back = scored[int(k)]
        for scale in mass_scales:
            # The same grasp of a heavier object: the margin scales as 1 / mass, the sim's
            # hold does whatever it does -- the model's boundary is where both are tried.
            obj = dataclasses.replace(true, mass=float(true.mass) * scale)
            h = hold_margin(pts, pose, gm, g.width, grip, obj.mass, com, com_error)
            nominal = h.nominal
            out.append(trial(world, obj, pose, seed, {
                "object": name, "mass_scale": scale, "mass": round(float(obj.mass), 4),
                "margin": round(float(h.margin), 3), "nominal": round(float(nominal), 3), "limits": h.limits,
                "patch": round(float(h.patch), 3), "lever_mm": round(1000 * float(h.lever), 1),
                "width_mm": round(1000 * float(g.width), 1), "backed_off_mm": back,
                "predicted": prediction(h.margin, nominal, min_margin)}))
    return out


def trial(world, obj, pose: np.ndarray, seed: int, row: dict) -> dict:
    """Place the object at `pose` in the left hand and run the sim's hold test."""
    t0 = time.perf_counter()
    try:
        world.reset(obj, "left", hand_in_object=pose, seed=seed)
    except Exception as e:
        why = str(e)
        if "slipped out of" not in why:    # the sim refuses the placement: not a trial of the model
            return {**row, "outcome": "not placed", "why": why}
        # It did not survive the closing and settling under gravity.
        return {**row, "outcome": "slipped" if "while settling" in why else "fell", "why": why,
                "seconds": round(time.perf_counter() - t0, 1)}
    test = world.hold_test("left")
    return {**row, "outcome": test.outcome, "slip_mm": round(1000 * test.slip, 1),
            "turn_deg": round(test.turn, 1), "why": test.why, "seconds": round(time.perf_counter() - t0, 1)}


def placeable(world, pts: np.ndarray, pose: np.ndarray, approach: np.ndarray, most: int = 20):
    """The planned grasp as the sim's reset can place it: moved back along the fingers by
    whole millimetres until no point is in the reset's palm keep-out (a box around the palm
    larger than the palm: the planner's deep grasps reach nearer it). Returns (pose, mm
    backed off), or (None, None) when no such placement is found."""
    for mm in range(most + 1):
        p = pose.copy()
        p[:3, 3] -= p[:3, :3] @ approach * (mm / 1000.0)
        width, why = world.grasp_width(pts, p, world.pad_window)
        if np.isfinite(width):
            return p, mm
        if "palm" not in why:
            return None, None
    return None, None


def prediction(margin: float, nominal: float, min_margin: float) -> str:
    """The planner's reading of a grasp (core/planner.py): unscored when a side's pads touch
    nothing or the object reaches the open pads; otherwise it holds when the margin with the
    center of mass at its estimate reaches min_margin."""
    if margin <= -1.0:
        return "unscored"
    return "hold" if nominal >= min_margin else "slip"


def confusion(rows: list[dict]) -> dict:
    table = {f"predicted {p}": {"held": 0, "slipped": 0, "fell": 0} for p in ("hold", "slip", "unscored")}
    for r in rows:
        if r.get("outcome") in ("held", "slipped", "fell"):
            table[f"predicted {r['predicted']}"][r["outcome"]] += 1
    return table


def render(table: dict) -> str:
    lines = ["| | held | slipped | fell |", "|---|---|---|---|"]
    for k, v in table.items():
        lines.append(f"| {k} | {v['held']} | {v['slipped']} | {v['fell']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    from regrasp_common.core.robot import talos_srdf, talos_urdf
    from regrasp_planner.core.planner import Planner
    from regrasp_sim.core.corpus import expand_object_spec
    from regrasp_sim.core.world import TalosWorld

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--objects", default="corpus", help="corpus, corpus:N, or names (comma-separated)")
    ap.add_argument("--per-object", type=int, default=4, help="candidates tried per object")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mass-scales", default="1,3,6",
                    help="each grasp is tried with the object this many times its mass (comma-separated)")
    ap.add_argument("--every", type=int, default=1, help="every k-th object of the list only")
    ap.add_argument("--out", default="results/hold_benchmark")
    a = ap.parse_args(argv)
    names = expand_object_spec(a.objects)[::max(1, a.every)]
    planner = Planner(talos_urdf(), talos_srdf())
    world = TalosWorld(talos_urdf())
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in names:
        t0 = time.perf_counter()
        got = trials_for(name, planner, world, a.per_object, a.seed, planner.config.min_hold_margin,
                         [float(x) for x in a.mass_scales.split(",")])
        rows += got
        print(f"{name}: " + ", ".join(f"{r.get('margin', '?'):+}->{r.get('outcome', r.get('error'))}"
                                     if "margin" in r else r.get("error", "?") for r in got)
              + f" ({time.perf_counter() - t0:.0f} s)", flush=True)
        table = confusion(rows)
        (out / "hold_benchmark.json").write_text(json.dumps(
            {"objects": names, "seed": a.seed, "mass_scales": a.mass_scales, "min_hold_margin": planner.config.min_hold_margin,
             "confusion": table, "trials": rows}, indent=1))
    print(render(confusion(rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
