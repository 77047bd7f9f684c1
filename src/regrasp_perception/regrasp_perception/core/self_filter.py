"""Self-filter and crop: keep only the points that can belong to the held object.

The hand's own points must never enter the model. The robot's collision
geometry (URDF <collision> meshes and primitives) is placed by forward kinematics at the
capture configuration, and every point closer than `padding` to it -- or inside it --
is removed. The crop keeps a sphere around the expected object and drops the background
beyond it.

Speed: every link's mesh gets, once, a distance grid in its own frame (the mesh never
changes there; a capture only moves its points into the link frame). "Is this point
within t of the link?" is then a trilinear lookup, which is off by at most h*sqrt(3)/2
(distance is 1-Lipschitz); only the few points that close to the threshold get the exact
distance (an Open3D RaycastingScene of that link, also built once), so the answer is the
exact one.

A full Pinocchio model (with the mimic finger joints driven from the gripper joint) is
built here, because the shared RobotModel locks the fingers and the fingertips are
exactly the part of the robot that touches the object.
"""
from __future__ import annotations

import hashlib
import re
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import open3d as o3d
import pinocchio as pin
from regrasp_common.core.robot import GRIPPER_CLOSED, GRIPPER_JOINT, GRIPPER_OPEN, HAND_FRAME, mimic_joints, origin_matrix
from regrasp_common.core.transforms import invert, rotation_angle, transform_points


DEFAULT_LINKS = r".*"   # every link with collision geometry: grippers, forearms, torso, head
# The fingers (fingertips and the phalanges carrying them) touch the object: its
# surface next to a pad is within any
# generous padding of it, so these links get a padding of their own (small).
CONTACT_LINKS = r"gripper_(left|right)_(fingertip_\d|inner_(single|double))_link"
# The hands are modeled by their visual meshes: the collision hulls fill the pads'
# concavities (where the object sits) and are too coarse to register the hand against.
VISUAL_LINKS = r"gripper_(left|right)_.*"
# The gripper halfway between open and closed: where the held object sits when no
# measured position is given.
HALF_CLOSED = 0.5 * (GRIPPER_OPEN + GRIPPER_CLOSED)


@dataclass
class _LinkGeometry:
    link: str
    vertices: np.ndarray     # (V, 3) in the link frame
    triangles: np.ndarray    # (T, 3) uint32

    def __post_init__(self):
        # Bounding sphere in the link frame: cheap culling of links far from the object.
        self.center = 0.5 * (self.vertices.min(axis=0) + self.vertices.max(axis=0))
        self.radius = float(np.linalg.norm(self.vertices - self.center, axis=1).max())
        self.key = hashlib.sha1(np.ascontiguousarray(self.vertices, np.float64).tobytes()
                                + np.ascontiguousarray(self.triangles, np.uint32).tobytes()).hexdigest()

    def grid(self, threshold: float, signed: bool) -> _DistanceGrid:
        step = grid_step(threshold)
        margin = round(threshold + 2.0 * step, 6)
        key = (self.key, step, margin, signed)
        g = _GRIDS.get(key)
        if g is None:
            with _GRIDS_LOCK:
                g = _GRIDS.get(key)
                if g is None:
                    g = _GRIDS[key] = _DistanceGrid(self.vertices, self.triangles, step, margin, signed)
        return g


class _DistanceGrid:
    """Distance (signed: < 0 inside) to one mesh, sampled on a grid in the mesh's frame.

    Built once per mesh, grid step and margin. `within(points, t)` answers exactly
    "distance < t, or inside" for points in the mesh's frame: the trilinear value decides
    where it is farther than the interpolation's error bound from t, the exact distance
    (and, signed, the inside test) decides the rest. Points outside the grid (the mesh's
    box grown by the margin) are at least the margin away.
    """

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray, step: float, margin: float, signed: bool):
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(np.asarray(vertices, np.float32)),
                                 o3d.core.Tensor(np.asarray(triangles, np.uint32)))
        self.step, self.margin, self.signed = float(step), float(margin), signed
        self.lo = np.asarray(vertices, float).min(axis=0) - margin
        hi = np.asarray(vertices, float).max(axis=0) + margin
        self.shape = np.maximum(np.ceil((hi - self.lo) / step).astype(int) + 1, 2)
        axes = [self.lo[k] + step * np.arange(self.shape[k]) for k in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3).astype(np.float32)
        d = self.scene.compute_distance(o3d.core.Tensor(grid)).numpy().astype(np.float32)
        if signed:
            inside = self.scene.compute_occupancy(o3d.core.Tensor(grid), nsamples=3).numpy() > 0.5
            d[inside] *= -1.0
        self.values = d
        self.upper = (self.shape - 1).astype(float)
        # Trilinear interpolation of a 1-Lipschitz function errs by at most h*sqrt(3)/2.
        self.band = 0.5 * np.sqrt(3.0) * step + 1e-5
        self._strides = np.array([self.shape[1] * self.shape[2], self.shape[2], 1])

    def interpolate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(values, in_grid) of points in the mesh frame; values of points outside are inf."""
        u = (points - self.lo) / self.step
        ok = np.all((u >= 0.0) & (u <= self.upper), axis=1)
        out = np.full(len(points), np.inf)
        if not ok.any():
            return out, ok
        u = u[ok]
        i0 = np.minimum(np.floor(u).astype(np.int64), self.shape - 2)
        f = u - i0
        g = 1.0 - f
        base = i0 @ self._strides
        sx, sy, sz = (int(x) for x in self._strides)
        v = self.values
        fx, fy, fz, gx, gy, gz = f[:, 0], f[:, 1], f[:, 2], g[:, 0], g[:, 1], g[:, 2]
        acc = (gx * (gy * (gz * v[base] + fz * v[base + sz]) + fy * (gz * v[base + sy] + fz * v[base + sy + sz]))
               + fx * (gy * (gz * v[base + sx] + fz * v[base + sx + sz])
                       + fy * (gz * v[base + sx + sy] + fz * v[base + sx + sy + sz])))
        out[ok] = acc
        return out, ok

    def within(self, points: np.ndarray, threshold: float) -> np.ndarray:
        """Exact mask: distance < threshold, or (signed) inside the mesh."""
        v, _ = self.interpolate(points)
        out = v < threshold - self.band
        unsure = np.flatnonzero(~out & (v < threshold + self.band))
        if len(unsure):
            q = o3d.core.Tensor(points[unsure].astype(np.float32))
            near = self.scene.compute_distance(q).numpy() < threshold
            if self.signed and not near.all():
                far = np.flatnonzero(~near)
                q = o3d.core.Tensor(points[unsure[far]].astype(np.float32))
                near[far] = self.scene.compute_occupancy(q, nsamples=3).numpy() > 0.5
            out[unsure] = near
        return out


# Grids are pure functions of a mesh, a step and a margin: one process-wide cache serves
# every RobotBody (each ModelBuilder and test builds its own).
_GRIDS: dict = {}
_GRIDS_LOCK = threading.Lock()


def grid_step(threshold: float) -> float:
    """Grid step for a threshold: the exact fallback covers +-0.87 step around it."""
    return float(np.clip(threshold / 3.0, 0.002, 0.005))


def _primitive(geom) -> o3d.geometry.TriangleMesh | None:
    box, cyl, sph = geom.find("box"), geom.find("cylinder"), geom.find("sphere")
    if box is not None:
        sx, sy, sz = (float(v) for v in box.get("size").split())
        return o3d.geometry.TriangleMesh.create_box(sx, sy, sz).translate((-sx / 2, -sy / 2, -sz / 2))
    if cyl is not None:
        return o3d.geometry.TriangleMesh.create_cylinder(float(cyl.get("radius")), float(cyl.get("length")), 24)
    if sph is not None:
        return o3d.geometry.TriangleMesh.create_sphere(float(sph.get("radius")), 12)
    return None


def _mesh_file(filename: str, package_dirs: Sequence[str]) -> Path | None:
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    if filename.startswith("package://"):
        rel = filename[len("package://"):].lstrip("/")
        for d in package_dirs:
            for cand in (Path(d) / rel, Path(d) / rel.split("/", 1)[-1]):
                if cand.is_file():
                    return cand
        return None
    p = Path(filename)
    return p if p.is_file() else None


def _clean(mesh: o3d.geometry.TriangleMesh) -> o3d.geometry.TriangleMesh:
    mesh.remove_duplicated_vertices()
    mesh.remove_degenerate_triangles()
    return mesh


class RobotBody:
    """Collision geometry of the robot, posed by forward kinematics from a joint state."""

    def __init__(self, urdf: str, links: str = DEFAULT_LINKS, package_dirs: Sequence[str] = (),
                 visual_links: str | None = CONTACT_LINKS, hand_links: str = VISUAL_LINKS):
        """Filter geometry: <collision> of the links matching `links`, except <visual> for
        `visual_links` (the fingers: their collision hulls fill the pads' concavities where
        the object sits). Hand geometry (<visual> of `hand_links`) is kept apart, to
        register the holding hand against its points."""
        self.model = pin.buildModelFromXML(urdf)
        self.data = self.model.createData()
        root = ET.fromstring(urdf)
        self.mimic = mimic_joints(urdf)
        pattern = re.compile(links)
        visual = re.compile(visual_links) if visual_links else None
        hand = re.compile(hand_links)
        self.skipped: list[str] = []
        self.geometry: list[_LinkGeometry] = []
        self.hand_geometry: list[_LinkGeometry] = []
        for link in root.iter("link"):
            name = link.get("name")
            if not self.model.existFrame(name):
                continue
            if pattern.fullmatch(name):
                kind = "visual" if visual is not None and visual.fullmatch(name) else "collision"
                self.geometry += self._load(link, kind, package_dirs)
            if hand.fullmatch(name):
                self.hand_geometry += self._load(link, "visual", package_dirs)
        if not self.geometry:
            raise ValueError("no collision geometry found for links matching '%s'" % links)
        self._frame_ids = {g.link: self.model.getFrameId(g.link) for g in self.geometry + self.hand_geometry}
        self._samples: dict = {}
        self._scene_cache: dict = {}
        self._rule_cache: dict = {}
        self._poses_key, self._poses = None, {}
        self._idx_q = {self.model.names[j]: self.model.joints[j].idx_q
                       for j in range(1, self.model.njoints) if self.model.joints[j].nq == 1}

    def _load(self, link, kind: str, package_dirs) -> list:
        out = []
        name = link.get("name")
        for col in link.findall(kind):
            geom = col.find("geometry")
            if geom is None:
                continue
            mesh, scale = None, np.ones(3)
            m = geom.find("mesh")
            if m is not None:
                path = _mesh_file(m.get("filename", ""), package_dirs)
                if path is None:
                    self.skipped.append(f"{name}: mesh '{m.get('filename')}' not found")
                    continue
                mesh = o3d.io.read_triangle_mesh(str(path))
                scale = np.array([float(v) for v in m.get("scale", "1 1 1").split()])
            else:
                mesh = _primitive(geom)
            if mesh is None or len(mesh.triangles) == 0:
                continue
            mesh = _clean(mesh)
            v = np.asarray(mesh.vertices) * scale
            tri = np.asarray(mesh.triangles, dtype=np.uint32)
            if np.prod(np.sign(scale)) < 0:          # a mirrored mesh flips its winding
                tri = tri[:, ::-1].copy()
            out.append(_LinkGeometry(name, transform_points(origin_matrix(col), v), tri))
        return out

    @property
    def links(self) -> list[str]:
        return sorted({g.link for g in self.geometry})

    def configuration(self, names: Sequence[str], positions: Sequence[float]) -> np.ndarray:
        """Full q (mimic finger joints follow their gripper joint)."""
        q = pin.neutral(self.model)
        given = dict(zip(names, map(float, positions)))
        for n, i in self._idx_q.items():
            if n in given:
                q[i] = given[n]
        for n, (src, mul, off) in self.mimic.items():
            if n in self._idx_q and src in given:
                q[self._idx_q[n]] = mul * given[src] + off
        return q

    def link_poses(self, names: Sequence[str], positions: Sequence[float],
                   correction: tuple[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        """Link poses in the base frame; correction = (regex, C) left-multiplies C onto the
        matching links (a measured correction of the holding hand's kinematic pose)."""
        key = (tuple(names), np.asarray(positions, float).tobytes())
        if key != self._poses_key:     # one capture asks several times: forward kinematics once
            pin.framesForwardKinematics(self.model, self.data, self.configuration(names, positions))
            self._poses = {l: self.data.oMf[f].homogeneous.copy() for l, f in self._frame_ids.items()}
            for T in self._poses.values():
                T.setflags(write=False)
            self._poses_key = key
        out = dict(self._poses)
        if correction is not None:
            pat, C = re.compile(correction[0]), correction[1]
            for l in out:
                if pat.fullmatch(l):
                    out[l] = C @ out[l]
        return out

    def surface_samples(self, names: Sequence[str], positions: Sequence[float], links: str,
                        spacing: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
        """Seeded surface samples (points, normals) of the selected links in the base frame."""
        from regrasp_common.core.metrics import sample_surface
        poses = self.link_poses(names, positions)
        pat = re.compile(links)
        pts, nrm = [], []
        for k, g in enumerate(self.hand_geometry):
            if not pat.fullmatch(g.link):
                continue
            cache = self._samples.get((k, spacing))
            if cache is None:
                p, fi = sample_surface(g.vertices, g.triangles.astype(np.int64), spacing, seed=k, return_faces=True)
                tri = g.vertices[g.triangles[fi].astype(np.int64)]
                n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
                n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
                cache = self._samples[(k, spacing)] = (p, n)
            T = poses[g.link]
            pts.append(transform_points(T, cache[0]))
            nrm.append(cache[1] @ T[:3, :3].T)
        if not pts:
            return np.empty((0, 3)), np.empty((0, 3))
        return np.vstack(pts), np.vstack(nrm)

    def posed_mesh(self, names: Sequence[str], positions: Sequence[float], links: str | None = None,
                   near: tuple[np.ndarray, float] | None = None,
                   correction: tuple[str, np.ndarray] | None = None,
                   hand: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(vertices, triangles) of the selected links in the base frame; with near =
        (center, radius) only the geometry whose bounding sphere reaches that sphere;
        hand=True: the hands' visual geometry instead of the filter geometry."""
        poses = self.link_poses(names, positions, correction)
        pat = re.compile(links) if links else None
        verts, tris, n = [], [], 0
        for g in (self.hand_geometry if hand else self.geometry):
            if pat is not None and not pat.fullmatch(g.link):
                continue
            if near is not None:
                c = transform_points(poses[g.link], g.center[None])[0]
                if np.linalg.norm(c - near[0]) > near[1] + g.radius:
                    continue
            verts.append(transform_points(poses[g.link], g.vertices))
            tris.append(g.triangles + n)
            n += len(g.vertices)
        if not verts:
            return np.empty((0, 3)), np.empty((0, 3), np.uint32)
        return np.vstack(verts), np.vstack(tris).astype(np.uint32)

    def within(self, points_base: np.ndarray, names: Sequence[str], positions: Sequence[float],
               thresholds: Sequence[tuple[str, float]], correction: tuple[str, np.ndarray] | None = None,
               hand: bool = False, signed: bool = True, poses: dict | None = None,
               exact: bool = True) -> np.ndarray:
        """Mask of base-frame points within a link's threshold of it (signed: or inside it).

        thresholds: (regex, t) pairs, the first whose regex matches a link gives its t (no
        match: the link is left out). Same answer as thresholding signed_distance, but each
        link is culled by its bounding sphere and answered from its cached distance grid.
        exact=False: the grid's interpolated distance alone decides (off by at most
        0.87 grid steps near the threshold), for a threshold that is only a rough gate.
        """
        points_base = np.asarray(points_base, dtype=float).reshape(-1, 3)
        out = np.zeros(len(points_base), bool)
        if len(points_base) == 0:
            return out
        if poses is None:
            poses = self.link_poses(names, positions, correction)
        key = (hand, tuple((r, float(t)) for r, t in thresholds))
        selected = self._rule_cache.get(key)
        if selected is None:
            rules = [(re.compile(r), float(t)) for r, t in thresholds]
            selected = []
            for g in (self.hand_geometry if hand else self.geometry):
                t = next((t for pat, t in rules if pat.fullmatch(g.link)), None)
                if t is not None and t > 0:
                    selected.append((g, t))
            self._rule_cache[key] = selected
        lo, hi = points_base.min(axis=0), points_base.max(axis=0)
        pc, pr = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
        todo = None
        for g, t in selected:
            T = poses[g.link]
            c = T[:3, :3] @ g.center + T[:3, 3]
            if np.linalg.norm(c - pc) > pr + g.radius + t:      # the link is far from every point
                continue
            todo = np.flatnonzero(~out) if todo is None else todo[~out[todo]]
            if not len(todo):
                break
            d = points_base[todo] - c
            cand = todo[np.einsum("ij,ij->i", d, d) <= (g.radius + t) ** 2]
            if not len(cand):
                continue
            local = (points_base[cand] - T[:3, 3]) @ T[:3, :3]     # base -> link frame
            grid = g.grid(t, signed)
            out[cand[grid.within(local, t) if exact else grid.interpolate(local)[0] < t]] = True
        return out

    def signed_distance(self, points_base: np.ndarray, names: Sequence[str], positions: Sequence[float],
                        links: str | None = None, inside_depth: float = 0.03,
                        correction: tuple[str, np.ndarray] | None = None, signed: bool = True,
                        hand: bool = False, inside_from: float = 0.0, anchor: str | None = None) -> np.ndarray:
        """Signed distance (m, < 0 inside) of base-frame points to the posed geometry.

        Without anchor, one scene per call holds the geometry near the points. With an
        anchor link, the scene is built in that link's frame and reused while the selected
        links do not move relative to it (the holding hand's parts during a grasp: only the
        gripper joint moves them), so a capture only moves its points into that frame.
        The inside test (ray parity, 3 rays vote) runs only on points between inside_from
        and inside_depth from a surface: observed points are surfaces, so a robot point can
        only be 'inside' by the sensor noise or the collision mesh's inflation.
        """
        points_base = np.asarray(points_base, dtype=float).reshape(-1, 3)
        if len(points_base) == 0:
            return np.empty(0)
        if anchor is None:
            lo, hi = points_base.min(axis=0), points_base.max(axis=0)
            near = (0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo)) + inside_depth)
            v, t = self.posed_mesh(names, positions, links, near=near, correction=correction, hand=hand)
            if len(t) == 0:
                return np.full(len(points_base), np.inf)
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(t))
            q = points_base.astype(np.float32)
        else:
            scene, T_anchor = self._anchored_scene(names, positions, links, correction, hand, anchor)
            if scene is None:
                return np.full(len(points_base), np.inf)
            q = transform_points(invert(T_anchor), points_base).astype(np.float32)
        # Points outside every selected part's bounding sphere (+ inside_depth) are far:
        # a numpy test spares them the (much dearer) exact query.
        spheres = self._spheres(names, positions, links, correction, hand,
                                None if anchor is None else invert(T_anchor))
        near_any = np.zeros(len(q), bool)
        for c, r in spheres:
            near_any |= np.einsum("ij,ij->i", q - c, q - c) <= (r + inside_depth) ** 2
        d = np.full(len(q), np.inf)
        idx = np.flatnonzero(near_any)
        if len(idx) == 0:
            return d
        qn = q[idx]
        dn = scene.compute_distance(o3d.core.Tensor(qn)).numpy().astype(float)
        # Points nearer than inside_from are decided without the sign (the caller removes them).
        test = (dn >= inside_from) & (dn < inside_depth) if signed else np.zeros(len(dn), bool)
        if test.any():
            inside = scene.compute_occupancy(o3d.core.Tensor(qn[test]), nsamples=3).numpy() > 0.5
            dn[np.flatnonzero(test)[inside]] *= -1.0
        d[idx] = dn
        return d

    def _spheres(self, names, positions, links, correction, hand, to_frame):
        poses = self.link_poses(names, positions, correction)
        pat = re.compile(links) if links else None
        out = []
        for g in (self.hand_geometry if hand else self.geometry):
            if pat is not None and not pat.fullmatch(g.link):
                continue
            T = poses[g.link] if to_frame is None else to_frame @ poses[g.link]
            out.append((T[:3, :3] @ g.center + T[:3, 3], g.radius))
        return out

    def _anchored_scene(self, names, positions, links, correction, hand, anchor):
        poses = self.link_poses(names, positions, correction)
        T_anchor = poses.get(anchor)
        if T_anchor is None:
            pin.framesForwardKinematics(self.model, self.data, self.configuration(names, positions))
            T_anchor = self.data.oMf[self.model.getFrameId(anchor)].homogeneous.copy()
            if correction is not None and re.fullmatch(correction[0], anchor):
                T_anchor = correction[1] @ T_anchor
        pat = re.compile(links) if links else None
        inv_anchor = invert(T_anchor)
        geoms = [(k, g) for k, g in enumerate(self.hand_geometry if hand else self.geometry)
                 if pat is None or pat.fullmatch(g.link)]
        if not geoms:
            return None, T_anchor
        rel = [inv_anchor @ poses[g.link] for _, g in geoms]
        key = (hand, links, anchor, np.round(np.array(rel), 6).tobytes())
        scene = self._scene_cache.get(key)
        if scene is None:
            verts, tris, n = [], [], 0
            for (_, g), R in zip(geoms, rel):
                verts.append(transform_points(R, g.vertices))
                tris.append(g.triangles + n)
                n += len(g.vertices)
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3d.core.Tensor(np.vstack(verts).astype(np.float32)),
                                o3d.core.Tensor(np.vstack(tris).astype(np.uint32)))
            if len(self._scene_cache) > 16:
                self._scene_cache.pop(next(iter(self._scene_cache)))
            self._scene_cache[key] = scene
        return scene, T_anchor

    def grasp_center_in_hand(self, arm: str, gripper_position: float = HALF_CLOSED) -> np.ndarray:
        """Point between the fingertips, in the hand frame: where the held object is
        (default: gripper half closed)."""
        hand = HAND_FRAME[arm]
        tips = [g for g in self.geometry if re.fullmatch(rf"gripper_{arm}_fingertip_\d_link", g.link)]
        names = [GRIPPER_JOINT[arm]]
        if not tips or not self.model.existFrame(hand):
            return np.zeros(3)
        pin.framesForwardKinematics(self.model, self.data, self.configuration(names, [gripper_position]))
        T_hand_inv = invert(self.data.oMf[self.model.getFrameId(hand)].homogeneous)
        cents = [transform_points(T_hand_inv @ self.data.oMf[self._frame_ids[g.link]].homogeneous,
                                  g.vertices).mean(axis=0) for g in tips]
        return np.mean(cents, axis=0)


class SelfFilter:
    """Remove robot points (padded geometry) and crop to a sphere.

    Two paddings: `padding` for the robot at large (covers kinematic error and the
    collision meshes' difference to the visible surface), `contact_padding` for the
    fingers that touch the object (a large one would eat the object around the pads).
    A small padding only works if the fingers are where the points say they are, so the
    holding hand's kinematic pose is first corrected by registering its meshes to the
    points around it (point-to-plane ICP with a robust kernel, bounded correction).
    """

    def __init__(self, body: RobotBody, padding: float = 0.015, contact_padding: float = 0.002,
                 contact_links: str = CONTACT_LINKS, register_hand: bool = True,
                 max_hand_correction: float = 0.01, hand_points: int = 1000):
        self.body = body
        self.padding = float(padding)
        self.contact_padding = float(contact_padding)
        self.contact_links = contact_links
        self.register_hand = register_hand
        self.max_hand_correction = max_hand_correction
        # The fit is sensitive to the subsample (500 points moved it by up to 3 mm): 1000.
        self.hand_points = int(hand_points)
        self._other_links = f"(?!(?:{contact_links})$).*"
        self.last_hand_correction = np.eye(4)

    def hand_correction(self, points_base: np.ndarray, names: Sequence[str], positions: Sequence[float],
                        arm: str, camera: np.ndarray | None = None) -> np.ndarray:
        """Rigid correction (base frame) of the hand's kinematic pose that fits its points.

        With the camera position, the hand's samples facing away from it are left out: no
        point can lie on them, and a point on a thin finger was otherwise pulled to its
        back side (and the target's KD-tree, rebuilt every capture, is half as big)."""
        reg = o3d.pipelines.registration
        links = rf"gripper_{arm}_.*"
        # Only points near the hand matter: a cheap sphere test first.
        poses = self.body.link_poses(names, positions)
        hand = [g for g in self.body.hand_geometry if re.fullmatch(links, g.link)]
        if not hand:
            return np.eye(4)
        centers = np.array([poses[g.link][:3, :3] @ g.center + poses[g.link][:3, 3] for g in hand])
        c = centers.mean(axis=0)
        r = max(np.linalg.norm(cc - c) + g.radius for cc, g in zip(centers, hand)) + 0.012
        cand = points_base[np.einsum("ij,ij->i", points_base - c, points_base - c) <= r * r]
        if len(cand) < 100:
            return np.eye(4)
        # A rough gate (the grid's distance, +-3.5 mm at 12 mm): which points fit the hand.
        near = cand[self.body.within(cand, names, positions, [(links, 0.012)], hand=True, signed=False,
                                     poses=poses, exact=False)]
        if len(near) < 100:
            return np.eye(4)
        if len(near) > self.hand_points:   # a fixed, even subsample: deterministic and cheap
            near = near[np.linspace(0, len(near) - 1, self.hand_points).astype(int)]
        tp, tn = self.body.surface_samples(names, positions, links, spacing=0.004)
        # Samples farther than the correspondence distance (1 cm) plus the largest accepted
        # correction (1 cm) from every point can never be matched: a box test drops most.
        lo, hi = near.min(axis=0) - 0.02, near.max(axis=0) + 0.02
        box = np.all((tp >= lo) & (tp <= hi), axis=1)
        if camera is not None:   # the camera sees no surface that faces away from it
            box &= np.einsum("ij,ij->i", tn, np.asarray(camera, float) - tp) > 0
        tp, tn = tp[box], tn[box]
        tgt = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(tp))
        tgt.normals = o3d.utility.Vector3dVector(tn)
        src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(near))
        def fit(init, distance, k, iterations):
            est = reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=k))
            r = reg.registration_icp(src, tgt, distance, init, est, reg.ICPConvergenceCriteria(max_iteration=iterations))
            # ICP moved the points onto the mesh; the hand is the inverse of that motion.
            C = invert(np.asarray(r.transformation))
            # Bounded at the base origin, 0.6 m from the hand: this also keeps the tilt small (the
            # fit can tilt wrongly by 2-5 deg where the points show only part of the hand).
            plausible = (r.fitness >= 0.5 and np.linalg.norm(C[:3, 3]) <= self.max_hand_correction
                         and rotation_angle(C) <= np.radians(5.0))
            return C, np.asarray(r.transformation), plausible

        C, T, ok = fit(np.eye(4), 0.01, 0.004, 20)
        if not ok:
            # More than ~1 cm off (5 mrad encoder bias: up to 12 mm at the hand), the fine fit
            # has no correspondences to go on and tilts: a wide one first, then the fine one.
            _, T, _ = fit(np.eye(4), 0.025, 0.01, 15)
            C, T, ok = fit(T, 0.01, 0.004, 20)
        return C if ok else np.eye(4)

    def robot_mask(self, points_base: np.ndarray, names: Sequence[str], positions: Sequence[float],
                   holding_arm: str | None = None, camera: np.ndarray | None = None) -> np.ndarray:
        """True where a point lies on (within padding of, or inside) the robot. camera: the
        sensor's position (base frame), if known: the hand registration then only matches
        the points to the hand's surfaces that face it."""
        points_base = np.asarray(points_base, dtype=float).reshape(-1, 3)
        if len(points_base) == 0:
            return np.zeros(0, bool)
        corr = None
        self.last_hand_correction = np.eye(4)
        if self.register_hand and holding_arm is not None:
            C = self.hand_correction(points_base, names, positions, holding_arm, camera)
            self.last_hand_correction = C
            corr = (rf"gripper_{holding_arm}_.*", C)
        # The fingers touching the object get their own (small) padding, the rest the large one.
        rules = [(self.contact_links, self.contact_padding), (".*", self.padding)]
        return self.body.within(points_base, names, positions, rules, correction=corr)

    @staticmethod
    def sphere_mask(points: np.ndarray, center: np.ndarray, radius: float) -> np.ndarray:
        d = points - np.asarray(center, float)
        return np.einsum("ij,ij->i", d, d) <= radius * radius
