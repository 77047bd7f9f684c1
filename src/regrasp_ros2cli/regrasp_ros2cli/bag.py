"""`ros2 bag record|info|play` on the rosbags library: rosbag2 bags (MCAP or SQLite 3)
that the real rosbag2 reads, and plays those it writes.

record  subscribes to each topic once a publisher of it is in the graph (without one
        there is no offered QoS to keep, and a latched topic's history would be missed),
        with a QoS that matches every publisher (transient-local when they all are), and
        stores the publishers' offered QoS profiles with the topic, as rosbag2 does. The
        messages are stored as received (CDR), stamped with the receive time.
info    prints what `ros2 bag info` prints, each topic's offered QoS appended to its line.
play    publishes every message at its recorded pace (--rate; again and again with
        --loop), each topic with a QoS
        adapted to its recorded offers: a topic every recorded publisher latched is
        published transient-local again, so late subscribers still get it.
"""
from __future__ import annotations

import datetime
import os
import signal
import time
from pathlib import Path
from typing import Iterable

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from . import messages
from .graph import CliError, adapted_qos

INFINITE_NS = 9223372036854775807  # RMW_DURATION_INFINITE
MATCH_TIMEOUT = 5.0  # s that play gives its publishers to match the subscriptions in the graph
GRAPH_SETTLE = 0.5  # s the discovered subscriber counts must hold still before play starts


# ------------------------------------------------------------------------------ types
def _share_dirs() -> Iterable[Path]:
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            yield Path(prefix) / "share"


def typestore_for(type_names: Iterable[str] = ()):
    """Jazzy's standard types, plus every message of each named type's package that the
    store lacks (read from the installed .msg files), so a bag carries their definitions."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    store = get_typestore(Stores.ROS2_JAZZY)
    pkgs = {t.split("/")[0] for t in type_names if t not in store.fielddefs}
    types = {}
    for pkg in sorted(pkgs):
        for share in _share_dirs():
            msg_dir = share / pkg / "msg"
            if msg_dir.is_dir():
                for f in sorted(msg_dir.glob("*.msg")):
                    types.update(get_types_from_msg(f.read_text(), f"{pkg}/msg/{f.stem}"))
                break
    if types:
        store.register(types)
    return store


# ------------------------------------------------------------------------------ QoS
def _time_ns(d) -> int:
    ns = d.nanoseconds if isinstance(d, Duration) else int(d)
    return INFINITE_NS if ns <= 0 or ns >= INFINITE_NS else ns


def qos_to_bag(profile: QoSProfile):
    """An rclpy QoS profile as the rosbags Qos stored in a bag's metadata."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    def t(d):
        ns = _time_ns(d)
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)
    return Qos(QosHistory[profile.history.name], int(profile.depth), QosReliability[profile.reliability.name],
               QosDurability[profile.durability.name], t(profile.deadline), t(profile.lifespan),
               QosLiveliness[profile.liveliness.name], t(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def qos_from_bag(offers) -> QoSProfile:
    """The publisher QoS `ros2 bag play` uses for a topic recorded with these offers:
    reliable/transient-local only when every recorded offer was, the deepest history."""
    from rosbags.interfaces import QosDurability, QosReliability
    reliable = bool(offers) and all(q.reliability == QosReliability.RELIABLE for q in offers)
    latched = bool(offers) and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offers)
    # The graph does not report a remote publisher's history (recorded as unknown, depth 0):
    # then a latched topic keeps its last message, as latched publishers do, and a volatile
    # one a queue deep enough for a slow subscriber to catch up without losing messages.
    depth = max([int(q.depth) for q in offers] + [0])
    if depth <= 0:
        depth = 1 if latched else 100
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
                      liveliness=LivelinessPolicy.AUTOMATIC)


def describe_qos(offers) -> str:
    """'reliable transient_local keep_last(1)' per offer, for `ros2 bag info`."""
    def one(q):
        hist = q.history.name.lower()
        text = f"{q.reliability.name.lower()} {q.durability.name.lower()}"
        if hist == "keep_last":
            return f"{text} keep_last({q.depth})"
        return text if hist == "unknown" else f"{text} {hist}"
    return "; ".join(sorted({one(q) for q in offers})) or "none recorded"


# ------------------------------------------------------------------------------ record
class BagWriter:
    """Append CDR messages to a new rosbag2 directory (MCAP or SQLite 3)."""

    def __init__(self, path: str | Path, storage: str = "mcap"):
        from rosbags.rosbag2 import StoragePlugin, Writer
        self.path = Path(path)
        if self.path.exists():
            raise CliError(f"Output folder '{self.path}' already exists.")
        plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}.get(storage)
        if plugin is None:
            raise CliError(f"storage '{storage}' is not available here (mcap or sqlite3)")
        self.writer = Writer(self.path, version=9, storage_plugin=plugin)
        self.writer.open()
        self.connections = {}
        self.count = 0

    def add_topic(self, topic: str, msgtype: str, offers=()) -> None:
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(
                topic, msgtype, typestore=typestore_for([msgtype]), offered_qos_profiles=list(offers))

    def write(self, topic: str, stamp_ns: int, cdr: bytes) -> None:
        self.writer.write(self.connections[topic], int(stamp_ns), bytes(cdr))
        self.count += 1

    def close(self) -> None:
        self.writer.close()


def record(args) -> int:
    topics = (args.topics or []) + (args.topics_opt or [])
    if not topics and not args.all:
        raise CliError("Need to specify at least one topic, or -a/--all")
    out = args.output or f"rosbag2_{datetime.datetime.now().strftime('%Y_%m_%d-%H_%M_%S')}"
    rclpy.init(args=[])
    node = rclpy.create_node("rosbag2_recorder", start_parameter_services=False)
    try:
        bag = BagWriter(out, args.storage)
    except CliError:
        node.destroy_node()
        rclpy.try_shutdown()
        raise
    subs = {}
    wanted = {t if t.startswith("/") else "/" + t for t in topics}

    def discover():
        for topic, types in node.get_topic_names_and_types():
            if topic in subs or (not args.all and topic not in wanted):
                continue
            if args.all and topic in ("/rosout", "/parameter_events") and topic not in wanted:
                continue
            pubs = node.get_publishers_info_by_topic(topic)
            if not pubs:
                continue
            type_name = types[0]
            try:
                cls = messages.get_interface(type_name)
            except messages.InterfaceError as exc:
                node.get_logger().warning(f"cannot record {topic}: {exc}")
                subs[topic] = None
                continue
            bag.add_topic(topic, type_name, [qos_to_bag(p.qos_profile) for p in pubs])
            qos = adapted_qos(pubs, depth=max(100, max(p.qos_profile.depth for p in pubs)))

            def on_msg(data, topic=topic):
                bag.write(topic, time.time_ns(), data)
            subs[topic] = node.create_subscription(cls, topic, on_msg, qos, raw=True)
            node.get_logger().info(f"Subscribed to topic '{topic}'")

    node.create_timer(0.2, discover)
    discover()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    node.get_logger().info("Recording...")
    try:
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        bag.close()
        node.get_logger().info(f"Recording stopped: {bag.count} messages on {len(bag.connections)} topics in {out}")
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# ------------------------------------------------------------------------------ info
def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} GiB"


def _stamp(ns: int) -> str:
    dt = datetime.datetime.fromtimestamp(ns / 1e9)
    return f"{dt.strftime('%b %e %Y %H:%M:%S')}.{ns % 1_000_000_000:09d} ({ns // 1_000_000_000}.{ns % 1_000_000_000:09d})"


def open_bag(path: Path):
    """An open rosbags Reader of a bag directory, or a CliError naming what is wrong."""
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError
    try:
        reader = Reader(path)
        reader.open()
    except (ReaderError, FileNotFoundError, OSError) as exc:
        raise CliError(f"Could not read the bag {path}: {exc}") from None
    return reader


def info(args) -> int:
    path = Path(args.bag_path)
    reader = open_bag(path)
    try:
        import yaml
        meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        files = [Path(f).name for f in meta.get("relative_file_paths", [])]
        size = sum((path / f).stat().st_size for f in files if (path / f).exists())
        storage = meta.get("storage_identifier", "")
        pad = " " * 19
        lines = ["", f"Files:             {files[0] if files else ''}"] + [pad + f for f in files[1:]]
        lines += [f"Bag size:          {_size(size)}",
                  f"Storage id:        {storage}",
                  f"ROS Distro:        {meta.get('ros_distro') or 'jazzy'}",
                  f"Duration:          {reader.duration / 1e9:.9f}s",
                  f"Start:             {_stamp(reader.start_time)}",
                  f"End:               {_stamp(reader.end_time)}",
                  f"Messages:          {reader.message_count}"]
        conns = sorted(reader.connections, key=lambda c: c.topic)
        for k, c in enumerate(conns):
            head = "Topic information: " if k == 0 else pad
            lines.append(f"{head}Topic: {c.topic} | Type: {c.msgtype} | Count: {c.msgcount} | "
                         f"Serialization Format: {c.ext.serialization_format} | "
                         f"QoS: {describe_qos(c.ext.offered_qos_profiles)}")
        if not conns:
            lines.append("Topic information: ")
        lines += ["Service:           0", "Service information: "]
    finally:
        reader.close()
    print("\n".join(lines))
    return 0


# ------------------------------------------------------------------------------ play
def _remaps(items) -> dict:
    out = {}
    for it in items or []:
        if ":=" not in it:
            raise CliError(f"--remap '{it}': expected from:=to")
        a, b = it.split(":=", 1)
        out[a] = b
    return out


def _wait_for_matches(node, pubs: dict, timeout: float) -> None:
    """Before the first message, let every publisher match the subscriptions in the graph
    (else a volatile topic's first messages go to no one). A new participant learns the
    graph over discovery, so a count of zero at start means "not known yet" as often as
    "none": wait until the counts have held still for `GRAPH_SETTLE` s and every known
    subscription is matched, or `timeout`."""
    start = time.monotonic()
    last, since = None, start
    while time.monotonic() - start < timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        counts = tuple(node.count_subscribers(t) for t in pubs)
        if counts != last:
            last, since = counts, now
        matched = all(p.get_subscription_count() >= n for p, n in zip(pubs.values(), counts))
        if matched and now - since >= GRAPH_SETTLE:
            return


def play(args) -> int:
    if args.rate <= 0:
        raise CliError("rate must be greater than zero")
    path = Path(args.bag_path)
    reader = open_bag(path)
    remap = _remaps(args.remap)
    wanted = set(args.topics or [])
    conns = [c for c in reader.connections if not wanted or c.topic in wanted]
    missing = wanted - {c.topic for c in reader.connections}
    if missing:
        print(f"[WARN] [rosbag2_player]: topics not in the bag: {', '.join(sorted(missing))}", flush=True)
    rclpy.init(args=[])
    node = rclpy.create_node("rosbag2_player", start_parameter_services=False)
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    try:
        pubs = {}
        for c in conns:
            topic = remap.get(c.topic, c.topic)
            if topic not in pubs:
                pubs[topic] = node.create_publisher(messages.get_interface(c.msgtype), topic,
                                                    qos_from_bag(c.ext.offered_qos_profiles))
        _wait_for_matches(node, pubs, MATCH_TIMEOUT)
        if args.delay > 0:
            time.sleep(args.delay)
        print(f"[INFO] [rosbag2_player]: Playing {path} ({len(conns)} topics) at rate {args.rate:g}", flush=True)
        sent = 0
        while not stop:
            t0_wall, t0_bag = time.monotonic(), None
            for conn, stamp, raw in reader.messages(connections=conns):
                if stop:
                    break
                t0_bag = stamp if t0_bag is None else t0_bag
                due = t0_wall + (stamp - t0_bag) / 1e9 / args.rate
                while not stop and time.monotonic() < due:
                    rclpy.spin_once(node, timeout_sec=min(0.05, max(0.0, due - time.monotonic())))
                pubs[remap.get(conn.topic, conn.topic)].publish(bytes(raw))
                sent += 1
            if not getattr(args, "loop", False) or t0_bag is None:
                break
        # Reliable messages still in flight reach their subscribers before we leave.
        for p in pubs.values():
            p.wait_for_all_acked(Duration(seconds=5.0))
        print(f"[INFO] [rosbag2_player]: Played {sent} messages", flush=True)
    except KeyboardInterrupt:
        pass
    except ExternalShutdownException:
        pass
    finally:
        reader.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(args) -> int:
    return {"record": record, "info": info, "play": play}[args.verb](args)
