"""Record topics to a rosbag2 (MCAP) bag where `ros2 bag record` is not installed.

    recorder --out DIR --topics /a /b ...

Subscribes with raw=True (the CDR bytes as they came) as soon as a topic appears
in the graph, with transient-local durability for latched topics. Stops cleanly
on SIGINT/SIGTERM, closing the bag.
"""
from __future__ import annotations

import argparse
import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from regrasp_executive.core.bag import BagWriter


def _message_class(type_name: str):
    import importlib
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="bag directory to create")
    ap.add_argument("--topics", nargs="+", required=True)
    args, ros_args = ap.parse_known_args(argv if argv is not None else sys.argv[1:])
    rclpy.init(args=ros_args)
    node = rclpy.create_node("regrasp_recorder")
    try:
        bag = BagWriter(args.out)
    except (FileExistsError, OSError) as e:
        node.get_logger().error(str(e))
        return 2
    subs = {}

    def discover():
        known = dict(node.get_topic_names_and_types())
        for topic in args.topics:
            if topic in subs or topic not in known:
                continue
            pubs = node.get_publishers_info_by_topic(topic)
            if not pubs:
                # Seen only through subscribers so far: wait for a publisher, or we
                # could not tell whether it is latched (and would miss its history).
                continue
            type_name = known[topic][0]
            try:
                cls = _message_class(type_name)
            except (ImportError, AttributeError, ValueError):
                node.get_logger().warning(f"cannot record {topic}: type {type_name} not importable")
                subs[topic] = None
                continue
            latched = any(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            bag.add_topic(topic, type_name)

            def on_msg(data, topic=topic):
                bag.write(topic, time.time_ns(), data)
            subs[topic] = node.create_subscription(cls, topic, on_msg, qos, raw=True)
            node.get_logger().info(f"recording {topic} [{type_name}]")

    node.create_timer(0.5, discover)
    discover()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    try:
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        bag.close()
        print(f"[recorder] wrote {bag.count} messages on {len(bag.connections)} topics to {args.out}", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
