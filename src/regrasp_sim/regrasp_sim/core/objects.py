"""Objects the robot models: nine generated household-like objects, or a user mesh.

The paper evaluated nine household objects (bounding-box diagonal < 0.31 m); we
generate comparable ones so that every run is reproducible and needs no download.
Each object carries its true surface (for evaluation), per-vertex colors (color
ICP needs color variation), a mass, and a set of convex pieces that the physics
engine uses for contact (hollow vessels stay hollow, so a thin rim stays thin).

Every object's frame is centered on its bounding box; units are meters.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from regrasp_common.core.metrics import sample_surface

# The gripper opens 92 mm; keep a margin for the fingertip pads.
MAX_GRASP_WIDTH = 0.085
# Paper: objects fit in the camera's field of view at 0.5 m.
MAX_DIAGONAL = 0.31
MESH_SUFFIXES = (".stl", ".obj", ".ply")


class ObjectError(ValueError):
    """An object cannot be loaded or does not suit the robot (message says why)."""


@dataclasses.dataclass
class ObjectModel:
    """True shape, appearance and mass of one object (object frame, meters)."""

    name: str
    vertices: np.ndarray            # (N, 3) float64
    faces: np.ndarray               # (M, 3) int64
    vertex_colors: np.ndarray       # (N, 3) float64 in 0..1
    mass: float                     # kg
    convex_pieces: list[np.ndarray]  # point sets whose convex hulls form the collision shape
    source: str = "builtin"         # "builtin", the mesh file path, or the corpus seed and kind
    # Center of mass (object frame) when the surface alone does not give it: a density that
    # is not uniform (corpus), or an open mesh (from the solid `mass_properties` names);
    # None = the centroid of the closed surface.
    com: np.ndarray | None = None
    mass_properties: str = "closed surface"   # the solid whose volume and centroid were used
    repairs: tuple[str, ...] = ()             # what loading fixed in a user mesh

    @property
    def extents(self) -> np.ndarray:
        return self.vertices.max(axis=0) - self.vertices.min(axis=0)

    @property
    def diagonal(self) -> float:
        return float(np.linalg.norm(self.extents))

    @property
    def min_width(self) -> float:
        """Smallest caliper width of the convex hull: the narrowest way to grasp it whole."""
        return minimum_width(self.vertices)

    @property
    def face_colors(self) -> np.ndarray:
        return self.vertex_colors[self.faces].mean(axis=1)

    @property
    def center_of_mass(self) -> np.ndarray:
        """`com` when given, else the centroid of the solid the mesh bounds, uniform density
        (object frame): a bottle's is 26 mm below its box center (the neck is thin), a mug's
        towards its handle."""
        if self.com is not None:
            return np.asarray(self.com, float)
        c = np.asarray(self.to_trimesh().center_mass, float)
        return c if np.all(np.isfinite(c)) else 0.5 * (self.vertices.min(0) + self.vertices.max(0))

    def to_trimesh(self):
        import trimesh
        rgba = np.hstack([self.vertex_colors, np.ones((len(self.vertices), 1))])
        return trimesh.Trimesh(self.vertices, self.faces, vertex_colors=(rgba * 255).astype(np.uint8),
                               process=False)

    def write_mesh(self, path: str | Path) -> Path:
        """Write the true colored mesh (PLY keeps vertex colors; STL/OBJ by suffix)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.to_trimesh().export(str(path))
        return path

    def sample_surface(self, spacing: float = 0.002, seed: int = 0) -> np.ndarray:
        """Points on the true surface at roughly constant density (one per spacing² of
        area), seeded."""
        return sample_surface(self.vertices, self.faces, spacing, seed)

    def check_fits_robot(self, max_diagonal: float = MAX_DIAGONAL,
                         max_width: float = MAX_GRASP_WIDTH) -> None:
        """Raise ObjectError when the camera or the gripper cannot handle the object."""
        if not np.all(np.isfinite(self.vertices)) or len(self.faces) == 0:
            raise ObjectError(f"object '{self.name}': mesh has no faces or non-finite vertices")
        if self.diagonal > max_diagonal:
            raise ObjectError(
                f"object '{self.name}' too big for the camera field of view: bounding-box diagonal "
                f"{self.diagonal:.3f} m > {max_diagonal:.3f} m (meshes must be in meters)")
        if self.min_width > max_width:
            raise ObjectError(
                f"object '{self.name}' too big for the gripper: narrowest width "
                f"{self.min_width * 1000:.1f} mm > {max_width * 1000:.1f} mm")


# ---------------------------------------------------------------------------------------
# geometry helpers

def minimum_width(points: np.ndarray, n_dirs: int = 600) -> float:
    """Min over directions of the point set's extent (caliper width); dense sphere sampling
    plus the hull face normals (the exact minimum is attained at one of them)."""
    pts = np.asarray(points, float)
    dirs = [_fibonacci_sphere(n_dirs)]
    try:
        from scipy.spatial import ConvexHull
        hull = ConvexHull(pts)
        dirs.append(hull.equations[:, :3])
        pts = pts[hull.vertices]
    except Exception:
        pass
    d = np.vstack(dirs)
    proj = pts @ d.T
    return float((proj.max(axis=0) - proj.min(axis=0)).min())


def maximum_width(points: np.ndarray, n_dirs: int = 600) -> float:
    """Max over directions of the point set's extent: how far across the object is at its
    longest (a sphere's diameter, a box's space diagonal)."""
    pts = np.asarray(points, float)
    try:
        from scipy.spatial import ConvexHull
        pts = pts[ConvexHull(pts).vertices]
    except Exception:
        pass
    if len(pts) <= 2000:   # exact: the farthest pair of hull vertices
        d = pts[:, None, :] - pts[None, :, :]
        return float(np.sqrt((d ** 2).sum(axis=2).max()))
    proj = pts @ _fibonacci_sphere(n_dirs).T
    return float((proj.max(axis=0) - proj.min(axis=0)).max())


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = math.pi * (1 + 5 ** 0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)


@dataclasses.dataclass
class _Part:
    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray
    pieces: list[np.ndarray]


def _lathe(profile: Sequence[tuple[float, float]], n_seg: int, color: Callable) -> _Part:
    """Solid of revolution about z from an (r, z) polyline; r == 0 at an end closes it.
    One convex piece per profile band (a convex solid of revolution per band)."""
    prof = np.asarray(profile, float)
    coarse, crings = _revolve(prof, n_seg)
    pieces, carry = [], []
    for a, b in zip(crings[:-1], crings[1:]):
        idx = sorted(set(a) | set(b) | set(carry))
        if np.ptp(coarse[idx][:, 2]) < 1e-6:   # a flat band (a cap): merge it into the next one
            carry = idx
            continue
        pieces.append(coarse[idx])
        carry = []
    if carry:
        pieces[-1] = np.vstack([pieces[-1], coarse[carry]])
    verts, rings = _revolve(_resample(prof), n_seg)
    return _Part(verts, _ring_faces(rings, n_seg), color(verts), pieces)


def _vessel(outer: Sequence[tuple[float, float]], inner: Sequence[tuple[float, float]], n_seg: int,
            color: Callable, n_wedges: int = 12) -> _Part:
    """Hollow vessel (cup, bowl, mug body): outer and inner wall profiles from bottom to rim.

    The collision shape stays hollow: one convex piece per (angular wedge, wall band) and a
    bottom plate, so a thin rim is as thin for the gripper as it looks."""
    outer, inner = np.asarray(outer, float), np.asarray(inner, float)
    prof = np.vstack([[0.0, outer[0, 1]], outer, inner[::-1], [0.0, inner[0, 1]]])
    fine, fine_rings = _revolve(_resample(prof), n_seg)
    verts, rings = _revolve(prof, n_seg)
    n = len(outer)
    out_rings, in_rings = rings[1:1 + n], rings[1 + n:1 + 2 * n][::-1]
    pieces = [verts[sorted(set(rings[0]) | set(out_rings[0]) | set(in_rings[0]) | set(rings[-1]))]]
    step = n_seg // n_wedges
    for j in range(n - 1):
        for w in range(n_wedges):
            ks = [(w * step + k) % n_seg for k in range(step + 1)]
            idx = [r[k] for r in (out_rings[j], out_rings[j + 1], in_rings[j], in_rings[j + 1]) for k in ks]
            pieces.append(verts[idx])
    return _Part(fine, _ring_faces(fine_rings, n_seg), color(fine), pieces)


def _resample(prof: np.ndarray, max_len: float = 0.006) -> np.ndarray:
    """Insert profile points so that color patterns have rings of vertices to live on."""
    out = [prof[0]]
    for a, b in zip(prof[:-1], prof[1:]):
        k = max(int(np.ceil(np.linalg.norm(b - a) / max_len)), 1)
        out += [a + (b - a) * i / k for i in range(1, k + 1)]
    return np.asarray(out)


def _revolve(prof: np.ndarray, n_seg: int) -> tuple[np.ndarray, list[list[int]]]:
    th = np.linspace(0, 2 * math.pi, n_seg, endpoint=False)
    verts, rings = [], []
    for r, z in prof:
        if r <= 1e-9:
            rings.append([len(verts)] * n_seg)
            verts.append([0.0, 0.0, z])
        else:
            start = len(verts)
            rings.append(list(range(start, start + n_seg)))
            verts.extend(np.stack([r * np.cos(th), r * np.sin(th), np.full(n_seg, z)], axis=1).tolist())
    return np.asarray(verts), rings


def _ring_faces(rings: list[list[int]], n_seg: int) -> np.ndarray:
    faces = []
    for a, b in zip(rings[:-1], rings[1:]):
        for k in range(n_seg):
            k2 = (k + 1) % n_seg
            if a[k] != a[k2]:
                faces.append([a[k], a[k2], b[k2]])
            if b[k] != b[k2]:
                faces.append([a[k], b[k2], b[k]])
    return np.asarray(faces, dtype=np.int64)


def _tube(path: np.ndarray, radii: np.ndarray, n_seg: int, color: Callable, n_pieces: int = 6,
          scale_y: float = 1.0) -> _Part:
    """Closed tube swept along a 3-D polyline (handles, banana); ends capped."""
    path = np.asarray(path, float)
    n = len(path)
    tang = np.gradient(path, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    ref = np.array([0.0, 0.0, 1.0]) if abs(tang[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    normals = []
    nrm = np.cross(tang[0], ref)
    nrm /= np.linalg.norm(nrm)
    for t in tang:  # parallel transport keeps the tube untwisted
        nrm = nrm - t * (nrm @ t)
        nrm /= np.linalg.norm(nrm)
        normals.append(nrm)
    normals = np.asarray(normals)
    binorm = np.cross(tang, normals)
    th = np.linspace(0, 2 * math.pi, n_seg, endpoint=False)
    rings = (path[:, None, :] + radii[:, None, None] * (np.cos(th)[None, :, None] * normals[:, None, :]
             + scale_y * np.sin(th)[None, :, None] * binorm[:, None, :]))
    verts = np.vstack([rings.reshape(-1, 3), path[0], path[-1]])
    c0, c1 = len(verts) - 2, len(verts) - 1
    faces = []
    for i in range(n - 1):
        for k in range(n_seg):
            k2 = (k + 1) % n_seg
            a, b, c, d = i * n_seg + k, i * n_seg + k2, (i + 1) * n_seg + k2, (i + 1) * n_seg + k
            faces += [[a, b, c], [a, c, d]]
    for k in range(n_seg):
        k2 = (k + 1) % n_seg
        faces.append([c0, k2, k])
        faces.append([c1, (n - 1) * n_seg + k, (n - 1) * n_seg + k2])
    bounds = np.linspace(0, n - 1, n_pieces + 1).round().astype(int)
    pieces = [rings[a:b + 1].reshape(-1, 3) for a, b in zip(bounds[:-1], bounds[1:])]
    return _Part(verts, np.asarray(faces, np.int64), color(verts), pieces)


def _box(size: Sequence[float], center: Sequence[float], color: Callable, n_div: int = 8) -> _Part:
    """Box with subdivided faces (so color patterns have vertices to live on)."""
    size, center = np.asarray(size, float), np.asarray(center, float)
    verts, faces = [], []
    g = np.linspace(-0.5, 0.5, n_div + 1)
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u_ax, v_ax = [a for a in range(3) if a != axis]
            start = len(verts)
            for u in g:
                for v in g:
                    p = np.zeros(3)
                    p[axis], p[u_ax], p[v_ax] = 0.5 * sign, u, v
                    verts.append(p * size + center)
            for i in range(n_div):
                for j in range(n_div):
                    a = start + i * (n_div + 1) + j
                    b, c, d = a + 1, a + n_div + 2, a + n_div + 1
                    # Outward winding: flips with the sign and the axis order.
                    if (sign > 0) != (axis == 1):
                        faces += [[a, c, b], [a, d, c]]
                    else:
                        faces += [[a, b, c], [a, c, d]]
    verts = np.asarray(verts)
    return _Part(verts, np.asarray(faces, np.int64), color(verts), [verts.copy()])


def _merge(name: str, parts: Sequence[_Part], mass: float) -> ObjectModel:
    verts, faces, cols, pieces, off = [], [], [], [], 0
    for p in parts:
        verts.append(p.vertices)
        faces.append(p.faces + off)
        cols.append(p.colors)
        pieces += p.pieces
        off += len(p.vertices)
    v = np.vstack(verts)
    center = 0.5 * (v.min(axis=0) + v.max(axis=0))
    return ObjectModel(name=name, vertices=v - center, faces=np.vstack(faces).astype(np.int64),
                       vertex_colors=np.clip(np.vstack(cols), 0, 1), mass=mass,
                       convex_pieces=[pc - center for pc in pieces])


# ---------------------------------------------------------------------------------------
# color patterns (functions of the vertex position; deterministic)

def _rgb(hexcode: str) -> np.ndarray:
    return np.array([int(hexcode[i:i + 2], 16) / 255.0 for i in (1, 3, 5)])


def _solid(c: str) -> Callable:
    col = _rgb(c)
    return lambda v: np.tile(col, (len(v), 1))


def _bands(colors: Sequence[str], axis: int, period: float) -> Callable:
    cols = np.array([_rgb(c) for c in colors])
    return lambda v: cols[np.floor(v[:, axis] / period).astype(int) % len(cols)]


def _angular_bands(colors: Sequence[str], n: int, z_period: float | None = None) -> Callable:
    """Sectors around z (optionally shifted every z_period): a label that breaks symmetry."""
    cols = np.array([_rgb(c) for c in colors])

    def f(v):
        k = np.floor((np.arctan2(v[:, 1], v[:, 0]) % (2 * math.pi)) / (2 * math.pi / n)).astype(int)
        if z_period:
            k = k + np.floor(v[:, 2] / z_period).astype(int)
        return cols[k % len(cols)]
    return f


def _checker(colors: Sequence[str], cell: float) -> Callable:
    cols = np.array([_rgb(c) for c in colors])
    return lambda v: cols[np.floor(v / cell).astype(int).sum(axis=1) % len(cols)]


def _label(base: Callable, label: Callable, z_lo: float, z_hi: float) -> Callable:
    def f(v):
        out = base(v)
        sel = (v[:, 2] >= z_lo) & (v[:, 2] <= z_hi)
        out[sel] = label(v[sel])
        return out
    return f


def _spots(base: str, spot: str, centers: np.ndarray, radius: float) -> Callable:
    b, s = _rgb(base), _rgb(spot)

    def f(v):
        d = np.linalg.norm(v[:, None, :] - centers[None], axis=2).min(axis=1)
        return np.where((d < radius)[:, None], s, b)
    return f


# ---------------------------------------------------------------------------------------
# the nine built-in objects

def _mug() -> ObjectModel:
    r, h, t = 0.038, 0.095, 0.004
    body = _vessel([(r, 0), (r, h)], [(r - t, t), (r - t, h)], 48,
                   _label(_solid("#f4efe6"), _angular_bands(["#c0392b", "#2e86c1", "#f1c40f"], 6, 0.03),
                          0.025, 0.075))
    a = np.linspace(-math.pi / 2 * 0.95, math.pi / 2 * 0.95, 24)
    path = np.stack([r - 0.002 + 0.028 * np.cos(a), np.zeros_like(a), h / 2 + 0.033 * np.sin(a)], axis=1)
    handle = _tube(path, np.full(len(a), 0.006), 12, _solid("#1f3a93"), n_pieces=6, scale_y=1.2)
    return _merge("mug", [body, handle], 0.30)


def _box_obj() -> ObjectModel:
    size = (0.06, 0.11, 0.17)
    part = _box(size, (0, 0, 0), _checker(["#e67e22", "#27ae60", "#ecf0f1", "#8e44ad"], 0.028), n_div=10)
    return _merge("box", [part], 0.25)


def _bottle() -> ObjectModel:
    r = 0.034
    prof = [(0, 0), (r * 0.9, 0), (r, 0.006), (r, 0.14), (r * 0.92, 0.16), (0.018, 0.19), (0.013, 0.2),
            (0.013, 0.225), (0.015, 0.226), (0.015, 0.24), (0, 0.24)]
    col = _label(_bands(["#16a085", "#1abc9c"], 2, 0.02), _angular_bands(["#ffffff", "#d35400", "#2c3e50"], 5),
                 0.05, 0.12)
    cap = lambda v: np.where((v[:, 2] > 0.224)[:, None], _rgb("#e74c3c"), col(v))
    return _merge("bottle", [_lathe(prof, 40, cap)], 0.35)


def _can() -> ObjectModel:
    r, h = 0.033, 0.122
    prof = [(0, 0), (0.028, 0), (r, 0.006), (r, h - 0.01), (0.029, h), (0, h)]
    col = _label(_solid("#bdc3c7"), _angular_bands(["#c0392b", "#ffffff", "#c0392b", "#f39c12"], 8, 0.045),
                 0.012, h - 0.014)
    return _merge("can", [_lathe(prof, 40, col)], 0.37)


def _cup() -> ObjectModel:
    rb, rt, h, t = 0.028, 0.040, 0.10, 0.003
    col = _angular_bands(["#f5b7b1", "#5dade2", "#f7dc6f", "#58d68d"], 8, 0.025)
    cup = _vessel([(rb, 0), (rt, h)], [(rb - t, t), (rt - t, h)], 48, col)
    return _merge("cup", [cup], 0.12)


def _bowl() -> ObjectModel:
    a = np.linspace(0, math.pi / 2, 5)
    outer = [(0.04 + 0.035 * math.sin(x), 0.06 * (1 - math.cos(x))) for x in a]
    inner = [(0.036 + 0.035 * math.sin(x), 0.004 + 0.056 * (1 - math.cos(x))) for x in a]
    col = _label(_angular_bands(["#2471a3", "#f0f3f4", "#2471a3", "#e59866"], 10, 0.02),
                 _solid("#f0f3f4"), -1, 0.006)
    return _merge("bowl", [_vessel(outer, inner, 48, col)], 0.22)


def _spray_bottle() -> ObjectModel:
    r = 0.032
    prof = [(0, 0), (r, 0), (r, 0.15), (0.018, 0.165), (0.018, 0.18), (0, 0.18)]
    body = _lathe(prof, 36, _label(_solid("#f8f9f9"), _bands(["#2e86c1", "#a9cce3"], 2, 0.015), 0.03, 0.11))
    head = _box((0.07, 0.03, 0.035), (0.012, 0, 0.198), _solid("#e74c3c"), n_div=4)
    nozzle = _box((0.012, 0.012, 0.012), (0.052, 0, 0.205), _solid("#17202a"), n_div=2)
    trigger = _box((0.012, 0.018, 0.04), (0.036, 0, 0.165), _solid("#f1c40f"), n_div=3)
    return _merge("spray_bottle", [body, head, nozzle, trigger], 0.40)


def _banana() -> ObjectModel:
    s = np.linspace(0, 1, 30)
    ang = (s - 0.5) * 1.5
    rad = 0.11
    path = np.stack([rad * np.sin(ang), np.zeros_like(s), rad * (1 - np.cos(ang))], axis=1)
    radii = 0.004 + 0.015 * np.sin(math.pi * s) ** 0.6
    rng = np.random.default_rng(7)
    centers = path[rng.integers(5, 25, 10)] + rng.normal(0, 0.008, (10, 3))
    col = _spots("#f4d03f", "#6e2c00", centers, 0.007)
    ends = lambda v: np.where((np.linalg.norm(v - path[0], axis=1) < 0.012)[:, None]
                              | (np.linalg.norm(v - path[-1], axis=1) < 0.012)[:, None], _rgb("#4a3b1a"), col(v))
    return _merge("banana", [_tube(path, radii, 16, ends, n_pieces=8, scale_y=0.85)], 0.15)


def _toy_airplane() -> ObjectModel:
    s = np.linspace(0, 1, 20)
    path = np.stack([-0.08 + 0.16 * s, np.zeros_like(s), np.zeros_like(s)], axis=1)
    radii = 0.004 + 0.014 * np.sin(math.pi * np.clip(s * 1.1, 0, 1)) ** 0.4
    fuselage = _tube(path, radii, 16, _bands(["#c0392b", "#ecf0f1"], 0, 0.02), n_pieces=5)
    wing = _box((0.035, 0.16, 0.004), (0.005, 0, 0.0), _checker(["#2874a6", "#f4f6f7"], 0.02), n_div=10)
    tail = _box((0.022, 0.06, 0.003), (-0.068, 0, 0.004), _solid("#2874a6"), n_div=4)
    fin = _box((0.025, 0.003, 0.035), (-0.068, 0, 0.022), _solid("#f39c12"), n_div=4)
    return _merge("toy_airplane", [fuselage, wing, tail, fin], 0.08)


BUILTIN_OBJECTS: dict[str, Callable[[], ObjectModel]] = {
    "mug": _mug, "box": _box_obj, "bottle": _bottle, "can": _can, "cup": _cup, "bowl": _bowl,
    "spray_bottle": _spray_bottle, "banana": _banana, "toy_airplane": _toy_airplane,
}


def list_objects() -> list[str]:
    """Names of the built-in objects."""
    return list(BUILTIN_OBJECTS)


def default_color_pattern(vertices: np.ndarray) -> np.ndarray:
    """Colors for a user mesh without its own: a 3-D checker (2 cm) with varied hues."""
    return _checker(["#d35400", "#2980b9", "#f1c40f", "#27ae60", "#ecf0f1"], 0.02)(vertices)


def _pieces_for_mesh(vertices: np.ndarray, n_slabs: int = 4, surface: np.ndarray | None = None) -> list[np.ndarray]:
    """Approximate convex decomposition of one connected part: overlapping slabs along its
    principal axis (hull of each). Points sampled on the surface fill the slabs between
    far-apart vertices (a cylinder has vertices at its two ends only)."""
    pts = vertices if surface is None else np.vstack([vertices, surface])
    c = pts - pts.mean(axis=0)
    axis = np.linalg.svd(c, full_matrices=False)[2][0]
    t = c @ axis
    edges = np.linspace(t.min(), t.max(), n_slabs + 1)
    pad = 0.05 * (edges[1] - edges[0])   # overlap: no seam between neighbouring slabs
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (t >= lo - pad) & (t <= hi + pad)
        if sel.sum() >= 4 and np.linalg.matrix_rank(c[sel] - c[sel].mean(axis=0), tol=1e-6) == 3:
            out.append(pts[sel])
    return out or [pts]


def repair_mesh(mesh) -> tuple[object, list[str]]:
    """Clean a user's triangle mesh in place of the physics' and evaluation's needs: merge
    duplicate vertices, drop degenerate (zero-area) and duplicate faces and unused vertices,
    make the winding consistent and the normals point outwards (per connected part).
    Returns the mesh and what was fixed (empty when nothing was)."""
    import trimesh
    notes = []
    n_v = len(mesh.vertices)
    mesh.merge_vertices()
    if len(mesh.vertices) < n_v:
        notes.append(f"merged {n_v - len(mesh.vertices)} duplicate vertices")
    keep = mesh.nondegenerate_faces(height=1e-9)
    if not keep.all():
        notes.append(f"removed {int((~keep).sum())} degenerate faces")
        mesh.update_faces(keep)
    uniq = mesh.unique_faces()
    if not uniq.all():
        notes.append(f"removed {int((~uniq).sum())} duplicate faces")
        mesh.update_faces(uniq)
    mesh.remove_unreferenced_vertices()
    flip = _outward_winding(mesh)
    if flip.any():
        faces = np.asarray(mesh.faces).copy()
        faces[flip] = faces[flip][:, ::-1]
        mesh.faces = faces
        notes.append(f"re-oriented {int(flip.sum())} faces (inconsistent or inward winding)")
    return mesh, notes


def _outward_winding(mesh) -> np.ndarray:
    """Which faces to reverse so that neighbours traverse their shared edge in opposite
    directions (a consistent winding) and each connected part's faces point outwards (its
    signed volume about its own centroid positive). Breadth-first over face adjacency."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components
    faces = np.asarray(mesh.faces, np.int64)
    n = len(faces)
    adj = np.asarray(mesh.face_adjacency, np.int64).reshape(-1, 2)
    shared = np.asarray(mesh.face_adjacency_edges, np.int64).reshape(-1, 2)

    def forward(fi, u, v):   # does face fi run u -> v?
        f = faces[fi]
        return np.any((f == u[:, None]) & (np.roll(f, -1, axis=1) == v[:, None]), axis=1)
    # Neighbours that run their shared edge the same way need opposite flips.
    differ = forward(adj[:, 0], shared[:, 0], shared[:, 1]) == forward(adj[:, 1], shared[:, 0], shared[:, 1])
    graph = coo_matrix((np.arange(1, len(adj) + 1), (adj[:, 0], adj[:, 1])), shape=(n, n)).tocsr()
    graph = graph + graph.T
    n_parts, labels = connected_components(graph, directed=False)
    flip = np.zeros(n, bool)
    done = np.zeros(n, bool)
    for root in range(n):
        if done[root]:
            continue
        order, pred = breadth_first_order(graph, root, directed=False, return_predecessors=True)
        done[order] = True
        for fi in order[1:]:
            k = graph[fi, pred[fi]] - 1
            flip[fi] = flip[pred[fi]] ^ bool(differ[k])
    v = np.asarray(mesh.vertices, float)
    oriented = np.where(flip[:, None], faces[:, ::-1], faces)
    for part in range(n_parts):
        sel = labels == part
        tri = v[oriented[sel]]
        tri = tri - tri.reshape(-1, 3).mean(axis=0)
        if np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() < 0:
            flip[sel] = ~flip[sel]
    return flip


def mass_properties(mesh) -> tuple[float, np.ndarray, str]:
    """(volume m^3, centroid, which solid) of what a user mesh bounds, part by part.

    A closed part is its own solid. An open one (a missing lid, a hole) is closed by filling
    its holes with fans when that makes it watertight, and is otherwise replaced by its
    convex hull: the solid a gripper closing on the open surface meets."""
    import trimesh
    parts = mesh.split(only_watertight=False) if mesh.body_count > 1 else [mesh]
    vols, cents, kinds = [], [], set()
    for part in parts:
        if len(part.faces) < 4:
            continue
        solid, kind = part, "closed surface"
        if not part.is_watertight:
            filled = _close_holes(part)
            if filled is not None and filled.is_watertight and filled.volume > 0:
                solid, kind = filled, "surface with its holes closed"
            else:
                solid, kind = part.convex_hull, "convex hull of the open surface"
        vol = float(solid.volume)
        if not np.isfinite(vol) or vol <= 0:   # inside out or flat: the hull is the solid
            solid, kind = part.convex_hull, "convex hull of the open surface"
            vol = float(solid.volume)
        if vol > 0:
            vols.append(vol)
            cents.append(np.asarray(solid.center_mass, float))
            kinds.add(kind)
    if not vols:
        hull = mesh.convex_hull
        return float(hull.volume), np.asarray(hull.center_mass, float), "convex hull of the open surface"
    vols = np.asarray(vols)
    com = (vols[:, None] * np.asarray(cents)).sum(axis=0) / vols.sum()
    kind = ", ".join(sorted(kinds))
    if len(vols) > 1:
        kind = f"{len(vols)} parts: {kind}"
    return float(vols.sum()), com, kind


def _close_holes(part):
    """The part with each boundary loop closed by a fan around the loop's centroid (a lid
    on an open can), or None when its boundary is not a set of simple, flat loops."""
    import trimesh
    f = np.asarray(part.faces, np.int64)
    edges = np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    _, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    boundary = edges[count[inv.ravel()] == 1]
    if len(boundary) == 0 or np.any(count > 2):
        return None
    nxt = {}
    for a, b in boundary:
        if a in nxt:           # two boundary edges leave one vertex: not simple loops
            return None
        nxt[int(a)] = int(b)
    verts, faces = [np.asarray(part.vertices, float)], [f]
    n = len(verts[0])
    while nxt:
        start = next(iter(nxt))
        loop, v = [start], nxt.pop(start)
        while v != start:
            if v not in nxt:
                return None
            loop.append(v)
            v = nxt.pop(v)
        ring = verts[0][loop]
        # Only a flat hole gets a lid: a fan over a bent one (a torn corner) is no solid.
        dev = np.linalg.svd(ring - ring.mean(axis=0), compute_uv=False)
        if dev[-1] / np.sqrt(len(loop)) > 0.01 * max(dev[0] / np.sqrt(len(loop)), 1e-9):
            return None
        c = n
        verts.append(ring.mean(axis=0)[None])
        n += 1
        # The fan runs against the boundary edges' direction: winding stays consistent.
        faces.append(np.array([[loop[(i + 1) % len(loop)], loop[i], c] for i in range(len(loop))]))
    return trimesh.Trimesh(np.vstack(verts), np.vstack(faces), process=False)


def load_mesh_file(path: str | Path, mass: float | None = None, density: float = 400.0) -> ObjectModel:
    """A user mesh (STL/OBJ/PLY, meters). Its own vertex colors are kept when present.

    The mesh is repaired (`repair_mesh`); mass and center of mass come from the solid it
    bounds, or where it is open from that solid closed or its hull (`mass_properties`); the
    collision shape is a convex decomposition of each connected part."""
    path = Path(path).expanduser()
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ObjectError(f"mesh file '{path}': unsupported format '{path.suffix}' "
                          f"(use one of {', '.join(MESH_SUFFIXES)})")
    if not path.is_file():
        raise ObjectError(f"mesh file '{path}' does not exist")
    import trimesh
    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types for malformed files
        raise ObjectError(f"mesh file '{path}' is unreadable: {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ObjectError(f"mesh file '{path}' is unreadable: no triangles found")
    if not np.all(np.isfinite(np.asarray(mesh.vertices, float))):
        raise ObjectError(f"mesh file '{path}' has non-finite vertex coordinates")
    mesh, repairs = repair_mesh(mesh)
    if len(mesh.faces) < 4:
        raise ObjectError(f"mesh file '{path}' has {len(mesh.faces)} faces with any area: not a surface")
    v = np.asarray(mesh.vertices, float)
    center = 0.5 * (v.min(axis=0) + v.max(axis=0))
    v = v - center
    colors = None
    vc = getattr(mesh.visual, "vertex_colors", None) if mesh.visual.kind == "vertex" else None
    if vc is not None and len(vc) == len(v):
        colors = np.asarray(vc[:, :3], float) / 255.0
        if np.ptp(colors, axis=0).max() < 0.05:  # one flat color gives ICP nothing
            colors = None
    if colors is None:
        colors = default_color_pattern(v)
    mesh.vertices = v
    volume, com, solid = mass_properties(mesh)
    if not mesh.is_watertight:
        repairs.append(f"open surface: mass from its {solid}")
    if mass is None:
        mass = float(max(density * volume, 0.02))   # no upper clip: a heavy object is refused by its mass
    pieces = []
    parts = mesh.split(only_watertight=False) if mesh.body_count > 1 else [mesh]
    for part in parts:
        if len(part.faces) < 4 or part.area <= 0:
            continue
        surf = trimesh.sample.sample_surface(part, 400, seed=0)[0]
        pieces += _pieces_for_mesh(np.asarray(part.vertices, float), surface=surf)
    if len(parts) > 1:
        repairs.append(f"{len(parts)} separate parts (one rigid object, one collision shape per part)")
    return ObjectModel(name=path.stem, vertices=v, faces=np.asarray(mesh.faces, np.int64), vertex_colors=colors,
                       mass=mass, convex_pieces=pieces or [v], source=str(path), com=com,
                       mass_properties=solid, repairs=tuple(repairs))


def load_object(name_or_path: str, check: bool = True) -> ObjectModel:
    """A built-in object by name, a development-corpus object (`corpus:i`, see corpus.py),
    or a mesh file by path; checked against the robot's limits."""
    if not name_or_path or not str(name_or_path).strip():
        raise ObjectError("no object given: use a built-in name (%s), corpus:N or a mesh file path"
                          % ", ".join(list_objects()))
    key = str(name_or_path).strip()
    from regrasp_sim.core import corpus   # imports this module: loaded on first use
    if key in BUILTIN_OBJECTS:
        obj = BUILTIN_OBJECTS[key]()
    elif corpus.is_corpus_name(key):
        obj = corpus.load_corpus_object(key)
    elif Path(key).suffix.lower() in MESH_SUFFIXES or "/" in key:
        obj = load_mesh_file(key)
    else:
        raise ObjectError(f"unknown object '{key}': not a built-in name ({', '.join(list_objects())}), "
                          f"a corpus object (corpus:0 .. corpus:{corpus.CORPUS_SIZE - 1}) nor a mesh file path")
    if check:
        obj.check_fits_robot()
    return obj
