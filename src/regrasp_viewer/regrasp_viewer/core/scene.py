"""What the live viewer shows, computed from the session's messages (ROS-free).

Everything is placed in the robot's root frame (base_link), the viewer's world:
- the robot: each link's visual meshes (the URDF's real meshes) at the link's pose for
  the latest joint state (RobotState, Pinocchio);
- the object frame: the holding hand's pose times hand -> object as perception keeps it
  (/regrasp/perception/object_frame), so the model follows the hand;
- the model (object frame) and the current view's cloud (camera frame, placed with the
  joint state it was captured at);
- markers in the object frame (/regrasp/planner/markers: view sphere, candidates, chosen
  handover; /regrasp/perception/markers: views done), as plain primitives.
The viewer node only converts messages into these calls and these results into viser.
"""
from __future__ import annotations

import dataclasses
import hashlib
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from regrasp_common.core.robot import mesh_path, origin_matrix

from .robot_state import RobotState


@dataclasses.dataclass
class Visual:
    link: str
    path: str                 # local mesh file
    origin: np.ndarray        # 4x4 link -> visual
    scale: tuple


@dataclasses.dataclass
class Primitive:
    """One marker as drawn: kind "spheres" (points, one diameter), "lines" (segment end
    points, pairwise), with per-point colors (N, 4) in 0..1, in `frame`."""
    key: tuple                # (source topic, ns, id)
    kind: str
    frame: str
    points: np.ndarray
    colors: np.ndarray
    size: float


def urdf_visuals(urdf: str) -> tuple[list[Visual], list[str]]:
    """Mesh visuals of every link (primitives are not drawn) and the references that were
    skipped (not a local file)."""
    out, skipped = [], []
    for link in ET.fromstring(urdf).findall("link"):
        for vis in link.findall("visual"):
            m = vis.find("geometry/mesh")
            if m is None:
                continue
            path = mesh_path(m.get("filename", ""))
            if path.startswith("package://") or not path.startswith("/"):
                skipped.append(f"{link.get('name')}: {m.get('filename')}")
                continue
            scale = tuple(float(v) for v in m.get("scale", "1 1 1").split())
            out.append(Visual(link.get("name"), path, origin_matrix(vis), scale))
    return out, skipped


# Bump when display_meshes computes something else from the same files: old cache entries
# then stop matching.
DISPLAY_MESH_VERSION = 1


def mesh_cache_dir(setting: str = "") -> Path | None:
    """Where decimated display meshes are kept between starts: `setting` if given, "none" for
    nowhere, else the XDG cache directory."""
    if setting == "none":
        return None
    if setting:
        return Path(setting)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "regrasp" / "display_meshes"


def _cache_key(visuals: list[Visual], max_triangles: int) -> str:
    """The meshes' files (path, size, modification time) and scales, and the budget: a
    changed file or budget is another entry."""
    h = hashlib.sha1(f"v{DISPLAY_MESH_VERSION} {max_triangles}".encode())
    for v in visuals:
        try:
            st = os.stat(v.path)
            h.update(f"{v.path} {st.st_size} {st.st_mtime_ns} {v.scale}".encode())
        except OSError:
            h.update(f"{v.path} missing".encode())
    return h.hexdigest()


def display_meshes(visuals: list[Visual], max_triangles: int,
                   cache_dir: str | Path | None = None) -> tuple[list, list[str]]:
    """The visuals' meshes as the browser draws them: (visual index, vertices (V, 3) in the
    link's visual frame, scaled, faces (F, 3)) per readable mesh, and one message per mesh
    that could not be read. With max_triangles > 0 the meshes together keep at most that
    many triangles (4 per mesh at least), each decimated (quadric error) in proportion to its own count: a page
    without a GPU draws every frame in software, and fewer triangles are also fewer bytes
    to send to each new tab. 0 keeps the full meshes.

    Decimating TALOS's meshes costs seconds of CPU at every start, taken from the session's
    nodes: with `cache_dir`, the result for the same files and budget is read from there
    (written the first time; a cache that cannot be written only costs the time)."""
    path = None
    if cache_dir is not None and max_triangles > 0:
        path = Path(cache_dir) / f"{_cache_key(visuals, max_triangles)}.npz"
        try:
            with np.load(path) as z:
                n = int(z["count"])
                return ([(int(z[f"i{k}"]), z[f"V{k}"], z[f"F{k}"]) for k in range(n)],
                        [str(e) for e in z["errors"]])
        except (OSError, KeyError, ValueError):
            pass
    out, errors = _display_meshes(visuals, max_triangles)
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            arrays = {"count": np.array(len(out)), "errors": np.array(errors, dtype=str)}
            for k, (i, V, F) in enumerate(out):
                arrays.update({f"i{k}": np.array(i), f"V{k}": np.asarray(V, np.float64),
                               f"F{k}": np.asarray(F, np.int64)})
            tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
            np.savez_compressed(tmp, **arrays)
            tmp.replace(path)
        except OSError:
            pass
    return out, errors


def _display_meshes(visuals: list[Visual], max_triangles: int) -> tuple[list, list[str]]:
    import trimesh
    loaded, errors = [], []
    for i, v in enumerate(visuals):
        try:
            m = trimesh.load(v.path, force="mesh")
        except Exception as exc:  # one unreadable mesh: the rest of the robot is still drawn
            errors.append(f"cannot read mesh {v.path}: {exc}")
            continue
        loaded.append((i, np.asarray(m.vertices, float) * np.asarray(v.scale, float), np.asarray(m.faces)))
    total = sum(len(f) for _, _, f in loaded)
    if max_triangles <= 0 or total <= max_triangles:
        return loaded, errors
    import open3d as o3d
    out = []
    for i, V, F in loaded:
        target = max(int(len(F) * max_triangles / total), 4)   # none vanishes: a tetrahedron at least
        if target >= len(F):
            out.append((i, V, F))
            continue
        m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F))
        m = m.simplify_quadric_decimation(target_number_of_triangles=target)
        out.append((i, np.asarray(m.vertices), np.asarray(m.triangles)))
    return out, errors


class SessionScene:
    """The state the viewer draws; every update returns what changed."""

    def __init__(self):
        self.state: RobotState | None = None
        self.visuals: list[Visual] = []
        self.link_poses: dict[str, np.ndarray] = {}
        self.object_parent: str | None = None
        self.hand_to_object = np.eye(4)
        self.model = (np.empty((0, 3)), np.empty((0, 3)))
        self.view_cloud = (np.empty((0, 3)), np.empty((0, 3)))
        self.primitives: dict[tuple, Primitive] = {}
        self._last_view: tuple | None = None     # (stamp, frame, points, colors) awaiting its joint state
        self._view_joint_states: dict = {}

    # -- inputs ------------------------------------------------------------------------
    def set_robot(self, urdf: str) -> list[str]:
        state = RobotState(urdf)       # raises on a bad description; the old robot stays
        self.state = state
        self.visuals, skipped = urdf_visuals(urdf)
        self.link_poses = {}
        return skipped

    def set_joint_state(self, names, positions) -> None:
        if self.state is None:
            return
        self.link_poses = self.state.link_poses(list(names), list(positions))

    def set_object_frame(self, parent: str, T_parent_object: np.ndarray) -> None:
        self.object_parent, self.hand_to_object = parent, np.asarray(T_parent_object, float)

    def set_model(self, points: np.ndarray, colors: np.ndarray | None) -> None:
        self.model = (np.asarray(points, float).reshape(-1, 3), _colors(colors, len(points)))

    def set_view_cloud(self, stamp_ns: int, frame: str, points, colors) -> bool:
        """A view's cloud (sensor frame); placed once its joint state (same stamp) is known."""
        self._last_view = (int(stamp_ns), frame, np.asarray(points, float).reshape(-1, 3),
                           _colors(colors, len(points)))
        return self._place_view()

    def set_view_joint_state(self, stamp_ns: int, names, positions) -> bool:
        self._view_joint_states = {int(stamp_ns): (list(names), list(positions))}
        return self._place_view()

    def set_markers(self, source: str, primitives: list[Primitive], deleted: list[tuple]) -> None:
        for k in deleted:
            if k[1] is None:   # DELETEALL of that source
                self.primitives = {key: p for key, p in self.primitives.items() if key[0] != k[0]}
            self.primitives.pop(k, None)
        for p in primitives:
            self.primitives[p.key] = p

    # -- outputs -----------------------------------------------------------------------
    def object_pose(self) -> np.ndarray | None:
        """T_base_object, or None before the object frame and the robot are known."""
        if self.object_parent is None or self.object_parent not in self.link_poses:
            return None
        return self.link_poses[self.object_parent] @ self.hand_to_object

    def _place_view(self) -> bool:
        if self._last_view is None or self.state is None:
            return False
        stamp, frame, pts, cols = self._last_view
        js = self._view_joint_states.get(stamp)
        if js is None:
            return False
        poses = self.state.link_poses(*js)
        if frame not in poses:
            raise ValueError(f"view cloud frame '{frame}' is not a link of the robot")
        T = poses[frame]
        self.view_cloud = (pts @ T[:3, :3].T + T[:3, 3], cols)
        self._last_view = None
        return True


def _colors(colors, n: int) -> np.ndarray:
    if colors is None:
        return np.full((n, 3), 0.7)
    c = np.asarray(colors, float).reshape(-1, 3)
    return c / 255.0 if c.size and c.max() > 1.0 else c
