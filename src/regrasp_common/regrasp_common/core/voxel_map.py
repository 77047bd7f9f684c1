"""Constant-density colored voxel map, and the update ratio of the paper's Algorithm 3.

The paper voxel-filters `P` (all earlier grasps) and `P_i` (the current grasp) before
it compares them; here each map *is* voxelized: one point per occupied voxel (the mean
of the points that fell into it, with their mean color and mean oriented normal), so
counting points is counting voxels and the density is constant by construction.
"""
from __future__ import annotations

import numpy as np

# Integer voxel coordinates are packed into one int64 (21 bits each): +-2^20 voxels
# = +-3 km at 3 mm, far more than an object needs, and sorting int64 is fast.
_BITS = 21
_OFFSET = 1 << (_BITS - 1)
_MASK = (1 << _BITS) - 1


def voxel_coords(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """(N, 3) int64 voxel indices of points."""
    return np.floor(np.asarray(points, dtype=float) / voxel_size).astype(np.int64)


def pack(ijk: np.ndarray) -> np.ndarray:
    ijk = np.asarray(ijk, dtype=np.int64) + _OFFSET
    if ijk.size and (ijk.min() < 0 or ijk.max() > _MASK):
        raise ValueError("points too far from the origin for the voxel grid")
    return (ijk[:, 0] << (2 * _BITS)) | (ijk[:, 1] << _BITS) | ijk[:, 2]


def unpack(keys: np.ndarray) -> np.ndarray:
    keys = np.asarray(keys, dtype=np.int64)
    return np.stack([(keys >> (2 * _BITS)) & _MASK, (keys >> _BITS) & _MASK, keys & _MASK], axis=1) - _OFFSET


def _neighbor_offsets(radius: int) -> np.ndarray:
    r = np.arange(-radius, radius + 1)
    d = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    return (d[:, 0] << (2 * _BITS)) + (d[:, 1] << _BITS) + d[:, 2]


def voxel_downsample(points: np.ndarray, colors: np.ndarray, voxel_size: float,
                     normals: np.ndarray | None = None):
    """Mean point (and color, normal) per voxel: the paper's 'voxel filter'."""
    m = VoxelMap(voxel_size)
    m.insert(points, colors, normals)
    return m.points(), m.colors(), (m.normals() if normals is not None else None)


class VoxelMap:
    """Sparse voxel grid keeping, per voxel, sums of positions, colors and normals."""

    def __init__(self, voxel_size: float = 0.003):
        if not voxel_size > 0:
            raise ValueError("voxel_size must be > 0")
        self.voxel_size = float(voxel_size)
        self.clear()

    # -- state ----------------------------------------------------------------------
    def clear(self) -> None:
        self._keys = np.empty(0, np.int64)          # sorted, unique
        self._sum_xyz = np.empty((0, 3))
        self._sum_rgb = np.empty((0, 3))
        self._sum_nrm = np.empty((0, 3))
        self._count = np.empty(0, np.int64)

    def copy(self) -> "VoxelMap":
        out = VoxelMap(self.voxel_size)
        out._keys, out._count = self._keys.copy(), self._count.copy()
        out._sum_xyz, out._sum_rgb, out._sum_nrm = self._sum_xyz.copy(), self._sum_rgb.copy(), self._sum_nrm.copy()
        return out

    def __len__(self) -> int:
        return int(self._keys.size)

    @property
    def keys(self) -> np.ndarray:
        return self._keys

    # -- building -------------------------------------------------------------------
    def insert(self, points: np.ndarray, colors: np.ndarray, normals: np.ndarray | None = None) -> None:
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if points.size == 0:
            return
        colors = np.asarray(colors, dtype=float).reshape(-1, 3)
        normals = np.zeros_like(points) if normals is None else np.asarray(normals, dtype=float).reshape(-1, 3)
        if not (len(colors) == len(points) == len(normals)):
            raise ValueError("points, colors and normals must have the same length")
        keys = pack(voxel_coords(points, self.voxel_size))
        self._accumulate(keys, points, colors, normals, np.ones(len(keys), np.int64))

    def merge(self, other: "VoxelMap") -> None:
        """Add every voxel of other (same voxel size) into this map."""
        if abs(other.voxel_size - self.voxel_size) > 1e-12:
            raise ValueError("cannot merge voxel maps of different voxel sizes")
        if len(other):
            self._accumulate(other._keys, other._sum_xyz, other._sum_rgb, other._sum_nrm, other._count)

    def _accumulate(self, keys, sxyz, srgb, snrm, cnt) -> None:
        all_keys = np.concatenate([self._keys, keys])
        uniq, inv = np.unique(all_keys, return_inverse=True)
        n = len(uniq)

        def acc(a, b):
            out = np.zeros((n, 3))
            for d in range(3):
                out[:, d] = np.bincount(inv, weights=np.concatenate([a[:, d], b[:, d]]), minlength=n)
            return out

        self._sum_xyz = acc(self._sum_xyz, sxyz)
        self._sum_rgb = acc(self._sum_rgb, srgb)
        self._sum_nrm = acc(self._sum_nrm, snrm)
        self._count = np.bincount(inv, weights=np.concatenate([self._count, cnt]), minlength=n).astype(np.int64)
        self._keys = uniq

    # -- queries --------------------------------------------------------------------
    def points(self) -> np.ndarray:
        return self._sum_xyz / self._count[:, None] if len(self) else np.empty((0, 3))

    def colors(self) -> np.ndarray:
        return np.clip(self._sum_rgb / self._count[:, None], 0.0, 1.0) if len(self) else np.empty((0, 3))

    def normals(self) -> np.ndarray:
        """Unit mean normals (zero where the normals cancelled or were never given)."""
        if not len(self):
            return np.empty((0, 3))
        n = self._sum_nrm.copy()
        norm = np.linalg.norm(n, axis=1)
        ok = norm > 1e-9
        n[ok] /= norm[ok, None]
        n[~ok] = 0.0
        return n

    def counts(self) -> np.ndarray:
        return self._count.copy()

    def contains_keys(self, keys: np.ndarray) -> np.ndarray:
        """Bool mask: which keys are occupied voxels of this map."""
        keys = np.asarray(keys, dtype=np.int64)
        if not len(self) or keys.size == 0:
            return np.zeros(keys.shape, bool)
        idx = np.searchsorted(self._keys, keys)
        idx = np.minimum(idx, len(self._keys) - 1)
        return self._keys[idx] == keys

    def near_keys(self, keys: np.ndarray, radius_voxels: int = 0) -> np.ndarray:
        """Bool mask: keys with an occupied voxel of this map within radius (Chebyshev, voxels)."""
        keys = np.asarray(keys, dtype=np.int64)
        found = np.zeros(keys.shape, bool)
        for off in _neighbor_offsets(int(radius_voxels)):
            todo = ~found
            if not todo.any():
                break
            found[todo] = self.contains_keys(keys[todo] + off)
        return found


def new_voxels(P: VoxelMap, P_i: VoxelMap, radius_voxels: int = 1) -> int:
    """|P_i \\ P|: voxels of this grasp with no voxel of the earlier grasps nearby.

    radius 0 compares exact voxels; radius 1 (default) also treats the 26 neighbours as
    'already seen', so that registration and depth noise moving a re-observed surface by
    a fraction of a voxel are not counted as new surface.
    """
    if not len(P_i):
        return 0
    return int((~P.near_keys(P_i.keys, radius_voxels)).sum())


def update_ratio(P: VoxelMap, P_i: VoxelMap, radius_voxels: int = 1) -> tuple[float, int]:
    """Algorithm 3: u = |P_i \\ P| / (|P| + |P_i \\ P|), on voxels; returns (u, |P_i \\ P|).

    With nothing seen at all (both maps empty) u = 1: the model cannot be complete.
    """
    added = new_voxels(P, P_i, radius_voxels)
    denom = len(P) + added
    return (1.0 if denom == 0 else added / denom), added
