"""The package's one message <-> numpy module.

PointCloud2 is packed and unpacked here by hand (sensor_msgs_py is not available as a
wheel): fields x y z (float32/float64) and rgb or rgba (float32 or uint32 holding
0x00RRGGBB, the PCL convention). The readers only use attribute access, so they work on
rclpy messages and on rosbags' deserialized messages alike -- which is what lets the
offline rebuild go through exactly the same conversion as the node.
"""
from __future__ import annotations

import numpy as np

from .core.transforms import matrix_to_pose, pose_to_matrix

# sensor_msgs/PointField datatypes
INT8, UINT8, INT16, UINT16, INT32, UINT32, FLOAT32, FLOAT64 = range(1, 9)
_NP = {INT8: "i1", UINT8: "u1", INT16: "i2", UINT16: "u2", INT32: "i4", UINT32: "u4", FLOAT32: "f4", FLOAT64: "f8"}


class ConversionError(ValueError):
    """A message that cannot be turned into arrays (message says why)."""


def _bytes(data) -> np.ndarray:
    if isinstance(data, np.ndarray):
        return data.view(np.uint8).reshape(-1)
    return np.frombuffer(memoryview(data).cast("B"), dtype=np.uint8)


def cloud_to_arrays(msg) -> tuple[np.ndarray, np.ndarray | None]:
    """(points (N,3) float64, colors (N,3) float64 0..1 or None when there is no rgb field).

    NaN points are kept (the core decides what to do with them); malformed layouts raise.
    """
    fields = {f.name: f for f in msg.fields}
    n = int(msg.height) * int(msg.width)
    for axis in "xyz":
        if axis not in fields:
            raise ConversionError(f"cloud has no '{axis}' field (fields: {', '.join(fields) or 'none'})")
        if fields[axis].datatype not in (FLOAT32, FLOAT64):
            raise ConversionError(f"cloud field '{axis}' is not float32/float64")
    if n == 0:
        return np.empty((0, 3)), (np.empty((0, 3)) if ("rgb" in fields or "rgba" in fields) else None)
    step, row = int(msg.point_step), int(msg.row_step)
    raw = _bytes(msg.data)
    if step <= 0 or row < step * int(msg.width) or raw.size < row * int(msg.height):
        raise ConversionError(f"cloud data too short or layout inconsistent: {raw.size} bytes for "
                              f"{msg.height}x{msg.width} points, point_step {step}, row_step {row}")
    endian = ">" if msg.is_bigendian else "<"
    color = fields.get("rgb") or fields.get("rgba")
    names, formats, offsets = [], [], []
    for name in ("x", "y", "z"):
        f = fields[name]
        names.append(name); formats.append(endian + _NP[f.datatype]); offsets.append(int(f.offset))
    if color is not None:
        if color.datatype not in (FLOAT32, UINT32, INT32):
            raise ConversionError(f"cloud field '{color.name}' must be float32 or uint32 packed 0x00RRGGBB")
        names.append("rgb"); formats.append(endian + "u4"); offsets.append(int(color.offset))
    for name, fmt, off in zip(names, formats, offsets):
        if off + np.dtype(fmt).itemsize > step:
            raise ConversionError(f"cloud field '{name}' at offset {off} lies outside point_step {step}")
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step})
    rows = raw[: row * int(msg.height)].reshape(int(msg.height), row)[:, : step * int(msg.width)]
    arr = np.ascontiguousarray(rows).reshape(-1).view(dtype)
    pts = np.stack([arr["x"], arr["y"], arr["z"]], axis=1).astype(np.float64)
    cols = None
    if color is not None:
        c = arr["rgb"].astype(np.uint32)
        cols = np.stack([(c >> 16) & 0xFF, (c >> 8) & 0xFF, c & 0xFF], axis=1).astype(np.float64) / 255.0
    return pts, cols


def pack_rgb(colors: np.ndarray) -> np.ndarray:
    """(N,3) 0..1 -> float32 whose bits are 0x00RRGGBB."""
    c = np.clip(np.round(np.asarray(colors, float) * 255.0), 0, 255).astype(np.uint32)
    return ((c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]).view(np.float32)


def cloud_layout(n: int, with_color: bool = True) -> tuple[list[tuple[str, int, int]], int]:
    fields = [("x", 0, FLOAT32), ("y", 4, FLOAT32), ("z", 8, FLOAT32)]
    if with_color:
        fields.append(("rgb", 12, FLOAT32))
    return fields, 16 if with_color else 12


def arrays_to_cloud_bytes(points: np.ndarray, colors: np.ndarray | None) -> bytes:
    """The data blob of an unorganized x y z [rgb] float32 cloud."""
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    if colors is None:
        return pts.tobytes()
    rec = np.empty(len(pts), dtype=np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<f4")]))
    rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    rec["rgb"] = pack_rgb(colors)
    return rec.tobytes()


def arrays_to_cloud(points: np.ndarray, colors: np.ndarray | None, frame_id: str, stamp=None):
    """sensor_msgs/PointCloud2 (unorganized, little-endian, dense when finite)."""
    from sensor_msgs.msg import PointCloud2, PointField
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    msg = PointCloud2()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    layout, step = cloud_layout(len(pts), colors is not None)
    msg.fields = [PointField(name=n, offset=o, datatype=t, count=1) for n, o, t in layout]
    msg.height, msg.width = 1, len(pts)
    msg.is_bigendian = False
    msg.point_step, msg.row_step = step, step * len(pts)
    msg.is_dense = bool(np.all(np.isfinite(pts)))
    msg.data = arrays_to_cloud_bytes(pts, colors)
    return msg


def pose_msg_to_matrix(pose) -> np.ndarray:
    """geometry_msgs/Pose -> 4x4 (raises ConversionError on a zero/NaN quaternion)."""
    p, o = pose.position, pose.orientation
    try:
        return pose_to_matrix([p.x, p.y, p.z], [o.x, o.y, o.z, o.w])
    except ValueError as exc:
        raise ConversionError(f"invalid pose: {exc}") from None


def matrix_to_pose_msg(T: np.ndarray):
    from geometry_msgs.msg import Pose
    p, q = matrix_to_pose(T)
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = map(float, p)
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = map(float, q)
    return msg


def joint_state_arrays(msg) -> tuple[list[str], np.ndarray]:
    names = list(msg.name)
    pos = np.asarray(list(msg.position), dtype=float)
    if len(names) != len(pos):
        raise ConversionError(f"joint state has {len(names)} names but {len(pos)} positions")
    return names, pos


def stamp_to_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def matrix_to_list(T: np.ndarray) -> list:
    return [[float(x) for x in row] for row in np.asarray(T)]


def object_frame_msg(hand_frame: str, object_frame: str, hand_in_object: np.ndarray, stamp):
    """The object frame as a TransformStamped child of the holding hand's frame:
    hand -> object = inv(hand_in_object) (CONVENTIONS.md), for TF and the live viewer."""
    from geometry_msgs.msg import TransformStamped
    T = np.linalg.inv(np.asarray(hand_in_object, float))
    p = matrix_to_pose_msg(T)
    m = TransformStamped()
    m.header.frame_id, m.header.stamp, m.child_frame_id = hand_frame, stamp, object_frame
    m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = (
        p.position.x, p.position.y, p.position.z)
    m.transform.rotation = p.orientation
    return m


def model_markers(frame_id: str, stamp, crop_center, crop_radius: float, hand_in_object: np.ndarray | None,
                  text: str, cameras_done: np.ndarray | None = None):
    """RViz markers in the object frame: the crop sphere, the holding hand, a status text and
    the camera positions of the views merged so far ("views_done", blue)."""
    from visualization_msgs.msg import Marker, MarkerArray
    out = MarkerArray()

    def base(mid: int, mtype: int, ns: str) -> Marker:
        m = Marker()
        m.header.frame_id, m.header.stamp = frame_id, stamp
        m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
        m.pose.orientation.w = 1.0
        m.frame_locked = True   # follows the object as the hand moves
        return m

    s = base(0, Marker.SPHERE, "crop")
    s.pose.position.x, s.pose.position.y, s.pose.position.z = map(float, crop_center)
    s.scale.x = s.scale.y = s.scale.z = 2.0 * float(crop_radius)
    s.color.r, s.color.g, s.color.b, s.color.a = 0.3, 0.6, 1.0, 0.08
    out.markers.append(s)
    if hand_in_object is not None:
        a = base(1, Marker.ARROW, "holding_hand")
        a.pose = matrix_to_pose_msg(hand_in_object @ _rot_y(np.pi / 2))   # arrow x -> hand -z (fingers)
        a.scale.x, a.scale.y, a.scale.z = 0.1, 0.008, 0.008
        a.color.r, a.color.g, a.color.b, a.color.a = 1.0, 0.5, 0.0, 0.9
        out.markers.append(a)
    t = base(2, Marker.TEXT_VIEW_FACING, "status")
    t.pose.position.x, t.pose.position.y = float(crop_center[0]), float(crop_center[1])
    t.pose.position.z = float(crop_center[2]) + crop_radius
    t.scale.z = 0.02
    t.color.r = t.color.g = t.color.b = t.color.a = 1.0
    t.text = text
    out.markers.append(t)
    from geometry_msgs.msg import Point
    d = base(3, Marker.SPHERE_LIST, "views_done")
    d.scale.x = d.scale.y = d.scale.z = 0.05
    d.color.r, d.color.g, d.color.b, d.color.a = 0.2, 0.4, 1.0, 0.9
    for c in (np.empty((0, 3)) if cameras_done is None else np.asarray(cameras_done, float).reshape(-1, 3)):
        d.points.append(Point(x=float(c[0]), y=float(c[1]), z=float(c[2])))
    out.markers.append(d)
    return out


def _rot_y(a: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 0], T[0, 2], T[2, 0], T[2, 2] = np.cos(a), np.sin(a), -np.sin(a), np.cos(a)
    return T
