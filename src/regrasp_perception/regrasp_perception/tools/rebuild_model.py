"""Rebuild the object model offline from a recorded session (rosbag2, MCAP or SQLite).

    ros2 run regrasp_perception rebuild_model --bag BAG --out OUT.ply [--with-mesh]

The bag must hold the recording topics of regrasp_perception.recording (the node
publishes them while it serves requests) and, ideally, /robot_description. The views go
through the same conversions and the same ModelBuilder calls as online, in the same
order, with the perception configuration recorded at reset.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from .. import conversions as conv
from .. import recording
from ..core.meshing import SaveError
from ..core.model_builder import ModelBuilder, PerceptionConfig


class BagError(RuntimeError):
    """The bag cannot be read or lacks what a rebuild needs."""


def workspace_msg_files() -> list[Path]:
    """Installed .msg files of our interface package (found through AMENT_PREFIX_PATH)."""
    out = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        d = Path(prefix) / "share" / "regrasp_interfaces" / "msg"
        if d.is_dir():
            out += sorted(d.glob("*.msg"))
    return out


def make_typestore():
    """Jazzy's standard types plus regrasp_interfaces' messages (bags of a whole session
    carry them; registering lets AnyReader open every connection)."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for f in workspace_msg_files():
        types.update(get_types_from_msg(f.read_text(), f"regrasp_interfaces/msg/{f.stem}"))
    if types:
        try:
            ts.register(types)
        except Exception:  # already present or an unresolvable dependency: standard types suffice
            pass
    return ts


def read_session(bag: str | Path):
    """(urdf or None, events, views, joint_states) from a bag."""
    from rosbags.highlevel import AnyReader
    path = Path(bag)
    if not path.exists():
        raise BagError(f"bag '{bag}' does not exist")
    urdf, events, views, states = None, [], [], []
    try:
        reader = AnyReader([path], default_typestore=make_typestore())
        reader.open()
    except Exception as exc:
        raise BagError(f"cannot open bag '{bag}': {exc}") from None
    try:
        wanted = [c for c in reader.connections if c.topic in recording.RECORDED_TOPICS]
        if not any(c.topic == recording.EVENTS_TOPIC for c in wanted):
            raise BagError(f"bag '{bag}' has no {recording.EVENTS_TOPIC} topic: it was not recorded "
                           f"with the perception recording topics ({', '.join(recording.RECORDED_TOPICS)})")
        for conn, _t, raw in reader.messages(connections=wanted):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == recording.ROBOT_DESCRIPTION_TOPIC:
                urdf = msg.data
            elif conn.topic == recording.EVENTS_TOPIC:
                try:
                    events.append(recording.loads(msg.data))
                except ValueError:
                    continue
            elif conn.topic == recording.VIEW_CLOUD_TOPIC:
                try:
                    pts, cols = conv.cloud_to_arrays(msg)
                except conv.ConversionError:
                    pts, cols = np.empty((0, 3)), None   # replayed: rejected as online
                views.append(recording.RecordedView(conv.stamp_to_ns(msg.header.stamp), msg.header.frame_id,
                                                    pts, cols))
            elif conn.topic == recording.VIEW_JOINT_STATE_TOPIC:
                names, pos = conv.joint_state_arrays(msg)
                states.append(recording.RecordedJointState(conv.stamp_to_ns(msg.header.stamp), names, pos))
    finally:
        reader.close()
    return urdf, events, views, states


def builder_factory(urdf: str, overrides: dict | None = None):
    """make_builder for recording.replay: the recorded configuration plus overrides, on
    this description (refused when its meshes are not on this machine)."""

    known = set(PerceptionConfig().to_flat())

    def make_builder(config_flat: dict) -> ModelBuilder:
        # A parameter recorded by another version that this one lacks cannot be honoured:
        # it is named in `dropped` (the caller warns) rather than failing the replay.
        make_builder.dropped = sorted(set(config_flat) - known)
        flat = {k: v for k, v in config_flat.items() if k in known}
        flat.update(overrides or {})
        builder = ModelBuilder(urdf, PerceptionConfig.from_flat(flat))
        if builder.body.skipped:
            # The description names meshes by absolute path on the recording machine: without
            # them the self filter keeps the robot's points and the rebuild is another model.
            raise BagError(f"{len(builder.body.skipped)} meshes of the robot description are not on this machine "
                           f"(e.g. {builder.body.skipped[0]}); pass --urdf FILE with this machine's description "
                           f"(the sim's: python3 -c 'from regrasp_common.core.robot import "
                           f"talos_urdf; print(talos_urdf())' > talos.urdf)")
        return builder

    make_builder.dropped = []
    return make_builder


def rebuild(bag: str | Path, urdf: str | None = None, overrides: dict | None = None):
    """(ModelBuilder, ReplayReport) of the session in the bag."""
    bag_urdf, events, views, states = read_session(bag)
    urdf = urdf or bag_urdf
    if not urdf:
        raise BagError("no robot description: the bag has no /robot_description; pass --urdf FILE")
    if not any(e["event"] == "reset" for e in events):
        raise BagError("the bag holds no reset event: nothing to rebuild")
    make_builder = builder_factory(urdf, overrides)
    builder, report = recording.replay(events, views, states, make_builder)
    if make_builder.dropped:
        report.messages.append("recorded parameters unknown to this version, replayed with their absence: "
                               + ", ".join(make_builder.dropped))
    return builder, report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bag", required=True, help="rosbag2 folder (or .mcap file) of a session")
    ap.add_argument("--out", required=True, help="output .ply (object frame, colored)")
    ap.add_argument("--with-mesh", action="store_true", help="also write a surface mesh (<stem>_mesh.ply)")
    ap.add_argument("--mesh-out", default="", help="mesh path (default <stem>_mesh.ply)")
    ap.add_argument("--urdf", default="", help="URDF file when the bag has no /robot_description")
    ap.add_argument("--method", default="", help="override the registration method (colored_icp|paper_icp)")
    # ros2 run appends --ros-args ...; ignore it.
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--ros-args" in argv:
        argv = argv[:argv.index("--ros-args")]
    args = ap.parse_args(argv)
    overrides = {"registration.method": args.method} if args.method else None
    try:
        urdf = Path(args.urdf).read_text() if args.urdf else None
        builder, report = rebuild(args.bag, urdf, overrides)
        cloud, mesh, n = builder.save(args.out, args.with_mesh, args.mesh_out)
    except (BagError, SaveError, OSError, ValueError, KeyError) as exc:
        print(f"rebuild_model: error: {exc}", file=sys.stderr)
        return 1
    print(f"rebuild_model: {report.views} views replayed ({report.accepted} accepted), {report.commits} "
          f"handovers; {n} points -> {cloud}" + (f", mesh -> {mesh}" if mesh else ""))
    for m in report.messages + report.mismatches:
        print(f"rebuild_model: warning: {m}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
