"""Start a modeling session — the `ros2 service call /regrasp/start_modeling` of
machines without ros2cli — and optionally follow it to the end.

    start_modeling OBJECT [--selector paper] [--seed 0] [--out DIR] [--threshold R]
                   [--arm left] [--wait] [--timeout S]

With --wait it prints every state change and exits 0 only when the session ends
DONE (1 for GAVE_UP/ABORTED, 2 when the request is rejected, 3 on a timeout).
"""
from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from regrasp_interfaces.msg import ModelingResult, ModelingStatus
from regrasp_interfaces.srv import StartModeling


def main(argv=None):
    ap = argparse.ArgumentParser(description="start a regrasp modeling session")
    ap.add_argument("object", help="built-in object name (e.g. mug) or mesh path")
    ap.add_argument("--selector", default="")
    ap.add_argument("--seed", type=int, default=-1)
    ap.add_argument("--out", default="", help="output directory")
    ap.add_argument("--threshold", type=float, default=0.0, help="update-ratio threshold r")
    ap.add_argument("--arm", default="", help="initial holding arm")
    ap.add_argument("--wait", action="store_true", help="follow the session until it ends")
    ap.add_argument("--timeout", type=float, default=1800.0, help="s to wait for the end")
    ap.add_argument("--service-timeout", type=float, default=60.0, help="s to wait for the executive")
    args, ros_args = ap.parse_known_args(argv if argv is not None else sys.argv[1:])

    rclpy.init(args=ros_args)
    node = rclpy.create_node("regrasp_start_modeling")
    statuses, results = [], []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(ModelingStatus, "/regrasp/status", statuses.append, 50)
    node.create_subscription(ModelingResult, "/regrasp/result", results.append, latched)
    try:
        client = node.create_client(StartModeling, "/regrasp/start_modeling")
        if not client.wait_for_service(timeout_sec=args.service_timeout):
            print(f"start_modeling: /regrasp/start_modeling not available after {args.service_timeout:.0f} s "
                  "(is the executive running? scripts/run_nodes.sh)", file=sys.stderr)
            return 2
        req = StartModeling.Request(object=args.object, selector=args.selector, seed=args.seed,
                                    output_dir=args.out, update_ratio_threshold=args.threshold,
                                    initial_arm=args.arm)
        # Right after the graph starts, peers may still be coming up: the executive
        # refuses with "nodes not running" and we ask again until the service timeout.
        ready_by = time.monotonic() + args.service_timeout
        while True:
            future = client.call_async(req)
            rclpy.spin_until_future_complete(node, future, timeout_sec=args.service_timeout)
            resp = future.result()
            if resp is None:
                print("start_modeling: no answer from the executive", file=sys.stderr)
                return 2
            if resp.accepted or not resp.message.startswith("nodes not running") or time.monotonic() > ready_by:
                break
            time.sleep(1.0)
        print(f"accepted={resp.accepted} session_id={resp.session_id} message={resp.message!r}", flush=True)
        if not resp.accepted:
            return 2
        if not args.wait:
            return 0
        deadline = time.monotonic() + args.timeout
        last = None
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.2)
            for st in statuses:
                if st.session_id != resp.session_id:
                    continue
                key = (st.state_name, st.regrasps, st.views_captured, st.detail)
                if key != last:
                    last = key
                    print(f"[{st.elapsed_time:7.1f} s] {st.state_name:<15} re-grasps {st.regrasps} "
                          f"failures {st.grasp_failures} views {st.views_captured} points {st.points_in_model} "
                          f"u {st.last_update_ratio:.3f}  {st.detail}", flush=True)
            statuses.clear()
            mine = [r for r in results if r.session_id == resp.session_id]
            if mine:
                r = mine[-1]
                print(f"result: {r.status} object={r.object} selector={r.selector} re-grasps={r.regrasps} "
                      f"grasp_failures={r.grasp_failures} views={r.views_captured} points={r.points} "
                      f"coverage={r.coverage:.4f} chamfer_l1_mm={r.chamfer_l1_mm:.3f} "
                      f"f_score_5mm={r.f_score_5mm:.4f} wall_time_s={r.wall_time_s:.1f} "
                      f"output_dir={r.output_dir}", flush=True)
                if r.status != "DONE":
                    print(f"reason: {r.detail}", flush=True)
                return 0 if r.status == "DONE" else 1
        print(f"start_modeling: no result after {args.timeout:.0f} s", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
