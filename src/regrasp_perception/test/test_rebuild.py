"""Offline rebuild from a bag of the recording topics reproduces the online model.

The bag is written with rosbags exactly as the node publishes (recording.py contract);
the integration test (test_node_integration.py) records the live node instead.
"""
import numpy as np
import pytest

from regrasp_common.core.metrics import chamfer_l1
from regrasp_common.core.pointcloud import arrays_to_cloud_bytes, cloud_layout
from regrasp_common.core.transforms import invert
from regrasp_perception import recording
from regrasp_perception.core.model_builder import ModelBuilder, PerceptionConfig
from regrasp_perception.tools.rebuild_model import BagError, main as rebuild_main, rebuild

CAM = "rgbd_optical_frame"


@pytest.fixture(scope="module")
def session(box_scene, box_two_grasps):
    """The two-grasp synthetic session as the model builder's operations (joint readings
    1 mrad off)."""
    names, s = box_scene.names, box_two_grasps
    ops = [("reset", "left")]
    ops += [("view", c.points, c.colors, names, q + 0.001) for c, q in zip(s.first, s.qs)]
    ops.append(("commit", names, s.q_h + 0.001, "right"))
    ops += [("view", c.points, c.colors, names, c.positions + 0.001) for c in s.second]
    return box_scene.urdf, ops


def run_online(urdf, ops, cfg):
    mb = ModelBuilder(urdf, cfg)
    for op in ops:
        if op[0] == "reset":
            mb.reset(op[1], np.eye(4))
        elif op[0] == "view":
            assert mb.add_view(op[1], op[2], CAM, op[3], op[4]).accepted
        else:
            mb.commit_grasp(op[1], op[2], op[3])
    return mb


def write_bag(path, urdf, ops, cfg, with_description=True):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    String, PF = T["std_msgs/msg/String"], T["sensor_msgs/msg/PointField"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        con = {t: w.add_connection(t, m, typestore=ts) for t, m in (
            (recording.EVENTS_TOPIC, "std_msgs/msg/String"),
            (recording.VIEW_CLOUD_TOPIC, "sensor_msgs/msg/PointCloud2"),
            (recording.VIEW_JOINT_STATE_TOPIC, "sensor_msgs/msg/JointState"),
            (recording.ROBOT_DESCRIPTION_TOPIC, "std_msgs/msg/String"))}
        t = 1_000_000_000

        def put(topic, msg, typ):
            nonlocal t
            t += 1000
            w.write(con[topic], t, ts.serialize_cdr(msg, typ))

        if with_description:
            put(recording.ROBOT_DESCRIPTION_TOPIC, String(data=urdf), "std_msgs/msg/String")
        seq = view = 0
        for op in ops:
            seq += 1
            if op[0] == "reset":
                ev = recording.reset_event(seq, op[1], np.eye(4), cfg.to_flat())
            elif op[0] == "commit":
                ev = recording.commit_event(seq, op[1], op[2], op[3], True)
            else:
                stamp = Time(sec=10 + view, nanosec=500)
                layout, step = cloud_layout(len(op[1]))
                cloud = T["sensor_msgs/msg/PointCloud2"](
                    header=Header(stamp=stamp, frame_id=CAM), height=1, width=len(op[1]),
                    fields=[PF(name=n, offset=o, datatype=d, count=1) for n, o, d in layout],
                    is_bigendian=False, point_step=step, row_step=step * len(op[1]),
                    data=np.frombuffer(arrays_to_cloud_bytes(op[1], op[2]), np.uint8), is_dense=True)
                js = T["sensor_msgs/msg/JointState"](header=Header(stamp=stamp, frame_id=""), name=list(op[3]),
                                                     position=np.asarray(op[4], float), velocity=np.empty(0),
                                                     effort=np.empty(0))
                put(recording.VIEW_CLOUD_TOPIC, cloud, "sensor_msgs/msg/PointCloud2")
                put(recording.VIEW_JOINT_STATE_TOPIC, js, "sensor_msgs/msg/JointState")
                ev = recording.add_view_event(seq, view, (10 + view) * 1_000_000_000 + 500, CAM, None, True, 0)
                view += 1
            put(recording.EVENTS_TOPIC, String(data=recording.dumps(ev)), "std_msgs/msg/String")


def test_offline_rebuild_matches_online(session, tmp_path):
    urdf, ops = session
    cfg = PerceptionConfig()
    online = run_online(urdf, ops, cfg)
    bag = tmp_path / "session"
    write_bag(bag, urdf, ops, cfg)
    offline, report = rebuild(bag)
    assert report.views == 5 and report.accepted == 5 and report.commits == 1 and not report.mismatches
    a, b = online.model.points(), offline.model.points()
    assert len(a) > 1000
    assert chamfer_l1(a, b) < 0.0005
    # The CLI writes the rebuilt cloud.
    out = tmp_path / "rebuilt.ply"
    assert rebuild_main(["--bag", str(bag), "--out", str(out), "--ros-args", "-r", "x:=y"]) == 0
    assert out.is_file()


def test_rebuild_errors_are_clear(session, tmp_path):
    urdf, ops = session
    with pytest.raises(BagError, match="does not exist"):
        rebuild(tmp_path / "nope")
    bag = tmp_path / "no_description"
    write_bag(bag, urdf, ops[:2], PerceptionConfig(), with_description=False)
    with pytest.raises(BagError, match="no robot description"):
        rebuild(bag)
    assert rebuild_main(["--bag", str(bag), "--out", str(tmp_path / "x.ply")]) == 1


def test_rebuild_refuses_a_description_whose_meshes_are_elsewhere(session, tmp_path):
    # A bag recorded on another machine names its meshes by that machine's paths: the self
    # filter would silently keep the robot's points, so the rebuild says so instead.
    import re
    urdf, ops = session
    moved = re.sub(r'filename="(?:file://)?/', 'filename="/no/such/machine/', urdf)
    assert moved != urdf
    bag = tmp_path / "elsewhere"
    write_bag(bag, moved, ops[:2], PerceptionConfig())
    with pytest.raises(BagError, match="not on this machine.*--urdf"):
        rebuild(bag)
    offline, report = rebuild(bag, urdf=urdf)
    assert report.views == 1 and report.accepted == 1


class _CallLog:
    """A stand-in ModelBuilder that records the calls a replay makes, in order."""

    def __init__(self):
        self.calls = []

    def reset(self, arm, H):
        self.calls.append("reset")

    def suspect_object_moved(self):
        self.calls.append("suspect")

    def add_view(self, *args):
        self.calls.append("view")
        from regrasp_perception.core.model_builder import ViewResult
        return ViewResult(True, "ok")

    def hand_in_object(self):
        self.calls.append("hand")
        return np.eye(4)


def test_replay_repeats_the_executives_object_may_have_moved_flag():
    # The flag widens the registration's bounds online (after a grasp failure pushed the
    # object); a replay without it is another session from that view on.
    log = _CallLog()
    views = [recording.RecordedView(s, CAM, np.zeros((1, 3)), np.ones((1, 3))) for s in (1, 2)]
    states = [recording.RecordedJointState(s, [], np.zeros(0)) for s in (1, 2)]
    events = [recording.reset_event(1, "left", np.eye(4), {}),
              recording.add_view_event(2, 0, 1, CAM, None, True, 0),
              recording.add_view_event(3, 1, 2, CAM, None, True, 0, object_may_have_moved=True)]
    events = [recording.loads(recording.dumps(e)) for e in events]
    recording.replay(events, views, states, lambda cfg: log)
    assert log.calls == ["reset", "view", "suspect", "view"]


def test_replay_reports_each_view_with_the_hand_pose_that_placed_it():
    # What an evaluation against the sim's truth needs: per view, its event, its joint
    # state, the hand's pose in the object frame before the view, and the verdict.
    log, seen = _CallLog(), []
    views = [recording.RecordedView(s, CAM, np.zeros((1, 3)), np.ones((1, 3))) for s in (1, 2)]
    states = [recording.RecordedJointState(s, ["j"], np.array([0.1 * s])) for s in (1, 2)]
    events = [recording.reset_event(1, "left", np.eye(4), {}),
              recording.add_view_event(2, 0, 1, CAM, None, True, 0),
              recording.add_view_event(3, 1, 2, CAM, None, True, 0)]
    recording.replay(events, views, states, lambda cfg: log,
                     on_view=lambda ev, js, H, r: seen.append((ev["view"], float(js.positions[0]), H.shape, r.message)))
    assert seen == [(0, 0.1, (4, 4), "ok"), (1, 0.2, (4, 4), "ok")]
    assert log.calls == ["reset", "hand", "view", "hand", "view"]


def test_a_parameter_of_another_version_is_named_not_fatal(session):
    # Bags outlive parameters: one this version lacks is left out of the replay and named;
    # an override of a parameter that does not exist is still the caller's error.
    from regrasp_perception.tools.rebuild_model import builder_factory
    urdf, _ = session
    make = builder_factory(urdf)
    builder = make({"voxel_size": 0.004, "no_such_parameter": 1})
    assert builder.config.voxel_size == 0.004 and make.dropped == ["no_such_parameter"]
    with pytest.raises(KeyError, match="no_such_override"):
        builder_factory(urdf, {"no_such_override": 1})({})
