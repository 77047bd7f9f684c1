"""rosbag2 (MCAP) writing without rosbag2: the rosbags library plus our own types.

Used where `ros2 bag` is not installed (the PyPI-wheel environment). Custom types
are registered from the installed .msg files so the bag carries their definitions
and `ros2 bag play` / rosbags readers can decode them.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore, get_types_from_msg


def _share_dirs() -> Iterable[Path]:
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            yield Path(prefix) / "share"


def typestore_with_workspace_types(packages: Iterable[str] = ("regrasp_interfaces",)):
    """Jazzy's standard types plus every .msg of the given packages found on AMENT_PREFIX_PATH."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for pkg in packages:
        for share in _share_dirs():
            msg_dir = share / pkg / "msg"
            if msg_dir.is_dir():
                for f in sorted(msg_dir.glob("*.msg")):
                    types.update(get_types_from_msg(f.read_text(), f"{pkg}/msg/{f.stem}"))
                break
    if types:
        store.register(types)
    return store


class BagWriter:
    """Append CDR-serialized messages to an MCAP rosbag2 directory."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"bag {self.path} already exists")
        self.store = typestore_with_workspace_types()
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections = {}
        self.count = 0

    def add_topic(self, topic: str, msgtype: str) -> None:
        """msgtype like 'sensor_msgs/msg/PointCloud2'."""
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=self.store)

    def write(self, topic: str, stamp_ns: int, cdr: bytes) -> None:
        self.writer.write(self.connections[topic], int(stamp_ns), bytes(cdr))
        self.count += 1

    def close(self) -> None:
        self.writer.close()
