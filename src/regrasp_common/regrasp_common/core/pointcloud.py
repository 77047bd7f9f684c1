"""The PointCloud2 codec: bytes <-> numpy, without importing any message type.

sensor_msgs_py is not available as a wheel, so the packing is written here, once.
Fields x y z (float32 or float64) and rgb or rgba (float32 or uint32 holding
0x00RRGGBB, the PCL/RViz convention).  The reader only uses attribute access
(fields, height, width, point_step, row_step, is_bigendian, data), so it decodes rclpy
messages and rosbags' deserialized messages alike -- the offline rebuild goes through
exactly the same code as the nodes.
"""
from __future__ import annotations

import numpy as np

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

    NaN points are kept (the caller decides what to do with them: `finite_points`);
    malformed layouts raise ConversionError.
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
        names.append(name)
        formats.append(endian + _NP[f.datatype])
        offsets.append(int(f.offset))
    if color is not None:
        if color.datatype not in (FLOAT32, UINT32, INT32):
            raise ConversionError(f"cloud field '{color.name}' must be float32 or uint32 packed 0x00RRGGBB")
        names.append("rgb")
        formats.append(endian + "u4")
        offsets.append(int(color.offset))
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


def finite_points(points: np.ndarray, colors: np.ndarray | None = None):
    """The rows of points (and colors) whose coordinates are all finite."""
    ok = np.all(np.isfinite(points), axis=1)
    return points[ok], (None if colors is None else colors[ok])


def pack_rgb(colors: np.ndarray) -> np.ndarray:
    """(N,3) colors -> float32 whose bits are 0x00RRGGBB.  Integer arrays are 0..255,
    float arrays 0..1."""
    c = np.asarray(colors).reshape(-1, 3)
    if c.dtype.kind != "f":
        c = c.astype(float) / 255.0
    u = np.clip(np.round(c * 255.0), 0, 255).astype(np.uint32)
    return ((u[:, 0] << 16) | (u[:, 1] << 8) | u[:, 2]).view(np.float32)


def cloud_layout(n: int, with_color: bool = True) -> tuple[list[tuple[str, int, int]], int]:
    """((name, offset, datatype) per field, point_step) of the clouds this project writes."""
    fields = [("x", 0, FLOAT32), ("y", 4, FLOAT32), ("z", 8, FLOAT32)]
    if with_color:
        fields.append(("rgb", 12, FLOAT32))
    return fields, 16 if with_color else 12


def arrays_to_cloud_bytes(points: np.ndarray, colors: np.ndarray | None) -> bytes:
    """The data blob of an unorganized little-endian x y z [rgb] float32 cloud."""
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    if colors is None:
        return pts.astype("<f4").tobytes()
    if len(colors) != len(pts):
        raise ConversionError(f"{len(pts)} points but {len(colors)} colors")
    rec = np.empty(len(pts), dtype=np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<f4")]))
    rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    rec["rgb"] = pack_rgb(colors)
    return rec.tobytes()
