"""Collision geometry of the robot links, read from the URDF string.

Everything geometric the planner and the sim know about the robot (collision layer, gripper
model, gripper occlusion when predicting views) comes from here, so nothing
hard-codes a link length.  Meshes are replaced by their convex hulls: GJK on
convex shapes is what makes thousands of checks per second possible, and the
TALOS collision meshes are already coarse convex-ish shells.
"""
from __future__ import annotations

import dataclasses
import functools
import xml.etree.ElementTree as ET

import numpy as np

from regrasp_common.core.robot import mesh_path, origin_matrix


@dataclasses.dataclass
class LinkShape:
    """One collision element of one link: convex point set in the link frame."""

    link: str
    kind: str                 # "mesh" | "box" | "cylinder" | "sphere"
    origin: np.ndarray        # 4x4 pose of the element in the link frame
    params: tuple             # box size / (radius, length) / (radius,) / ()
    vertices: np.ndarray      # (N, 3) convex-hull vertices in the LINK frame (origin applied)
    faces: np.ndarray         # (M, 3) hull triangles (indices into vertices)


@functools.lru_cache(maxsize=64)
def _mesh_hull(filename: str, scale: tuple) -> tuple[np.ndarray, np.ndarray]:
    import trimesh
    m = trimesh.load(filename, force="mesh")
    v = np.asarray(m.vertices, float) * np.asarray(scale)
    h = trimesh.convex.convex_hull(v)
    return np.asarray(h.vertices, float), np.asarray(h.faces, np.int64)


@functools.lru_cache(maxsize=64)
def _mesh_slabs(filename: str, scale: tuple, slabs: int) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """Approximate convex decomposition: the surface cut in overlapping slabs along its
    principal axis, one hull per slab. Angled finger links are far from convex: their
    single hull fills the space between the fingers, where the object goes."""
    import trimesh
    m = trimesh.load(filename, force="mesh")
    m.apply_scale(scale)
    pts = np.vstack([m.vertices, trimesh.sample.sample_surface(m, 600, seed=0)[0]])
    c = pts - pts.mean(0)
    best, best_volume = [], np.inf
    # Cut along the principal axis whose slabs hug the surface best (least hull volume).
    for axis in np.linalg.svd(c, full_matrices=False)[2]:
        t = c @ axis
        edges = np.linspace(t.min(), t.max(), slabs + 1)
        pad = 0.15 * (edges[1] - edges[0])
        out, volume = [], 0.0
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = pts[(t >= lo - pad) & (t <= hi + pad)]
            if len(sel) < 4:
                continue
            try:
                h = trimesh.convex.convex_hull(sel)
            except Exception:
                continue
            if h.volume > 0:
                out.append((np.asarray(h.vertices, float), np.asarray(h.faces, np.int64)))
                volume += h.volume
        if out and volume < best_volume:
            best, best_volume = out, volume
    out = best
    return tuple(out) if out else (_mesh_hull(filename, scale),)


def _primitive_hull(kind: str, params: tuple) -> tuple[np.ndarray, np.ndarray]:
    import trimesh
    if kind == "box":
        m = trimesh.creation.box(extents=params)
    elif kind == "cylinder":
        m = trimesh.creation.cylinder(radius=params[0], height=params[1], sections=16)
    else:
        m = trimesh.creation.icosphere(subdivisions=1, radius=params[0])
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def link_shapes(urdf: str, decompose: frozenset = frozenset(), slabs: int = 4) -> list[LinkShape]:
    """Every collision element of every link (links without one are skipped); the
    meshes of links in `decompose` are split into `slabs` convex pieces."""
    root = ET.fromstring(urdf)
    out = []
    for link in root.findall("link"):
        for col in link.findall("collision"):
            geom = col.find("geometry")
            if geom is None or len(geom) == 0:
                continue
            g = geom[0]
            T = origin_matrix(col)
            if g.tag == "mesh":
                scale = tuple(float(s) for s in g.get("scale", "1 1 1").split())
                try:
                    fn = mesh_path(g.get("filename", ""))
                    pieces = (_mesh_slabs(fn, scale, slabs) if link.get("name") in decompose
                              else (_mesh_hull(fn, scale),))
                except Exception:  # unreadable mesh: the link keeps its other elements
                    continue
                for v, f in pieces:
                    vl = v @ T[:3, :3].T + T[:3, 3]
                    out.append(LinkShape(link.get("name"), "mesh", T, (), vl, f))
                continue
            elif g.tag == "box":
                kind, params = "box", tuple(float(s) for s in g.get("size").split())
                v, f = _primitive_hull(kind, params)
            elif g.tag == "cylinder":
                kind, params = "cylinder", (float(g.get("radius")), float(g.get("length")))
                v, f = _primitive_hull(kind, params)
            elif g.tag == "sphere":
                kind, params = "sphere", (float(g.get("radius")),)
                v, f = _primitive_hull(kind, params)
            else:
                continue
            vl = v @ T[:3, :3].T + T[:3, 3]
            out.append(LinkShape(link.get("name"), kind, T, params, vl, f))
    return out


def link_tree(urdf: str) -> tuple[dict[str, str], dict[str, list[str]]]:
    """parent_of[child_link] and children_of[link] from the URDF joints."""
    parent, children = {}, {}
    for j in ET.fromstring(urdf).findall("joint"):
        p, c = j.find("parent").get("link"), j.find("child").get("link")
        parent[c] = p
        children.setdefault(p, []).append(c)
    return parent, children


def subtree(children: dict[str, list[str]], root: str) -> list[str]:
    out, stack = [], [root]
    while stack:
        n = stack.pop()
        out.append(n)
        stack.extend(children.get(n, []))
    return out


def joint_types(urdf: str) -> dict[str, tuple[str, str]]:
    """child link -> (joint name, joint type)."""
    return {j.find("child").get("link"): (j.get("name"), j.get("type")) for j in ET.fromstring(urdf).findall("joint")}


def hand_links(urdf: str, hand_frames) -> frozenset:
    """Links of the hands (the subtrees below the hand frames): decomposed finely."""
    _, children = link_tree(urdf)
    out = set()
    for h in hand_frames:
        out |= set(subtree(children, h))
    return frozenset(out)


def robot_shapes(urdf: str) -> list[LinkShape]:
    """The shapes the planner uses: hands decomposed, every other link one hull each."""
    from regrasp_common.core.robot import HAND_FRAME
    return link_shapes(urdf, decompose=hand_links(urdf, HAND_FRAME.values()))
