"""Sim benchmark: real-time factor holding still and moving, capture time per resolution.

    sim_benchmark --out results/bench [--repeats 5] [--object mug]

Targets (issue 3): real-time factor >= 5 at rest; capture (render + cloud) <= 30 ms at
320x240.  Medians over repeated runs, fixed seeds; ROS-free (the core only).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

TARGET_RTF_REST = 5.0
TARGET_CAPTURE_MS_320 = 30.0


def arm_motion(world, arm: str, duration: float = 2.0):
    """A 2 s swing of shoulder, elbow and wrist around the presentation posture."""
    from regrasp_common.core import robot as rd
    from regrasp_sim.core.world import JOINT_NAMES
    names = list(rd.ARM_JOINTS[arm])
    q0 = world.true_positions()[[JOINT_NAMES.index(n) for n in names]]
    delta = np.array([0.35, -0.25, 0.4, 0.35, 0.6, -0.4, 0.3])
    lo = world.lower[[JOINT_NAMES.index(n) for n in names]]
    hi = world.upper[[JOINT_NAMES.index(n) for n in names]]
    times = [duration * 0.25, duration * 0.5, duration * 0.75, duration]
    pts = [np.clip(q0 + f * delta, lo, hi).tolist() for f in (0.5, 1.0, 0.5, 0.0)]
    return names, times, pts


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from regrasp_sim.core.world import TalosWorld

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="results/bench", help="directory for sim_benchmark.json")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--object", default="mug")
    p.add_argument("--arm", default="left")
    args = p.parse_args(argv)

    world = TalosWorld()
    try:
        world.reset(args.object, args.arm, seed=0)
        rest, moving, slips = [], [], []
        for _ in range(args.repeats):
            t = time.perf_counter()
            world.step_for(2.0)
            rest.append(2.0 / (time.perf_counter() - t))
        for _ in range(args.repeats):
            names, times, pts = arm_motion(world, args.arm)
            hand = world.frame_pose(f"gripper_{args.arm}_base_link")
            rel0 = np.linalg.inv(hand) @ world.object_pose()
            t0, wall = world.time, time.perf_counter()
            f = world.run_trajectory(names, times, pts, abort_on_collision=False)
            moving.append((world.time - t0) / (time.perf_counter() - wall))
            hand = world.frame_pose(f"gripper_{args.arm}_base_link")
            rel = np.linalg.inv(hand) @ world.object_pose()
            slips.append(float(np.linalg.norm(rel[:3, 3] - rel0[:3, 3])) * 1000)
            del f
        capture_ms = {}
        for w, h in ((320, 240), (640, 480)):
            world.capture(width=w, height=h)   # warm-up (renderer creation)
            ts, cpu, render, npts = [], [], [], []
            for _ in range(max(args.repeats * 2, 5)):
                t, c = time.perf_counter(), time.process_time()
                cap = world.capture(width=w, height=h)
                ts.append((time.perf_counter() - t) * 1000)
                cpu.append((time.process_time() - c) * 1000)   # this process only: robust to a loaded machine
                npts.append(len(cap.points))
                t = time.perf_counter()
                world.render(w, h)
                render.append((time.perf_counter() - t) * 1000)
            capture_ms[f"{w}x{h}"] = {"median_ms": statistics.median(ts), "min_ms": min(ts),
                                      "cpu_median_ms": statistics.median(cpu),
                                      "render_only_median_ms": statistics.median(render),
                                      "points": int(statistics.median(npts))}
    finally:
        world.close()

    result = {
        "object": args.object, "arm": args.arm, "repeats": args.repeats,
        "timestep": world.model.opt.timestep,
        "rtf_rest_median": statistics.median(rest), "rtf_rest_all": rest,
        "rtf_moving_median": statistics.median(moving), "rtf_moving_all": moving,
        "slip_mm_per_2s_motion_median": statistics.median(slips), "slip_mm_all": slips,
        "capture": capture_ms,
        "targets": {"rtf_rest_min": TARGET_RTF_REST, "capture_ms_320x240_max": TARGET_CAPTURE_MS_320},
        "meets_targets": bool(statistics.median(rest) >= TARGET_RTF_REST
                              and capture_ms["320x240"]["median_ms"] <= TARGET_CAPTURE_MS_320),
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "load_avg_1min": os.getloadavg()[0],
                    "mujoco_gl": os.environ.get("MUJOCO_GL", "")},
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sim_benchmark.json").write_text(json.dumps(result, indent=2))
    rows = [("real-time factor at rest (holding)", f"{result['rtf_rest_median']:.1f}", f">= {TARGET_RTF_REST:g}"),
            ("real-time factor moving (2 s swing)", f"{result['rtf_moving_median']:.1f}", ""),
            ("object slip per 2 s swing (mm)", f"{result['slip_mm_per_2s_motion_median']:.2f}", "< 2"),
            ("capture 320x240 (ms)", f"{capture_ms['320x240']['median_ms']:.1f}", f"<= {TARGET_CAPTURE_MS_320:g}"),
            ("  of which rendering (ms)", f"{capture_ms['320x240']['render_only_median_ms']:.1f}", ""),
            ("capture 640x480 (ms)", f"{capture_ms['640x480']['median_ms']:.1f}", "")]
    print(f"{'metric':40s} {'median':>10s} {'target':>10s}")
    for name, val, tgt in rows:
        print(f"{name:40s} {val:>10s} {tgt:>10s}")
    print(f"wrote {out / 'sim_benchmark.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
