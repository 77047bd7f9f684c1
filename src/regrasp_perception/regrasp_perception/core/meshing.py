"""Saving the model: the colored cloud as .ply and a surface mesh beside it."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import open3d as o3d

from .registration import ensure_normals, make_cloud

MESH_METHODS = ("poisson", "ball_pivoting")


class SaveError(OSError):
    """The model cannot be written where asked (message says why)."""


def check_writable(path: str | Path) -> Path:
    """Fail early and clearly: Open3D only returns False on a bad path."""
    if not str(path).strip():
        raise SaveError("no path given")
    p = Path(path).expanduser()
    if p.suffix.lower() != ".ply":
        raise SaveError(f"'{p}': the model is written as PLY, the path must end in .ply")
    if p.is_dir():
        raise SaveError(f"'{p}' is a directory")
    parent = p.parent if str(p.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SaveError(f"cannot create directory '{parent}': {exc.strerror or exc}") from None
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise SaveError(f"'{p}' is not writable")
    return p


def write_cloud(path: str | Path, points: np.ndarray, colors: np.ndarray, normals: np.ndarray | None = None) -> Path:
    p = check_writable(path)
    pcd = make_cloud(points, colors, normals if normals is not None and len(normals) else None)
    if not o3d.io.write_point_cloud(str(p), pcd, write_ascii=False):
        raise SaveError(f"writing '{p}' failed")
    return p


def reconstruct_mesh(points: np.ndarray, colors: np.ndarray, normals: np.ndarray | None, voxel_size: float,
                     method: str = "poisson", poisson_depth: int = 8,
                     density_quantile: float = 0.05) -> o3d.geometry.TriangleMesh:
    """Surface from the voxel cloud.

    Poisson closes holes (watertight guess of the unseen parts) -- low-density vertices,
    i.e. surface invented far from any observation, are trimmed and the mesh is cropped
    to the cloud's box. Ball pivoting only bridges observed points (no invention).
    """
    if len(points) < 20:
        raise ValueError(f"too few points ({len(points)}) for a surface mesh")
    pcd = make_cloud(points, colors, normals)
    ensure_normals(pcd, 2.5 * voxel_size)
    if method == "poisson":
        mesh, dens = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(pcd, depth=int(poisson_depth))
        dens = np.asarray(dens)
        if len(dens) and density_quantile > 0:
            mesh.remove_vertices_by_mask(dens < np.quantile(dens, density_quantile))
        bbox = pcd.get_axis_aligned_bounding_box()
        bbox = o3d.geometry.AxisAlignedBoundingBox(bbox.min_bound - voxel_size, bbox.max_bound + voxel_size)
        mesh = mesh.crop(bbox)
    elif method == "ball_pivoting":
        radii = o3d.utility.DoubleVector([1.5 * voxel_size, 3.0 * voxel_size, 6.0 * voxel_size])
        mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(pcd, radii)
    else:
        raise ValueError(f"unknown mesh method '{method}' (use {' or '.join(MESH_METHODS)})")
    mesh.remove_degenerate_triangles()
    mesh.remove_unreferenced_vertices()
    mesh.compute_vertex_normals()
    return mesh


def default_mesh_path(cloud_path: str | Path) -> Path:
    p = Path(cloud_path)
    return p.with_name(p.stem + "_mesh.ply")


def write_mesh(path: str | Path, mesh: o3d.geometry.TriangleMesh) -> Path:
    p = check_writable(path)
    if not o3d.io.write_triangle_mesh(str(p), mesh):
        raise SaveError(f"writing '{p}' failed")
    return p
