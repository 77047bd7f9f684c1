"""What a camera sees of the object past the gripper: ray casting (Open3D).

Used twice: to predict the visible fraction of the current model from a view
(on line, occluders = the model's convex hull + the holding hand), and in
simulation to observe the true mesh (occluders = the true mesh + the hand) for
the known-shape optimum and the Table I benchmark.
"""
from __future__ import annotations

import numpy as np


class OcclusionScene:
    """Triangle meshes in the object frame; answers "is point p visible from o?"."""

    def __init__(self, meshes: list[tuple[np.ndarray, np.ndarray]]):
        import open3d as o3d
        self._o3d = o3d
        self.scene = o3d.t.geometry.RaycastingScene()
        for v, f in meshes:
            if len(f):
                self.scene.add_triangles(o3d.core.Tensor(np.asarray(v, np.float32)),
                                         o3d.core.Tensor(np.asarray(f, np.uint32)))

    def visible(self, origin: np.ndarray, points: np.ndarray, eps: float = 0.003,
                max_range: float | None = None) -> np.ndarray:
        """Boolean mask: the first hit on the ray origin->point is the point itself."""
        if len(points) == 0:
            return np.zeros(0, bool)
        d = points - origin
        dist = np.linalg.norm(d, axis=1)
        rays = np.hstack([np.broadcast_to(origin, d.shape), d / dist[:, None]]).astype(np.float32)
        t = self.scene.cast_rays(self._o3d.core.Tensor(rays))["t_hit"].numpy()
        ok = t >= dist - eps
        if max_range is not None:
            ok &= dist <= max_range
        return ok


def hand_meshes(pieces, pose: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The hand's convex pieces placed at a grasp pose (object frame)."""
    R, t = pose[:3, :3], pose[:3, 3]
    return [(p.vertices @ R.T + t, p.faces) for p in pieces]
