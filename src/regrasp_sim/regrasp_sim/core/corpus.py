"""A seeded development corpus: varied generated objects to tune on (not the benchmark).

The nine built-in objects are the benchmark; tuning on them would fit the system to
nine shapes.  This corpus gives tuning objects of its own: every kind of shape a user
may bring (lathed vessels with and without handles, thin-walled bowls and cups, tall
bottles and cartons, flat boxes, bricks with studs and cavities, small fruit, straight
and curved tubes, superquadrics, composites, asymmetric mass, open meshes), each drawn
from its own seeded generator, built from the same mesh pieces as the built-ins, sized
within the robot's limits, colored with a pattern color ICP can use and weighed as
density x volume.

Object ``i`` of the corpus is ``corpus:i`` (``load_object("corpus:3")``); it depends
only on the corpus seed and ``i`` (not on how many objects are generated).
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from regrasp_sim.core.objects import (MAX_DIAGONAL, MAX_GRASP_WIDTH, ObjectError, ObjectModel, _angular_bands, _bands,
                                      _box, _checker, _label, _lathe, _merge, _Part, _resample, _revolve, _rgb,
                                      _ring_faces, _spots, _tube, _vessel, list_objects)

CORPUS_SEED = 0
CORPUS_SIZE = 44
PREFIX = "corpus"
KINDS = ("vessel", "mug", "thin_wall", "bottle", "carton", "flat_box", "brick", "fruit", "tube",
         "superquadric", "composite", "asymmetric_mass", "open_mesh")
# The smallest extent across the corpus reaches: about where a second grasp beside the
# first stops fitting between two TALOS hands (fruit-sized objects sit near it on
# purpose, so that a handover at the limit and a refusal below it both get exercised).
SMALLEST_ACROSS = 0.05
# Narrowest graspable width: the sim's lower limit (pads cannot squeeze thinner ones).
# Read from the sim's grasp model, not repeated here (world.py imports MuJoCo: lazy).
_FIT_MARGIN = 0.96   # generated objects stay this fraction inside the camera/gripper limits

# Palette: light and dark colors (a pattern always mixes both: contrast for color ICP).
_LIGHT = ("#f4efe6", "#f7dc6f", "#a9cce3", "#f5b7b1", "#abebc6", "#fad7a0", "#ecf0f1", "#d7bde2")
_DARK = ("#1f3a93", "#c0392b", "#145a32", "#6e2c00", "#4a235a", "#17202a", "#784212", "#117a65")


def min_grasp_width() -> float:
    from regrasp_sim.core.world import MIN_GRASP_WIDTH
    return MIN_GRASP_WIDTH


# ---------------------------------------------------------------------------------------
# names

def corpus_names(size: int = CORPUS_SIZE) -> list[str]:
    return [f"{PREFIX}:{i}" for i in range(size)]


def is_corpus_name(name: str) -> bool:
    return str(name).strip().startswith(PREFIX + ":")


def corpus_index(name: str, size: int = CORPUS_SIZE) -> int:
    """`corpus:i` -> i; ObjectError naming the valid range otherwise."""
    tail = str(name).strip()[len(PREFIX) + 1:]
    if not tail.isdigit() or not 0 <= int(tail) < size:
        raise ObjectError(f"unknown corpus object '{name}': use {PREFIX}:0 .. {PREFIX}:{size - 1}")
    return int(tail)


def corpus_kind(i: int) -> str:
    return KINDS[i % len(KINDS)]


def expand_object_spec(spec: str) -> list[str]:
    """Object names for a spec: 'all' (the nine built-ins), 'corpus' (every corpus object),
    'corpus:N', a built-in name, a mesh path, or a comma-separated list of those.

    Raises ObjectError naming the first unknown entry; order is kept, duplicates dropped."""
    names: list[str] = []
    for item in (s.strip() for s in str(spec).split(",")):
        if not item:
            continue
        if item == "all":
            add = list_objects()
        elif item == PREFIX:
            add = corpus_names()
        elif is_corpus_name(item):
            corpus_index(item)
            add = [item]
        elif item in list_objects() or "/" in item or "." in item:
            add = [item]
        else:
            raise ObjectError(f"unknown object '{item}': use 'all', '{PREFIX}', '{PREFIX}:N' "
                              f"(0..{CORPUS_SIZE - 1}), a built-in name ({', '.join(list_objects())}) "
                              f"or a mesh file path")
        names += [n for n in add if n not in names]
    if not names:
        raise ObjectError(f"no objects in '{spec}'")
    return names


# ---------------------------------------------------------------------------------------
# color patterns

def _colors(rng: np.random.Generator, n: int) -> list[str]:
    """n colors, at least one light and one dark."""
    k_light = int(rng.integers(1, n))
    light = list(rng.choice(_LIGHT, size=k_light, replace=False))
    dark = list(rng.choice(_DARK, size=n - k_light, replace=False))
    out = [c for pair in zip(light, dark) for c in pair] + light[len(dark):] + dark[len(light):]
    return [str(c) for c in out]


def _pattern(rng: np.random.Generator, scale: float) -> Callable:
    """A discrete color pattern (a few colors, so rendering groups stay few) whose cells
    are a fraction of the object's size `scale` (m): several cells per view."""
    cell = float(np.clip(scale * rng.uniform(0.15, 0.3), 0.012, 0.04))
    choice = int(rng.integers(5))
    cols = _colors(rng, int(rng.integers(2, 5)))
    if choice == 0:
        return _bands(cols, int(rng.integers(3)), cell)
    if choice == 1:
        return _angular_bands(cols, int(rng.integers(5, 11)), cell)
    if choice == 2:
        return _checker(cols, cell)
    if choice == 3:
        spots = _spots_on_surface(cols[0], cols[1], int(rng.integers(8, 16)), int(rng.integers(2**31)), cell)
        return spots if len(cols) < 3 else _band_label(spots, _angular_bands(cols[1:], 6), 0.3, 0.6)
    return _band_label(_checker(cols[:2], cell), _angular_bands(cols[::-1], 7, cell), 0.25, 0.55)


def _spots_on_surface(base: str, spot: str, n: int, seed: int, cell: float) -> Callable:
    """Spots centered on n of the colored part's own vertices (wherever the part lies)."""
    def f(v):
        centers = v[np.random.default_rng(seed).choice(len(v), size=min(n, len(v)), replace=False)]
        return _spots(base, spot, centers, 0.6 * cell)(v)
    return f


def _band_label(base: Callable, label: Callable, lo: float, hi: float) -> Callable:
    """A label between the fractions lo..hi of the part's own height (z)."""
    def f(v):
        z0, z1 = v[:, 2].min(), v[:, 2].max()
        return _label(base, label, z0 + lo * (z1 - z0), z0 + hi * (z1 - z0))(v)
    return f


def _solid_color(c: str) -> Callable:
    col = _rgb(c)
    return lambda v: np.tile(col, (len(v), 1))


# ---------------------------------------------------------------------------------------
# mass: density x volume per part, center of mass from the parts

def _part_mesh(part: _Part):
    import trimesh
    return trimesh.Trimesh(part.vertices, part.faces, process=True)


def _solid_mass(part: _Part, density: float) -> tuple[float, np.ndarray]:
    m = _part_mesh(part)
    vol = abs(float(m.volume))
    com = np.asarray(m.center_mass, float) if vol > 1e-12 else part.vertices.mean(axis=0)
    return density * vol, com


def _sheet_mass(part: _Part, density: float, thickness: float) -> tuple[float, np.ndarray]:
    tri = part.vertices[part.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return density * thickness * float(area.sum()), (tri.mean(axis=1) * area[:, None]).sum(0) / area.sum()


def _assemble(name: str, parts: Sequence[_Part], masses: Sequence[tuple[float, np.ndarray]]) -> ObjectModel:
    """Merge parts; mass = sum of the parts', center of mass their mass-weighted centroid."""
    total = float(sum(m for m, _ in masses))
    com = sum(m * c for m, c in masses) / total
    obj = _merge(name, parts, total)
    v = np.vstack([p.vertices for p in parts])
    obj.com = com - 0.5 * (v.min(axis=0) + v.max(axis=0))
    return obj


def _fit_limits(obj: ObjectModel) -> ObjectModel:
    """Scale an object down (mass with the volume) until it fits the camera and the gripper."""
    s = min(1.0, _FIT_MARGIN * MAX_DIAGONAL / obj.diagonal, _FIT_MARGIN * MAX_GRASP_WIDTH / obj.min_width)
    if s < 1.0:
        obj.vertices = obj.vertices * s
        obj.convex_pieces = [p * s for p in obj.convex_pieces]
        obj.mass *= s ** 3
        if obj.com is not None:
            obj.com = obj.com * s
    return obj


# ---------------------------------------------------------------------------------------
# shape builders not among the built-ins' pieces

def _sheet(profile: Sequence[tuple[float, float]], n_seg: int, color: Callable) -> _Part:
    """An open surface of revolution (one sheet, no inside wall): its rim is a boundary."""
    verts, rings = _revolve(_resample(np.asarray(profile, float)), n_seg)
    return _Part(verts, _ring_faces(rings, n_seg), color(verts), [])


def _wall_pieces(outer: Sequence[tuple[float, float]], thickness: float, n_seg: int,
                 n_wedges: int = 12, bottom: bool = True) -> list[np.ndarray]:
    """Collision pieces of a thin wall of revolution (inside `thickness` from `outer`):
    one convex piece per (wedge, band), plus a bottom plate when the profile starts on the axis."""
    outer = np.asarray(outer, float)
    inner = outer.copy()
    inner[:, 0] = np.maximum(inner[:, 0] - thickness, 0.0)
    inner[:, 1] += thickness * (inner[:, 0] <= 1e-9)
    vo, ro = _revolve(outer, n_seg)
    vi, ri = _revolve(inner, n_seg)
    pieces = []
    step = n_seg // n_wedges
    start = 0
    if bottom and outer[0, 0] <= 1e-9:
        pieces.append(np.vstack([vo[sorted(set(ro[0]) | set(ro[1]))], vi[sorted(set(ri[0]) | set(ri[1]))]]))
        start = 1
    for j in range(start, len(outer) - 1):
        for w in range(n_wedges):
            ks = [(w * step + k) % n_seg for k in range(step + 1)]
            pieces.append(np.vstack([vo[[ro[j][k] for k in ks] + [ro[j + 1][k] for k in ks]],
                                     vi[[ri[j][k] for k in ks] + [ri[j + 1][k] for k in ks]]]))
    return pieces


def _superquadric(a: float, b: float, c: float, e1: float, e2: float, n_seg: int, n_rings: int,
                  color: Callable) -> _Part:
    """Superquadric a,b,c half-axes, exponents e1 (latitude), e2 (longitude); convex for e <= 2."""
    sp = lambda x, e: np.sign(x) * np.abs(x) ** e  # noqa: E731
    eta = np.linspace(-math.pi / 2, math.pi / 2, n_rings)
    om = np.linspace(0, 2 * math.pi, n_seg, endpoint=False)
    verts, rings = [], []
    for k, t in enumerate(eta):
        if k in (0, n_rings - 1):
            rings.append([len(verts)] * n_seg)
            verts.append([0.0, 0.0, c * np.sign(t)])
            continue
        rings.append(list(range(len(verts), len(verts) + n_seg)))
        verts += np.stack([a * sp(math.cos(t), e1) * sp(np.cos(om), e2), b * sp(math.cos(t), e1) * sp(np.sin(om), e2),
                           np.full(n_seg, c * sp(math.sin(t), e1))], axis=1).tolist()
    verts = np.asarray(verts)
    return _Part(verts, _ring_faces(rings, n_seg), color(verts), [verts.copy()])


def _sphere(r: float, center: Sequence[float], color: Callable, n_seg: int = 24) -> _Part:
    p = _superquadric(r, r, r, 1.0, 1.0, n_seg, n_seg // 2 + 1, lambda v: v)
    v = p.vertices + np.asarray(center, float)
    return _Part(v, p.faces, color(v), [v.copy()])


def _cylinder(r: float, z0: float, z1: float, color: Callable, n_seg: int = 32, xy=(0.0, 0.0)) -> _Part:
    p = _lathe([(0, z0), (r, z0), (r, z1), (0, z1)], n_seg, lambda v: v)
    off = np.array([xy[0], xy[1], 0.0])
    v = p.vertices + off
    return _Part(v, p.faces, color(v), [pc + off for pc in p.pieces])


# ---------------------------------------------------------------------------------------
# the generators (one per kind): rng -> (parts, masses)

def _gen_vessel(rng):
    """A jar or vase: curved outer profile, ceramic or glass wall, no handle."""
    r0, h = rng.uniform(0.025, 0.04), rng.uniform(0.07, 0.17)
    bulge, neck = rng.uniform(0.0, 0.012), rng.uniform(0.75, 1.0)
    t = rng.uniform(0.003, 0.005)
    zs = np.linspace(0, h, 6)
    rs = r0 + bulge * np.sin(math.pi * zs / h) - (1 - neck) * r0 * (zs / h) ** 2
    outer = list(zip(rs, zs))
    inner = [(r - t, max(z, t)) for r, z in outer]
    part = _vessel(outer, inner, 48, _pattern(rng, h))
    return [part], [_solid_mass(part, rng.uniform(1800, 2500))]


def _handle(rng, r_body: float, h: float, color: Callable) -> _Part:
    a = np.linspace(-math.pi / 2 * 0.95, math.pi / 2 * 0.95, 24)
    reach, span = rng.uniform(0.02, 0.032), rng.uniform(0.3, 0.4) * h
    path = np.stack([r_body - 0.002 + reach * np.cos(a), np.zeros_like(a), h / 2 + span * np.sin(a)], axis=1)
    return _tube(path, np.full(len(a), rng.uniform(0.005, 0.008)), 12, color, n_pieces=6, scale_y=1.2)


def _gen_mug(rng):
    """A cylindrical or tapered mug with a handle."""
    rb, h, t = rng.uniform(0.03, 0.042), rng.uniform(0.07, 0.11), rng.uniform(0.003, 0.005)
    rt = rb * rng.uniform(1.0, 1.15)
    body = _vessel([(rb, 0), (rt, h)], [(rb - t, t), (rt - t, h)], 48, _pattern(rng, h))
    handle = _handle(rng, 0.5 * (rb + rt), h, _solid_color(str(rng.choice(_DARK))))
    rho = rng.uniform(1800, 2400)
    return [body, handle], [_solid_mass(body, rho), _solid_mass(handle, rho)]


def _gen_thin_wall(rng):
    """A thin-walled (1.2-2.5 mm) bowl or cup: the rim is barely wider than a finger pad's tolerance."""
    t = rng.uniform(0.0012, 0.0025)
    if rng.random() < 0.5:   # bowl: a quarter-circle-ish wall
        rb, h, rr = rng.uniform(0.025, 0.045), rng.uniform(0.04, 0.07), rng.uniform(0.02, 0.04)
        a = np.linspace(0, math.pi / 2, 6)
        outer = [(rb + rr * math.sin(x), h * (1 - math.cos(x))) for x in a]
        scale = rb + rr
    else:                    # cup: a tapered wall
        rb, h = rng.uniform(0.022, 0.033), rng.uniform(0.07, 0.12)
        outer = [(rb, 0.0), (rb * rng.uniform(1.15, 1.45), h)]
        scale = h
    inner = [(r - t, z + t * (k == 0)) for k, (r, z) in enumerate(outer)]
    part = _vessel(outer, inner, 48, _pattern(rng, scale))
    return [part], [_solid_mass(part, rng.uniform(900, 1200))]


def _gen_bottle(rng):
    """A tall bottle: body, shoulder, neck and cap; partly filled (effective density)."""
    r, h = rng.uniform(0.022, 0.038), rng.uniform(0.16, 0.27)
    rn = rng.uniform(0.010, 0.016)
    zb, zs = h * rng.uniform(0.55, 0.7), h * rng.uniform(0.78, 0.85)
    prof = [(0, 0), (r * 0.9, 0), (r, 0.006), (r, zb), (r * 0.9, 0.5 * (zb + zs)), (rn + 0.004, zs),
            (rn, zs + 0.01), (rn, h - 0.02), (rn + 0.002, h - 0.019), (rn + 0.002, h), (0, h)]
    base = _pattern(rng, r * 2)
    cap_col = _rgb(str(rng.choice(_DARK)))
    col = lambda v: np.where((v[:, 2] > h - 0.0195)[:, None], cap_col, base(v))  # noqa: E731
    part = _lathe(prof, 40, col)
    return [part], [_solid_mass(part, rng.uniform(150, 400))]


def _gen_carton(rng):
    """A tall carton (milk, juice): a box with a sealed ridge on top."""
    w, d, h = rng.uniform(0.055, 0.08), rng.uniform(0.045, 0.075), rng.uniform(0.14, 0.24)
    body = _box((w, d, h), (0, 0, h / 2), _pattern(rng, w), n_div=12)
    ridge = _box((w, rng.uniform(0.006, 0.01), rng.uniform(0.01, 0.018)), (0, 0, h + 0.006),
                 _solid_color(str(rng.choice(_LIGHT))), n_div=4)
    return [body, ridge], [_solid_mass(body, rng.uniform(150, 450)), _solid_mass(ridge, 300.0)]


def _gen_flat_box(rng):
    """A flat box (book, game, chocolate): the only grasp is across its thin side."""
    t = rng.uniform(0.015, 0.035)
    a, b = rng.uniform(0.09, 0.2), rng.uniform(0.06, 0.14)
    part = _box((a, b, t), (0, 0, 0), _pattern(rng, b), n_div=12)
    return [part], [_solid_mass(part, rng.uniform(200, 600))]


def _gen_brick(rng):
    """A toy brick with studs on top; hollow underneath (a cavity) or solid."""
    nx, ny = int(rng.integers(2, 5)), int(rng.integers(2, 4))
    pitch, hgt = rng.uniform(0.02, 0.03), rng.uniform(0.02, 0.04)
    w, d = nx * pitch, ny * pitch
    col = _pattern(rng, w)
    stud_col = _solid_color(str(rng.choice(_LIGHT + _DARK)))
    parts = []
    rho = rng.uniform(900, 1100)
    if rng.random() < 0.6:   # cavity: a top plate and four walls, overlapping (no shared faces)
        t = rng.uniform(0.002, 0.003)
        zw = (hgt - t / 2) / 2
        plates = [((w, d, t), (0, 0, hgt - t / 2)), ((t, d, 2 * zw - 3e-4), (-w / 2 + t / 2, 0, zw - 1.5e-4)),
                  ((t, d, 2 * zw - 3e-4), (w / 2 - t / 2, 0, zw - 1.5e-4)),
                  ((w - t, t, 2 * zw - 2e-4), (0, -d / 2 + t / 2, zw + 1e-4)),
                  ((w - t, t, 2 * zw - 2e-4), (0, d / 2 - t / 2, zw + 1e-4))]
        for size, center in plates:
            parts.append(_box(size, center, col, n_div=6))
    else:
        parts.append(_box((w, d, hgt), (0, 0, hgt / 2), col, n_div=10))
        rho *= 0.5   # a solid brick of wood/foam instead of moulded plastic
    rs, hs = 0.3 * pitch, rng.uniform(0.003, 0.005)
    for i in range(nx):
        for j in range(ny):
            parts.append(_cylinder(rs, hgt - 1e-4, hgt + hs, stud_col, 16,
                                   ((i + 0.5) * pitch - w / 2, (j + 0.5) * pitch - d / 2)))
    return parts, [_solid_mass(p, rho) for p in parts]


def _gen_fruit(rng):
    """A small fruit-like solid: apple (dimpled), lemon (pointed), pear (necked)."""
    kind = int(rng.integers(3))
    r = rng.uniform(SMALLEST_ACROSS / 2, 0.04)
    z = np.linspace(0, 1, 13)
    if kind == 0:      # apple: round, dimples at stem and base
        rad = r * np.sin(math.pi * z) ** 0.8
        zz = 2 * r * 0.9 * z
        zz[0], zz[-1] = 0.1 * r, 2 * r * 0.9 - 0.12 * r
        prof = [(0.0, zz[0])] + list(zip(rad[1:-1], zz[1:-1])) + [(0.0, zz[-1])]
    elif kind == 1:    # lemon: elongated, pointed ends
        rad = r * np.sin(math.pi * z) ** 1.2
        prof = list(zip(rad, 2 * r * rng.uniform(1.1, 1.35) * z))
    else:              # pear: a bulb and a narrower neck
        rad = (0.55 + 0.45 * np.cos(math.pi * z * 1.1)) * np.sin(math.pi * z) ** 0.6
        prof = list(zip(r * rad / rad.max(), 2 * r * rng.uniform(1.15, 1.4) * z))
    prof[0], prof[-1] = (0.0, prof[0][1]), (0.0, prof[-1][1])
    part = _lathe(prof, 32, _pattern(rng, 2 * r))
    return [part], [_solid_mass(part, rng.uniform(800, 950))]


def _gen_tube(rng):
    """An elongated tube: straight (rod, marker), bent in an arc, or S-shaped."""
    shape = int(rng.integers(3))
    length, r = rng.uniform(0.12, 0.26), rng.uniform(0.008, 0.02)
    s = np.linspace(0, 1, 40)
    if shape == 0:
        path = np.stack([length * (s - 0.5), np.zeros_like(s), np.zeros_like(s)], axis=1)
    elif shape == 1:
        ang = (s - 0.5) * rng.uniform(0.8, 2.0)
        rad = length / (ang[-1] - ang[0])
        path = np.stack([rad * np.sin(ang), np.zeros_like(s), rad * (1 - np.cos(ang))], axis=1)
    else:
        amp = rng.uniform(0.015, 0.03)
        path = np.stack([length * (s - 0.5), np.zeros_like(s), amp * np.sin(2 * math.pi * s)], axis=1)
    radii = r * (0.75 + 0.25 * np.sin(math.pi * s) ** 0.3)
    part = _tube(path, radii, 16, _pattern(rng, length / 3), n_pieces=10)
    return [part], [_solid_mass(part, rng.uniform(400, 800))]


def _gen_superquadric(rng):
    """A superquadric: from box-like (exponents near 0.2) through ellipsoids to octahedra (2)."""
    a, b = rng.uniform(0.025, 0.042, 2)
    c = rng.uniform(0.03, 0.08)
    e1, e2 = rng.uniform(0.2, 1.8, 2)
    part = _superquadric(a, b, c, e1, e2, 48, 33, _pattern(rng, 2 * c))
    return [part], [_solid_mass(part, rng.uniform(200, 500))]


def _gen_composite(rng):
    """Several parts: a dumbbell, a lamp (base, stem, shade), or a T of two blocks."""
    kind = int(rng.integers(3))
    col_a, col_b = _pattern(rng, 0.05), _pattern(rng, 0.05)
    if kind == 0:
        L, rb, rr = rng.uniform(0.1, 0.18), rng.uniform(0.022, 0.035), rng.uniform(0.008, 0.012)
        s = np.linspace(0, 1, 20)
        path = np.stack([L * (s - 0.5), np.zeros_like(s), np.zeros_like(s)], axis=1)
        parts = [_sphere(rb, (-L / 2, 0, 0), col_a), _sphere(rb * rng.uniform(0.7, 1.0), (L / 2, 0, 0), col_a),
                 _tube(path, np.full(len(s), rr), 16, col_b, n_pieces=4)]
    elif kind == 1:
        rb, hb, hs = rng.uniform(0.03, 0.042), rng.uniform(0.01, 0.02), rng.uniform(0.06, 0.12)
        parts = [_cylinder(rb, 0.0, hb, col_a), _cylinder(rng.uniform(0.007, 0.012), hb - 1e-4, hb + hs, col_b, 16),
                 _lathe([(0, hb + hs - 0.005), (rb * 1.0, hb + hs - 0.005), (rb * 0.5, hb + hs + 0.04),
                         (0, hb + hs + 0.04)], 32, col_a)]
    else:
        w, d, h = rng.uniform(0.1, 0.16), rng.uniform(0.03, 0.05), rng.uniform(0.02, 0.03)
        hs = rng.uniform(0.06, 0.12)
        parts = [_box((w, d, h), (0, 0, 0), col_a, n_div=8),
                 _box((rng.uniform(0.025, 0.04), d, hs), (0, 0, -(h + hs) / 2 + 1e-4), col_b, n_div=8)]
    rho = rng.uniform(300, 700)
    return parts, [_solid_mass(p, rho) for p in parts]


def _gen_asymmetric_mass(rng):
    """Mass far from the box center: a hammer (metal head, wooden handle), a half-full
    bottle (the liquid settles at one end) or a flashlight (batteries at one end)."""
    kind = int(rng.integers(3))
    if kind == 0:
        L, r = rng.uniform(0.16, 0.24), rng.uniform(0.009, 0.013)
        s = np.linspace(0, 1, 24)
        path = np.stack([np.zeros_like(s), np.zeros_like(s), L * s], axis=1)
        handle = _tube(path, np.full(len(s), r), 16, _pattern(rng, 0.05), n_pieces=6)
        hw = rng.uniform(0.018, 0.026)
        head = _box((rng.uniform(0.06, 0.09), hw, hw), (0, 0, L + hw / 2 - 0.004),
                    _solid_color(str(rng.choice(_DARK))), n_div=6)
        return [handle, head], [_solid_mass(handle, 600.0), _solid_mass(head, rng.uniform(2700, 7800))]
    if kind == 1:
        r, h = rng.uniform(0.025, 0.035), rng.uniform(0.16, 0.24)
        prof = [(0, 0), (r, 0), (r, 0.7 * h), (0.4 * r, 0.85 * h), (0.4 * r, h), (0, h)]
        shell = _lathe(prof, 40, _pattern(rng, 2 * r))
        fill = rng.uniform(0.2, 0.45) * h
        liquid = _lathe([(0, 0), (r, 0), (r, fill), (0, fill)], 40, lambda v: v)
        m_shell = _sheet_mass(shell, 1300.0, 0.0006)
        m_liquid = _solid_mass(liquid, 1000.0)
        return [shell], [m_shell, m_liquid]   # the liquid is inside: mass only, no surface
    L, r = rng.uniform(0.13, 0.2), rng.uniform(0.012, 0.018)
    prof = [(0, 0), (r, 0), (r, 0.7 * L), (1.4 * r, 0.8 * L), (1.4 * r, L), (0, L)]
    body = _lathe(prof, 32, _pattern(rng, 0.05))
    batteries = _lathe([(0, 0.01), (0.8 * r, 0.01), (0.8 * r, 0.45 * L), (0, 0.45 * L)], 16, lambda v: v)
    return [body], [_sheet_mass(body, 2700.0, 0.001), _solid_mass(batteries, 2500.0)]


def _gen_open_mesh(rng):
    """Open (not watertight) surfaces, as scanned or modeled meshes often are: an
    open-topped can, a lidless tray, a hemispherical shell, a sleeve open at both ends."""
    kind = int(rng.integers(4))
    t = rng.uniform(0.0008, 0.0015)     # sheet metal / card: mass from area x thickness
    rho = rng.uniform(2700, 7800) if kind != 3 else 700.0
    if kind == 0:
        r, h = rng.uniform(0.025, 0.04), rng.uniform(0.06, 0.13)
        outer = [(0, 0), (r, 0), (r, h)]
        part = _sheet(outer, 40, _pattern(rng, h))
        part.pieces = _wall_pieces(outer, 0.0015, 40)
    elif kind == 1:
        w, d, h = rng.uniform(0.07, 0.16), rng.uniform(0.05, 0.08), rng.uniform(0.025, 0.05)
        col = _pattern(rng, d)
        box = _box((w, d, h), (0, 0, h / 2), col, n_div=10)
        keep = ~np.all(np.isclose(box.vertices[box.faces][:, :, 2], h), axis=1)   # drop the lid
        faces = box.faces[keep]
        wt = 0.0015
        pieces = [_box(s, c, col, 2).vertices for s, c in [
            ((w, d, wt), (0, 0, wt / 2)), ((wt, d, h), (-w / 2 + wt / 2, 0, h / 2)), ((wt, d, h), (w / 2 - wt / 2, 0, h / 2)),
            ((w, wt, h), (0, -d / 2 + wt / 2, h / 2)), ((w, wt, h), (0, d / 2 - wt / 2, h / 2))]]
        part = _Part(box.vertices, faces, box.colors, pieces)
    elif kind == 2:
        r = rng.uniform(0.035, 0.055)
        a = np.linspace(0, math.pi / 2, 7)
        outer = [(r * math.sin(x), r * (1 - math.cos(x))) for x in a]
        part = _sheet(outer, 48, _pattern(rng, r))
        part.pieces = _wall_pieces(outer, 0.0015, 48)
    else:
        r, h = rng.uniform(0.015, 0.025), rng.uniform(0.09, 0.2)
        outer = [(r, 0), (r, h)]
        part = _sheet(outer, 36, _pattern(rng, 3 * r))
        part.pieces = _wall_pieces(outer, 0.0015, 36, bottom=False)
    return [part], [_sheet_mass(part, rho, t)]


_GENERATORS = {"vessel": _gen_vessel, "mug": _gen_mug, "thin_wall": _gen_thin_wall, "bottle": _gen_bottle,
               "carton": _gen_carton, "flat_box": _gen_flat_box, "brick": _gen_brick, "fruit": _gen_fruit,
               "tube": _gen_tube, "superquadric": _gen_superquadric, "composite": _gen_composite,
               "asymmetric_mass": _gen_asymmetric_mass, "open_mesh": _gen_open_mesh}
assert set(_GENERATORS) == set(KINDS)


def corpus_object(i: int, seed: int = CORPUS_SEED) -> ObjectModel:
    """Object i of the corpus with this seed (its own random stream: independent of the others)."""
    if not 0 <= i < CORPUS_SIZE:
        raise ObjectError(f"unknown corpus object {i}: use 0 .. {CORPUS_SIZE - 1}")
    kind = corpus_kind(i)
    rng = np.random.default_rng([seed, i])
    parts, masses = _GENERATORS[kind](rng)
    obj = _assemble(f"{PREFIX}:{i}", parts, masses)
    obj.source = f"corpus seed {seed}: {kind}"
    return _fit_limits(obj)


def load_corpus_object(name: str) -> ObjectModel:
    return corpus_object(corpus_index(name))
