"""Perception benchmark: speed, registration accuracy and model accuracy on sim captures.

    ros2 run regrasp_executive perception_benchmark --out results/bench

It lives beside the session benchmarks because its captures need the sim and the
planner's view tour as well as perception (perception itself imports neither).

The sim (default sensor noise on) holds the built-in box; its joint encoders carry a
bias large enough to misplace the object by about 5 mm through kinematics. The same
views are modeled three ways -- kinematic only, Open3D colored ICP, the paper's ICP --
and scored against ground truth (evaluation only):

* per-view time (crop + self filter + registration + merge) at 320x240: target median <= 60 ms;
* registration residual: RMS distance between where each view's object points were put
  and where the first view's placement implies they belong (the first view defines the
  object frame, so a rigid offset of the whole model is not a registration error) --
  target <= 1 mm after colored ICP; the absolute error vs the true hand frame is
  reported beside it;
* box side lengths (target within 2 mm) and point-to-true-surface RMS (target <= 1.5 mm)
  after one rigid alignment of the model to the true box.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from regrasp_common.core import metrics as ev
from regrasp_common.core.transforms import invert, transform_points
from regrasp_perception.core.model_builder import ModelBuilder, PerceptionConfig

from .sim_views import capture_views

METHODS = ("kinematic", "colored_icp", "paper_icp")


def run_method(session, method: str, samples_obj: np.ndarray) -> dict:
    cfg = PerceptionConfig()
    cfg.registration.method = method
    mb = ModelBuilder(session.urdf, cfg)
    mb.reset(session.arm, np.eye(4))
    T_obj_mesh = invert(session.hand_in_mesh)
    times, cpu, resid, absolute, accepted, methods = [], [], [], [], [], []
    stages: dict = {}
    E0 = None
    for v in session.views:
        r = mb.add_view(v.points, v.colors, "rgbd_optical_frame", v.joint_names, v.measured, v.camera_pose_measured)
        accepted.append(bool(r.accepted))
        methods.append(r.registration if r.accepted else "rejected")
        if not r.accepted:
            continue
        times.append(r.timings["total"])
        cpu.append(r.timings["cpu_total"])
        for k, t in r.timings.items():
            if k not in ("total", "cpu_total"):
                stages.setdefault(k, []).append(t)
        T_true = T_obj_mesh @ invert(v.T_base_object_true) @ v.T_base_camera_true
        E = r.camera_in_object @ invert(T_true)      # true object-frame point -> where it was put
        # The view's own object points (ground truth picks them), at their true place.
        p_true = transform_points(T_true, v.points)
        on = ev.point_to_mesh_distance(p_true, transform_points(T_obj_mesh, session.vertices), session.faces) < 0.005
        p_true = p_true[on]
        absolute.append(_rms(transform_points(E, p_true) - p_true))
        if E0 is None:
            E0 = E
        else:
            resid.append(_rms(transform_points(E, p_true) - transform_points(E0, p_true)))
    p, c, n = mb.model_arrays()
    out = {"method": method, "views": len(session.views), "accepted": int(sum(accepted)),
           "registration_used": methods,
           "time_per_view_ms": {"median": _ms(np.median(times)), "max": _ms(np.max(times)),
                                "all": [_ms(t) for t in times]},
           "cpu_time_per_view_ms": {"median": _ms(np.median(cpu)), "all": [_ms(t) for t in cpu]},
           # Wall time of each stage (crop, self_filter, prepare, registration, merge): medians.
           "stage_time_ms": {k: _ms(np.median(v)) for k, v in stages.items()},
           "first_view_ms": _ms(times[0]) if times else None,
           "residual_mm": {"median": _mm(np.median(resid)) if resid else None,
                           "max": _mm(np.max(resid)) if resid else None, "all": [_mm(x) for x in resid]},
           "absolute_error_mm": {"median": _mm(np.median(absolute)), "all": [_mm(x) for x in absolute]},
           "model_points": int(len(p))}
    # Model accuracy in the object frame as defined (true mesh via the initial grasp) ...
    m_raw = ev.evaluate(p, session.vertices, session.faces, tau=0.005, T_object_mesh=T_obj_mesh)
    out["metrics_object_frame"] = m_raw.as_dict()
    # ... and after one rigid alignment to the true surface (internal consistency).
    vo = transform_points(T_obj_mesh, session.vertices)
    A = ev.align_to_mesh(p, vo, session.faces)
    pa = transform_points(A, p)
    out["metrics_aligned"] = ev.evaluate(pa, vo, session.faces, tau=0.005).as_dict()
    d = ev.point_to_mesh_distance(pa, vo, session.faces)
    out["surface_rms_mm"] = _mm(np.sqrt(np.mean(d ** 2)))
    # Robot remnants (points the self filter missed) are far from the object: report
    # their share and the RMS of the object points without them.
    out["outliers_over_5mm"] = round(float(np.mean(d > 0.005)), 4)
    out["surface_rms_inliers_mm"] = _mm(np.sqrt(np.mean(d[d <= 0.005] ** 2)))
    if session.object_name == "box":
        half = 0.5 * (session.vertices.max(0) - session.vertices.min(0))
        pb = transform_points(invert(T_obj_mesh), pa)         # box (mesh) axes
        sides = ev.box_side_lengths(pb, half)
        out["box_sides_mm"] = {"measured": [_mm(x) if np.isfinite(x) else None for x in sides],
                               "true": [_mm(x) for x in 2 * half],
                               "abs_error": [_mm(abs(x - t)) if np.isfinite(x) else None
                                             for x, t in zip(sides, 2 * half)]}
    return out


def _rms(d: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def _ms(x) -> float:
    return round(float(x) * 1000.0, 2)


def _mm(x) -> float:
    return round(float(x) * 1000.0, 3)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="results/bench", help="directory for perception_benchmark.json")
    ap.add_argument("--object", default="box")
    ap.add_argument("--arm", default="left")
    ap.add_argument("--views", type=int, default=8)
    ap.add_argument("--seed", type=int, default=3, help="sim seed (3: a box grasp that slips < 3 deg over the tour)")
    ap.add_argument("--bias-std", type=float, default=0.005,
                    help="joint-encoder bias std (rad); 5 mrad misplaces the object by ~5 mm")
    ap.add_argument("--methods", default=",".join(METHODS))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    session = capture_views(args.object, args.arm, seed=args.seed, n_views=args.views, bias_std=args.bias_std)
    capture_s = time.perf_counter() - t0
    samples = ev.sample_surface(transform_points(invert(session.hand_in_mesh), session.vertices), session.faces,
                                0.004, seed=0)
    import os
    result = {"load_average_1min": round(os.getloadavg()[0], 2), "object": args.object, "arm": args.arm, "seed": args.seed, "bias_std_rad": args.bias_std,
              "resolution": [320, 240], "views_captured": len(session.views), "capture_s": round(capture_s, 2),
              "targets": {"time_per_view_ms_median": 60, "colored_icp_residual_mm": 1.0, "box_side_error_mm": 2.0,
                          "surface_rms_mm": 1.5},
              "methods": {}}
    for m in args.methods.split(","):
        result["methods"][m] = run_method(session, m.strip(), samples)
        r = result["methods"][m]
        print(f"{m:12s} accepted {r['accepted']}/{r['views']}  time median {r['time_per_view_ms']['median']:.1f} ms "
              f"(cpu {r['cpu_time_per_view_ms']['median']:.1f} ms)  "
              f"residual median {r['residual_mm']['median']} mm  absolute error "
              f"{r['absolute_error_mm']['median']} mm  surface RMS {r['surface_rms_mm']} mm "
              f"(inliers {r['surface_rms_inliers_mm']} mm, {100 * r['outliers_over_5mm']:.1f} % over 5 mm)  "
              f"coverage {r['metrics_object_frame']['coverage']:.3f}"
              + (f"  box sides err {r['box_sides_mm']['abs_error']} mm" if "box_sides_mm" in r else "")
              + "\n             stages (median ms): " + " ".join(f"{k} {v}" for k, v in r["stage_time_ms"].items())
              + f"  first view {r['first_view_ms']} ms")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "perception_benchmark.json").write_text(json.dumps(result, indent=2))
    print(f"wrote {out / 'perception_benchmark.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
