"""Write PNGs of what the head camera sees, so a person can check the scene.

    render_views --object mug --arm left --seed 0 --out /tmp/views --width 640 --height 480

For each requested object: the color image, a depth image (near = bright), and a
view after a small wrist rotation (the same object seen from another side).
Runs the ROS-free core only.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np


def depth_to_gray(depth: np.ndarray) -> np.ndarray:
    valid = np.isfinite(depth)
    out = np.zeros(depth.shape, np.uint8)
    if valid.any():
        lo, hi = np.percentile(depth[valid], [1, 99])
        out[valid] = (255 * (1 - np.clip((depth[valid] - lo) / max(hi - lo, 1e-6), 0, 1))).astype(np.uint8)
    return out


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from PIL import Image

    from regrasp_sim.core.objects import ObjectError, list_objects
    from regrasp_common.core.robot import HEAD_JOINTS
    from regrasp_sim.core.world import JOINT_NAMES, SimError, TalosWorld

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--object", action="append", help="built-in name or mesh path (repeatable; default: all)")
    p.add_argument("--arm", default="left", choices=["left", "right"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--no-noise", action="store_true", help="render without sensor noise")
    p.add_argument("--out", default="render_views")
    args = p.parse_args(argv)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    world = TalosWorld()
    try:
        for name in args.object or list_objects():
            try:
                world.reset(name, args.arm, seed=args.seed)
            except (SimError, ObjectError) as exc:
                print(f"{name}: {exc}", file=sys.stderr)
                continue
            stem = Path(name).stem
            for tag in ("front", "turned"):
                if tag == "turned":   # roll the wrist, then aim the head at the object again
                    wrist = f"arm_{args.arm}_7_joint"
                    k = JOINT_NAMES.index(wrist)
                    q = world.true_positions()
                    target = float(np.clip(q[k] + 1.0, world.lower[k], world.upper[k]))
                    target = target if abs(target - q[k]) > 0.3 else float(np.clip(q[k] - 1.0, world.lower[k],
                                                                                   world.upper[k]))
                    world.run_trajectory([wrist], [1.0], [[target]], abort_on_collision=False)
                    head = world.look_at_angles(world.object_pose()[:3, 3])
                    world.run_trajectory(list(HEAD_JOINTS), [0.5], [list(head)], abort_on_collision=False)
                cap = world.capture(width=args.width, height=args.height, noise=not args.no_noise)
                Image.fromarray(cap.rgb).save(out / f"{stem}_{args.arm}_{tag}_color.png")
                Image.fromarray(depth_to_gray(cap.depth)).save(out / f"{stem}_{args.arm}_{tag}_depth.png")
                print(f"{out / f'{stem}_{args.arm}_{tag}_color.png'}: {len(cap.points)} points")
    finally:
        world.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
