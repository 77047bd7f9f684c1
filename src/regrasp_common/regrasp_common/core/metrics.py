"""How good is the model? (docs/architecture.md; ROS-free, used by the executive, the
perception benchmark and the planner's Table I, and sampling for the planner's finish rule.)

All metrics compare the observed cloud with the TRUE surface, both in the object frame
(the true mesh mapped there with the sim's initial grasp -- evaluation only):

* coverage at τ -- the paper's shape ratio (Algorithm 4): fraction of true-surface samples
  (constant density, outer surface only: faces buried inside other parts are dropped)
  with an observed point within τ;
* Chamfer-L1 -- mean of accuracy (observed -> true surface, exact point-to-mesh distance)
  and completeness (true samples -> nearest observed point), in mm;
* F-score at τ -- harmonic mean of precision (observed points within τ of the surface)
  and recall (= coverage at τ).

Plus, for the benchmark's box: side lengths from the observed faces and the RMS distance
of the observed points to the true surface (the paper's real-robot box numbers).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import cKDTree

from .transforms import transform_points


@dataclass
class Metrics:
    coverage: float          # 0..1
    chamfer_l1_mm: float
    f_score: float           # 0..1
    precision: float
    recall: float
    accuracy_mm: float       # mean observed -> surface
    completeness_mm: float   # mean surface sample -> observed
    tau_mm: float
    observed_points: int
    surface_samples: int

    def as_dict(self) -> dict:
        return asdict(self)


def sample_surface(vertices: np.ndarray, faces: np.ndarray, spacing: float = 0.002, seed: int = 0,
                   return_faces: bool = False, outer_only: bool = False, max_count: int | None = None,
                   count: int | None = None):
    """Points on a mesh at roughly constant density (one per spacing² of area, rounded
    down, at most max_count; exactly `count` when given), seeded: faces drawn by area, then uniform barycentric points.

    The one sampler of the workspace (the sim's reset grasps, the planner's finish rule, the
    metrics).  trimesh.sample.sample_surface does the same with another random stream:
    switching to it would change every seeded reset grasp of the benchmark objects, so it
    waits for a change that re-runs the benchmark.

    outer_only drops samples on faces buried inside other parts of the mesh (see
    outer_surface_mask): a true surface made of overlapping parts has no outside there."""
    v = np.asarray(vertices, float).reshape(-1, 3)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    if len(f) == 0:
        return (np.zeros((0, 3)), np.zeros(0, np.int64)) if return_faces else np.zeros((0, 3))
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    n = max(int(area.sum() / spacing ** 2), 1) if count is None else max(int(count), 1)
    if max_count is not None:
        n = min(n, int(max_count))
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(tri), size=n, p=area / area.sum())
    a, b = rng.random((2, n))
    flip = a + b > 1
    a[flip], b[flip] = 1 - a[flip], 1 - b[flip]
    t = tri[idx]
    pts = t[:, 0] + a[:, None] * (t[:, 1] - t[:, 0]) + b[:, None] * (t[:, 2] - t[:, 0])
    if outer_only:
        keep = outer_surface_mask(v, f, pts, idx)
        pts, idx = pts[keep], idx[keep]
    return (pts, idx) if return_faces else pts


def winding_number(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                   chunk_elements: int = 2_000_000) -> np.ndarray:
    """Generalized winding number of a triangle mesh at each point (Van Oosterom-Strackee
    solid angles): ±1 inside a closed part, 0 outside, summed over overlapping parts."""
    q = np.asarray(points, float).reshape(-1, 3)
    tri = np.asarray(vertices, float)[np.asarray(faces, np.int64)]
    out = np.zeros(len(q))
    step = max(1, chunk_elements // max(len(tri), 1))
    for i in range(0, len(q), step):
        a, b, c = (tri[None, :, k, :] - q[i:i + step, None, :] for k in range(3))
        la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
        det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
        div = (la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + np.einsum("ijk,ijk->ij", a, c) * lb
               + np.einsum("ijk,ijk->ij", b, c) * la)
        out[i:i + step] = np.arctan2(det, div).sum(axis=1) / (2.0 * np.pi)
    return out


def mesh_components(vertices: np.ndarray, faces: np.ndarray, weld: float = 1e-7) -> np.ndarray:
    """Connected-component label of each face (vertices welded by position)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    f = np.asarray(faces, np.int64)
    _, vid = np.unique(np.round(np.asarray(vertices, float) / weld).astype(np.int64), axis=0,
                       return_inverse=True)
    e = vid.reshape(-1)[f]
    rows, cols = np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 2]]
    n = int(vid.max()) + 1 if len(vid) else 0
    _, label = connected_components(coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)), directed=False)
    return label[e[:, 0]]


def outer_surface_mask(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray, face_index: np.ndarray,
                       offset: float = 0.001) -> np.ndarray:
    """Which surface samples lie on the outside of the solid.

    A mesh built from overlapping closed parts (a wing through a fuselage, a handle into
    a mug) has faces inside other parts that no camera can ever see; counting them would
    cap coverage below 1. A sample is buried when the point `offset` off its face, on the
    face's outer side, is inside another connected part (|winding number| > 1/2). That
    also catches faces pressed flat against another part. A single-part mesh (most user
    meshes) keeps every sample."""
    v, f = np.asarray(vertices, float), np.asarray(faces, np.int64)
    pts, idx = np.asarray(points, float).reshape(-1, 3), np.asarray(face_index, np.int64)
    keep = np.ones(len(pts), bool)
    if len(pts) == 0 or len(f) == 0:
        return keep
    label = mesh_components(v, f)
    parts = np.unique(label)
    if len(parts) < 2:
        return keep
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-15)
    # Orient each part's normals outwards: a closed part's winding number is +1 or -1 inside.
    for p in parts:
        fp = np.flatnonzero(label == p)
        inner = tri[fp].mean(axis=1) - 1e-4 * n[fp]
        if np.median(winding_number(inner[:64], v, f[fp])) < 0:
            n[fp] = -n[fp]
    probe = pts + offset * n[idx]
    own = label[idx]
    for p in parts:
        fp = np.flatnonzero(label == p)
        lo, hi = tri[fp].reshape(-1, 3).min(axis=0), tri[fp].reshape(-1, 3).max(axis=0)
        cand = np.flatnonzero(keep & (own != p) & np.all((probe >= lo) & (probe <= hi), axis=1))
        if len(cand):
            keep[cand[np.abs(winding_number(probe[cand], v, f[fp])) > 0.5]] = False
    return keep


def point_to_mesh_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Exact unsigned distance of each point to the triangle mesh (m)."""
    if len(points) == 0:
        return np.empty(0)
    import open3d as o3d   # imported here: the users of sample_surface (sim, planner) need no Open3D
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(vertices, np.float32)),
                        o3d.core.Tensor(np.asarray(faces, np.uint32)))
    return scene.compute_distance(o3d.core.Tensor(np.asarray(points, np.float32))).numpy().astype(float)


def mesh_in_object_frame(vertices: np.ndarray, T_object_mesh: np.ndarray | None) -> np.ndarray:
    return np.asarray(vertices, float) if T_object_mesh is None else transform_points(T_object_mesh, vertices)


def evaluate(observed: np.ndarray, vertices: np.ndarray, faces: np.ndarray, tau: float = 0.005,
             spacing: float = 0.002, T_object_mesh: np.ndarray | None = None, seed: int = 0,
             surface_samples: np.ndarray | None = None) -> Metrics:
    """Coverage, Chamfer-L1 and F-score of observed points (object frame) vs the true mesh.

    T_object_mesh maps mesh coordinates into the object frame; surface_samples (already in
    the object frame) can be given to evaluate several clouds on the same samples.
    """
    observed = np.asarray(observed, float).reshape(-1, 3)
    v = mesh_in_object_frame(vertices, T_object_mesh)
    samples = sample_surface(v, faces, spacing, seed, outer_only=True) if surface_samples is None \
        else np.asarray(surface_samples)
    if len(observed) == 0:
        return Metrics(0.0, float("inf"), 0.0, 0.0, 0.0, float("inf"), float("inf"), tau * 1000, 0, len(samples))
    d_obs = point_to_mesh_distance(observed, v, faces)
    d_true, _ = cKDTree(observed).query(samples)
    precision = float(np.mean(d_obs <= tau))
    recall = float(np.mean(d_true <= tau))
    f = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    acc, comp = float(d_obs.mean()), float(d_true.mean())
    return Metrics(coverage=recall, chamfer_l1_mm=500.0 * (acc + comp), f_score=f, precision=precision,
                   recall=recall, accuracy_mm=acc * 1000, completeness_mm=comp * 1000, tau_mm=tau * 1000,
                   observed_points=len(observed), surface_samples=len(samples))


def coverage(observed: np.ndarray, surface_samples: np.ndarray, tau: float = 0.005) -> float:
    """Algorithm 4's test: fraction of true samples with an observed point within tau."""
    if len(observed) == 0:
        return 0.0
    d, _ = cKDTree(np.asarray(observed, float)).query(np.asarray(surface_samples, float))
    return float(np.mean(d <= tau))


def chamfer_l1(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Chamfer-L1 between two clouds (m): mean of both nearest-neighbour means."""
    if len(a) == 0 or len(b) == 0:
        return float("inf")
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    return 0.5 * (float(da.mean()) + float(db.mean()))


def surface_rms(observed: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                T_object_mesh: np.ndarray | None = None) -> float:
    """RMS distance of observed points to the true surface (m)."""
    d = point_to_mesh_distance(observed, mesh_in_object_frame(vertices, T_object_mesh), faces)
    return float(np.sqrt(np.mean(d ** 2))) if len(d) else float("inf")


def box_side_lengths(observed_in_box: np.ndarray, half_extents: np.ndarray, band: float = 0.006,
                     trim: float = 0.004) -> np.ndarray:
    """Side lengths of a box measured from its observed faces (m), in the box's axes.

    For each axis the points near the two faces normal to it (within band of the true
    plane, away from the edges by trim) are averaged along that axis; the side length is
    the distance between the two means -- a plane fit, robust to the edges' rounding.
    """
    p = np.asarray(observed_in_box, float)
    h = np.asarray(half_extents, float)
    out = np.full(3, np.nan)
    for k in range(3):
        others = [j for j in range(3) if j != k]
        inner = np.all(np.abs(p[:, others]) < h[others] - trim, axis=1)
        hi = inner & (np.abs(p[:, k] - h[k]) < band)
        lo = inner & (np.abs(p[:, k] + h[k]) < band)
        if hi.sum() >= 10 and lo.sum() >= 10:
            out[k] = p[hi, k].mean() - p[lo, k].mean()
    return out


def align_to_mesh(observed: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                  max_distance: float = 0.01, iterations: int = 50) -> np.ndarray:
    """Best rigid fit (point-to-plane ICP) of the observed cloud to the true surface.

    Evaluation only: separates the model's internal quality from where the first view
    (which defines the object frame) happened to put it.
    """
    import open3d as o3d
    v, f = np.asarray(vertices, float), np.asarray(faces, np.int64)
    pts, idx = sample_surface(v, f, spacing=0.0015, seed=0, return_faces=True)
    tri = v[f[idx]]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    target.normals = o3d.utility.Vector3dVector(n)
    src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(observed, float)))
    reg = o3d.pipelines.registration
    r = reg.registration_icp(src, target, max_distance, np.eye(4), reg.TransformationEstimationPointToPlane(),
                             reg.ICPConvergenceCriteria(max_iteration=iterations))
    return np.asarray(r.transformation).copy()
