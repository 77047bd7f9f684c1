"""The session report: report.html with pictures, plots and the summary (ROS-free).

Built from a session's output directory only (summary.json, model.ply, mesh.ply, the
observer's grasp pictures under grasps/, the bag or views.npz for the model after every
view, true_mesh.ply), so it can be made again later for any results directory
(`make_report DIR`) and by the benchmarks. The pictures are drawn on the CPU without a
display: the model's points are splatted into a depth buffer (orthographic, six axis
directions, shaded by their normals), the same for the heat map of the distance to the
true surface and for points sampled densely on the mesh's faces.

The page's picture board has a fixed layout (`board_layout`): every picture is an <img>
at a known place and size, which is what the report's browser test checks pixel by pixel.
"""
from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

# Six axis directions of the object frame: (name, direction the camera looks from, up).
DIRECTIONS = [("+x", (1, 0, 0), (0, 0, 1)), ("-x", (-1, 0, 0), (0, 0, 1)), ("+y", (0, 1, 0), (0, 0, 1)),
              ("-y", (0, -1, 0), (0, 0, 1)), ("+z", (0, 0, 1), (0, 1, 0)), ("-z", (0, 0, -1), (0, 1, 0))]
TILE = 190                       # px, one view of the model
GAP = 8                          # px between pictures
HEADER = 64                      # px, the title bar above the board
GRASP_SIZE = (320, 240)          # px, one observer picture
PLOT_SIZE = (600, 300)           # px, one plot
BACKGROUND = (72, 80, 92)        # of the model pictures: light and dark objects both stand out
HEAT_MAX_MM = 5.0                # heat map scale: 0 .. the F-score's tau
UNSEEN = (200, 200, 200)         # true surface with no model point within tau (heat map)
ACTIVITY_COLORS = {"planning": "#4c72b0", "motion": "#dd8452", "perception": "#55a868", "report": "#bbbbbb"}
STATE_COLORS = {"IDLE": "#ffffff", "RESETTING": "#999999", "OBSERVE": "#8da0cb", "CHECK_FINISH": "#e5c494",
                "PLAN_NEXT_GRASP": "#a6d854", "HANDOVER": "#ffd92f", "DONE": "#66c2a5", "GAVE_UP": "#b3b3b3",
                "ABORTED": "#e78ac3"}
FAILURE_COLOR = "#ff0000"        # grasp failures on the timeline: no other mark is pure red


# -- the model after every view ----------------------------------------------------------
@dataclass
class Snapshot:
    """The model (object frame) right after one captured view."""
    grasp: int
    accepted: bool
    points: np.ndarray


def write_snapshots(path: str | Path, snapshots: list[Snapshot]) -> Path:
    """views.npz: the model after every view (sessions without a bag: in_process)."""
    path = Path(path)
    arrays = {f"points_{k}": s.points.astype(np.float32) for k, s in enumerate(snapshots)}
    np.savez_compressed(path, grasp=np.array([s.grasp for s in snapshots], np.int32),
                        accepted=np.array([s.accepted for s in snapshots], bool), **arrays)
    return path


def read_snapshots(out_dir: str | Path) -> Optional[list[Snapshot]]:
    """The model after every view from views.npz or the session bag (None: neither)."""
    out = Path(out_dir)
    if (out / "views.npz").exists():
        with np.load(out / "views.npz") as z:
            return [Snapshot(int(g), bool(a), z[f"points_{k}"].astype(float))
                    for k, (g, a) in enumerate(zip(z["grasp"], z["accepted"]))]
    if (out / "bag").is_dir():
        return snapshots_from_bag(out / "bag")
    return None


def snapshots_from_bag(bag: Path) -> Optional[list[Snapshot]]:
    """From /regrasp/perception/events (add_view, commit_grasp) and the model published
    after each accepted view, in the order recorded (perception publishes the view's event,
    then the model)."""
    from rosbags.highlevel import AnyReader

    from regrasp_perception import conversions as pconv
    from regrasp_perception import recording
    from regrasp_perception.tools.rebuild_model import make_typestore
    model_topic = "/regrasp/perception/model"
    reader = AnyReader([Path(bag)], default_typestore=make_typestore())
    reader.open()
    snaps, grasp, model, pending = [], 0, np.empty((0, 3)), None
    try:
        conns = [c for c in reader.connections if c.topic in (model_topic, recording.EVENTS_TOPIC)]
        if not any(c.topic == model_topic for c in conns):
            return None
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == recording.EVENTS_TOPIC:
                try:
                    ev = recording.loads(msg.data)
                except ValueError:
                    continue
                if pending is not None:       # a view whose model never came: the model as it was
                    snaps.append(Snapshot(grasp, pending, model))
                    pending = None
                if ev["event"] == "add_view":
                    if ev.get("accepted"):
                        pending = True
                    else:
                        snaps.append(Snapshot(grasp, False, model))
                elif ev["event"] == "commit_grasp" and ev.get("success", True):
                    grasp += 1
                elif ev["event"] == "reset":
                    snaps, grasp, model = [], 0, np.empty((0, 3))
            else:
                pts, _ = pconv.cloud_to_arrays(msg)
                model = pts[np.all(np.isfinite(pts), axis=1)]
                if pending is not None:
                    snaps.append(Snapshot(grasp, True, model))
                    pending = None
    finally:
        reader.close()
    if pending is not None:
        snaps.append(Snapshot(grasp, True, model))
    return snaps


def update_ratios(snapshots: list[Snapshot], voxel: float = 0.003, radius_voxels: int = 1) -> list[float]:
    """u after every view, as perception's finish check computes it (Algorithm 3, voxels
    within radius_voxels of P count as seen), from the models: P is the model when the
    view's grasp began (the last model of the grasp before), P + P_i the model now. The
    first grasp has no P: u = 1."""
    from regrasp_common.core.voxel_map import VoxelMap, update_ratio

    def voxels(p):
        m = VoxelMap(voxel)
        if len(p):
            m.insert(np.asarray(p, float), np.zeros((len(p), 3)))
        return m
    out, base, base_grasp, last = [], VoxelMap(voxel), 0, VoxelMap(voxel)
    for s in snapshots:
        if s.grasp != base_grasp:
            base, base_grasp = last, s.grasp
        now = voxels(s.points)
        out.append(update_ratio(base, now, radius_voxels)[0])
        last = now
    return out


# -- pictures ------------------------------------------------------------------------------
def _frame(direction, up):
    f = -np.asarray(direction, float)             # the camera looks toward -direction
    up = np.asarray(up, float)
    right = np.cross(f, up)
    return f, right / np.linalg.norm(right), up


def splat(points: np.ndarray, colors: np.ndarray, direction, up, center: np.ndarray, half_extent: float,
          size: int = TILE, radius_m: float = 0.0015, normals: Optional[np.ndarray] = None,
          shading: float = 0.65, background=BACKGROUND) -> np.ndarray:
    """Orthographic picture (size x size RGB uint8) of colored points seen from `direction`:
    each point a disk of radius_m, the nearest wins (depth buffer); with normals, a point
    facing away by angle a is darkened to 1 - shading (1 - |cos a|)."""
    img = np.empty((size, size, 3), np.uint8)
    img[:] = background
    if len(points) == 0:
        return img
    f, right, upv = _frame(direction, up)
    p = np.asarray(points, float) - center
    scale = size / (2.0 * half_extent)            # px per m
    u = size / 2 + (p @ right) * scale
    v = size / 2 - (p @ upv) * scale
    depth = p @ f
    col = np.asarray(colors, float)
    if col.max() > 1.0:
        col = col / 255.0
    if normals is not None:
        col = col * (1.0 - shading + shading * np.abs(np.asarray(normals, float) @ f))[:, None]
    r = max(int(math.ceil(radius_m * scale)), 1)
    offs = [(du, dv) for du in range(-r, r + 1) for dv in range(-r, r + 1) if du * du + dv * dv <= r * r + r]
    uu = np.concatenate([np.round(u).astype(np.int64) + du for du, _ in offs])
    vv = np.concatenate([np.round(v).astype(np.int64) + dv for _, dv in offs])
    dd = np.tile(depth, len(offs))
    idx = np.tile(np.arange(len(p)), len(offs))
    ok = (uu >= 0) & (uu < size) & (vv >= 0) & (vv < size)
    pix, dd, idx = vv[ok] * size + uu[ok], dd[ok], idx[ok]
    order = np.lexsort((dd, pix))                 # by pixel, nearest first
    first = np.unique(pix[order], return_index=True)[1]
    win = order[first]
    flat = img.reshape(-1, 3)
    flat[pix[win]] = np.clip(col[idx[win]] * 255.0, 0, 255).astype(np.uint8)
    return img


def _normals(points: np.ndarray, radius: float) -> np.ndarray:
    import open3d as o3d
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, float)))
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=30))
    return np.asarray(pc.normals)


def heat_colors(distance_mm: np.ndarray, vmax_mm: float = HEAT_MAX_MM) -> np.ndarray:
    """RGB 0..1 of distances on the report's heat scale (matplotlib's 'turbo', 0 .. vmax)."""
    import matplotlib
    return matplotlib.colormaps["turbo"](np.clip(np.asarray(distance_mm) / vmax_mm, 0.0, 1.0))[:, :3]


def mesh_surface(mesh_path: str | Path, spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """Points sampled on a mesh's faces at `spacing`, their colors and face normals, and the
    mesh's vertex and face counts (what a picture of the mesh is drawn from)."""
    import open3d as o3d

    from regrasp_common.core.metrics import sample_surface
    m = o3d.io.read_triangle_mesh(str(mesh_path))
    v, f = np.asarray(m.vertices), np.asarray(m.triangles)
    if len(f) == 0:
        return np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 3)), len(v), 0
    pts, face = sample_surface(v, f, spacing, seed=0, return_faces=True)
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-15)
    vc = np.asarray(m.vertex_colors)
    col = vc[f].mean(axis=1)[face] if len(vc) == len(v) else np.full((len(pts), 3), 0.7)
    return pts, col, n[face], len(v), len(f)


def _stem(direction: str) -> str:
    """'+x' -> 'px', '-z' -> 'mz' (file names)."""
    return ("p" if direction[0] == "+" else "m") + direction[1]


def _save_png(path: Path, rgb: np.ndarray) -> str:
    from PIL import Image
    Image.fromarray(rgb).save(path)
    return path.name


# -- plots -----------------------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _figure(plt):
    dpi = 100
    return plt.subplots(figsize=(PLOT_SIZE[0] / dpi, PLOT_SIZE[1] / dpi), dpi=dpi)


def _grasp_lines(ax, grasps: list[int]):
    for k in range(1, len(grasps)):
        if grasps[k] != grasps[k - 1]:
            ax.axvline(k + 0.5, color="0.5", ls="--", lw=1)
            ax.text(k + 0.6, 0.98, f"handover {grasps[k]}", transform=ax.get_xaxis_transform(), fontsize=7,
                    va="top", color="0.3")


def plot_points_and_update_ratio(path: Path, points: list[int], ratios: Optional[list[float]], grasps: list[int],
                                 checks: list[dict], threshold: float) -> None:
    plt = _plt()
    fig, ax = _figure(plt)
    x = np.arange(1, len(points) + 1)
    ax.plot(x, points, "o-", color="#4c72b0", ms=3, label="points in the model")
    ax.set_xlabel("view")
    ax.set_ylabel("points (voxels)", color="#4c72b0")
    _grasp_lines(ax, grasps)
    ax2 = ax.twinx()
    if ratios is not None:
        ax2.plot(x, ratios, "s-", color="#c44e52", ms=3, label="update ratio u after the view")
    cx = [c["views"] for c in checks if c.get("update_ratio", -1) >= 0]
    cu = [c["update_ratio"] for c in checks if c.get("update_ratio", -1) >= 0]
    ax2.plot(cx, cu, "D", color="black", ms=6, mfc="none", label="finish check (perception)")
    ax2.axhline(threshold, color="#c44e52", ls=":", lw=1, label=f"r = {threshold:g}")
    ax2.set_ylim(0, 1.05)
    ax2.set_ylabel("update ratio u", color="#c44e52")
    lines = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
    ax.legend(lines, [ln.get_label() for ln in lines], fontsize=7, loc="center right")
    ax.set_title("Points and update ratio after every view", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_coverage(path: Path, coverage: list[float], grasps: list[int], final: Optional[float]) -> None:
    plt = _plt()
    fig, ax = _figure(plt)
    x = np.arange(1, len(coverage) + 1)
    ax.plot(x, coverage, "o-", color="#55a868", ms=3, label="coverage (true surface within 5 mm)")
    if final is not None:
        ax.axhline(final, color="#55a868", ls=":", lw=1, label=f"final model {final:.3f}")
    _grasp_lines(ax, grasps)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("view")
    ax.set_ylabel("coverage")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("Coverage after every view (the sim's true mesh)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def activity_totals(port_calls: list) -> dict:
    """Wall time (s) spent in each activity (planning, motion, perception) by the port calls."""
    out: dict = {}
    for activity, _name, t0, t1 in port_calls:
        out[activity] = out.get(activity, 0.0) + max(float(t1) - float(t0), 0.0)
    return out


def state_totals(transitions: list, end: float) -> dict:
    """Wall time (s) in each state of the state machine, from its transitions."""
    out: dict = {}
    for a, b in zip(transitions, transitions[1:] + [{"t": end}]):
        out[a["to"]] = out.get(a["to"], 0.0) + max(float(b["t"]) - float(a["t"]), 0.0)
    return out


def plot_timeline(path: Path, transitions: list, port_calls: list, failures: list, end: float) -> None:
    plt = _plt()
    fig, ax = _figure(plt)
    states = list(dict.fromkeys(t["to"] for t in transitions))
    for a, b in zip(transitions, transitions[1:] + [{"t": end}]):
        ax.broken_barh([(a["t"], max(b["t"] - a["t"], 1e-3))], (1.1, 0.8), color=STATE_COLORS.get(a["to"], "#dddddd"))
    totals = activity_totals(port_calls)
    for activity, color in ACTIVITY_COLORS.items():
        spans = [(t0, max(t1 - t0, 1e-3)) for a, _n, t0, t1 in port_calls if a == activity]
        if spans:
            ax.broken_barh(spans, (0.1, 0.8), color=color, label=f"{activity} {totals[activity]:.1f} s")
    for s in states:
        ax.broken_barh([(0, 0)], (1.1, 0.8), color=STATE_COLORS.get(s, "#dddddd"), label=s)
    for i, f in enumerate(failures):
        ax.axvline(f["t"], color=FAILURE_COLOR, lw=2, label="grasp failure" if i == 0 else None)
    ax.set_yticks([0.5, 1.5], ["activity", "state"])
    ax.set_xlim(0, max(end, 1e-3))
    ax.set_ylim(0, 2.0)
    ax.set_xlabel("wall time since the start (s)")
    ax.legend(fontsize=6, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.22))
    ax.set_title("Timeline: states and what the time went to", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def heat_scale_png(path: Path, height: int) -> None:
    plt = _plt()
    dpi = 100
    fig = plt.figure(figsize=(80 / dpi, height / dpi), dpi=dpi)
    ax = fig.add_axes([0.15, 0.05, 0.25, 0.85])
    import matplotlib
    matplotlib.colorbar.ColorbarBase(ax, cmap=matplotlib.colormaps["turbo"],
                                     norm=matplotlib.colors.Normalize(0, HEAT_MAX_MM))
    ax.set_title("mm", fontsize=8)
    ax.tick_params(labelsize=7)
    fig.savefig(path)
    plt.close(fig)


# -- layout ------------------------------------------------------------------------------
def board_layout(n_grasps: int) -> dict:
    """Every picture's place on the page: name -> (x, y, w, h) in CSS px from the page's top
    left. Rows: the model in color, the heat map (with its scale), the mesh, the grasps, the plots."""
    rects, y = {}, HEADER
    row_pitch = 18 + TILE + 16 + GAP      # the row's label, the pictures, their directions
    for row in ("model", "heat", "mesh"):
        for k, (name, _d, _u) in enumerate(DIRECTIONS):
            rects[f"{row}_{name}"] = (GAP + k * (TILE + GAP), y + 18, TILE, TILE)
        y += row_pitch
    rects["heat_scale"] = (GAP + 6 * (TILE + GAP), HEADER + row_pitch + 18, 80, TILE)
    per_row = 4
    for k in range(n_grasps):
        rects[f"grasp_{k}"] = (GAP + (k % per_row) * (GRASP_SIZE[0] + GAP),
                               y + 18 + (k // per_row) * (GRASP_SIZE[1] + 36), *GRASP_SIZE)
    y += 18 + max(1, math.ceil(n_grasps / per_row)) * (GRASP_SIZE[1] + 36)
    for k, name in enumerate(("plot_views", "plot_coverage", "plot_timeline")):
        rects[name] = (GAP + (k % 2) * (PLOT_SIZE[0] + GAP), y + 18 + (k // 2) * (PLOT_SIZE[1] + GAP), *PLOT_SIZE)
    y += 18 + 2 * (PLOT_SIZE[1] + GAP)
    rects["_height"] = (0, 0, 0, y)
    return rects


# -- the report --------------------------------------------------------------------------
def _truth(summary: dict):
    """(vertices, faces, T_object_mesh) of the true mesh in the object frame, or None."""
    from regrasp_executive.benchmarks.replay_benchmark import Truth
    try:
        truth = Truth()
        v, f, H = truth(summary)
        if truth._world is not None:
            truth._world.close()
        return np.asarray(v, float), np.asarray(f), np.linalg.inv(np.asarray(H, float))
    except Exception:   # no true mesh recorded and not a built-in object: no heat map
        return None


def _fmt(v, spec):
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def perception_config(out_dir: Path) -> tuple[dict, dict]:
    """(the session's perception configuration, flat, from the bag's reset event -- the
    defaults where there is none; the defaults)."""
    from regrasp_perception.core.model_builder import PerceptionConfig
    defaults = PerceptionConfig().to_flat()
    if (out_dir / "bag").is_dir():
        try:
            from regrasp_perception.tools.rebuild_model import read_session
            events = read_session(out_dir / "bag")[1]
            return {**defaults, **next((e["config"] for e in events if e["event"] == "reset"), {})}, defaults
        except Exception:   # an unreadable bag: the rest of the report still stands
            pass
    return dict(defaults), defaults


def changed_parameters(summary: dict, perception: dict, perception_defaults: dict) -> dict:
    """Parameters of the session that differ from the defaults: the request's, the
    executive's and the sim's (recorded in the summary) and perception's."""
    out = {}
    for key, default in (("selector", "view_aware"), ("update_ratio_threshold", 0.1), ("seed", 0)):
        if key in summary and summary[key] != default:
            out[f"request.{key}"] = summary[key]
    seq = summary.get("grasp_sequence") or []
    if seq and seq[0].get("arm", "left") != "left":
        out["request.initial_arm"] = seq[0]["arm"]
    for k, v in (summary.get("parameters_changed") or {}).items():
        out[k if "." in k else f"executive.{k}"] = v
    as_json = lambda v: json.loads(json.dumps(v))   # noqa: E731 (tuples as the recording's lists)
    for k, v in perception.items():
        if k in perception_defaults and as_json(perception_defaults[k]) != as_json(v):
            out[f"perception.{k}"] = v
    return out


def build_session_report(out_dir: str | Path) -> Path:
    """Write <out_dir>/report.html (pictures in <out_dir>/report/) and return its path."""
    out = Path(out_dir)
    summary = json.loads((out / "summary.json").read_text())
    perception, perception_defaults = perception_config(out)
    voxel = float(perception["voxel_size"])
    pics = out / "report"
    pics.mkdir(exist_ok=True)
    seq = summary.get("grasp_sequence") or []
    grasp_pics = [(k, g) for k, g in enumerate(seq) if g.get("picture") and (out / g["picture"]).exists()]
    layout = board_layout(len(grasp_pics))
    src: dict = {}
    notes: list[str] = []

    model_pts = np.empty((0, 3))
    model_col = np.empty((0, 3))
    model_path = out / "model.ply"
    if model_path.exists():
        import open3d as o3d
        pc = o3d.io.read_point_cloud(str(model_path))
        model_pts, model_col = np.asarray(pc.points), np.asarray(pc.colors)
        if len(model_col) != len(model_pts):
            model_col = np.full((len(model_pts), 3), 0.6)
    # The truth only serves a model: none saved, none regenerated (a sim world for a built-in).
    truth = _truth(summary) if len(model_pts) else None
    samples = None
    if truth is not None:
        from regrasp_common.core import metrics as evaluation
        v_obj = evaluation.mesh_in_object_frame(truth[0], truth[2])
        samples = evaluation.sample_surface(v_obj, truth[1], 0.002, outer_only=True)

    # One frame for every picture of the model: the box of the model (or the truth), its
    # farthest 0.5 % of points on each axis left out (a few stray points must not shrink it).
    ref = model_pts if len(model_pts) else (samples if samples is not None else np.zeros((1, 3)))
    lo, hi = np.percentile(ref, 0.5, axis=0), np.percentile(ref, 99.5, axis=0)
    center, half = (lo + hi) / 2, max(float(np.max(hi - lo)) * 0.58, 0.02)
    if len(model_pts):
        normals = _normals(model_pts, 3 * voxel)
        for name, d, up in DIRECTIONS:
            src[f"model_{name}"] = _save_png(pics / f"model_{_stem(name)}.png",
                                             splat(model_pts, model_col, d, up, center, half, normals=normals,
                                                   radius_m=0.6 * voxel))
    else:
        notes.append("the session saved no model")
    if len(model_pts) and truth is not None:
        from regrasp_common.core import metrics as evaluation
        from scipy.spatial import cKDTree
        v_obj = evaluation.mesh_in_object_frame(truth[0], truth[2])
        dist_mm = 1000.0 * evaluation.point_to_mesh_distance(model_pts, v_obj, truth[1])
        unseen = samples[cKDTree(model_pts).query(samples)[0] > HEAT_MAX_MM / 1000.0]
        pts = np.vstack([model_pts, unseen])
        col = np.vstack([heat_colors(dist_mm), np.tile(np.array(UNSEEN) / 255.0, (len(unseen), 1))])
        for name, d, up in DIRECTIONS:
            src[f"heat_{name}"] = _save_png(pics / f"heat_{_stem(name)}.png",
                                            splat(pts, col, d, up, center, half, radius_m=0.6 * voxel,
                                                  normals=np.vstack([normals, _normals(unseen, 3 * voxel)])
                                                  if len(unseen) else normals, shading=0.3))
        heat_scale_png(pics / "heat_scale.png", TILE)
        src["heat_scale"] = "heat_scale.png"
        summary.setdefault("_heat", {})["median_mm"] = float(np.median(dist_mm))
        summary["_heat"]["p90_mm"] = float(np.percentile(dist_mm, 90))
    elif len(model_pts):
        notes.append("no ground truth (no true mesh recorded, not a built-in object): no heat map or coverage")
    mesh_info = ""
    mesh_path = out / "mesh.ply"
    if mesh_path.exists():
        spacing = 2.0 * half / TILE
        mp, mc, mn, nv, nf = mesh_surface(mesh_path, spacing)
        mesh_info = f"{nv} vertices, {nf} faces"
        for name, d, up in DIRECTIONS:
            src[f"mesh_{name}"] = _save_png(pics / f"mesh_{_stem(name)}.png",
                                            splat(mp, mc, d, up, center, half, normals=mn, radius_m=spacing))
    for k, (gi, g) in enumerate(grasp_pics):
        src[f"grasp_{k}"] = "../" + g["picture"]

    # Plots.
    views = summary.get("views") or []
    snaps = None
    try:
        snaps = read_snapshots(out)
    except Exception as e:   # a damaged bag: the plots fall back on the session's own counts
        notes.append(f"the model after every view could not be read: {type(e).__name__}: {e}")
    grasps = [s.grasp for s in snaps] if snaps else [v["grasp"] for v in views]
    points = [len(s.points) for s in snaps] if snaps else [v["points_in_model"] for v in views]
    if points:
        ratios = update_ratios(snaps, voxel, int(perception["novelty_radius_voxels"])) if snaps else None
        plot_points_and_update_ratio(pics / "plot_views.png", points, ratios, grasps, summary.get("finish_checks") or [],
                                     float(summary.get("update_ratio_threshold", 0.1)))
        src["plot_views"] = "plot_views.png"
    if snaps and samples is not None:
        from regrasp_common.core import metrics as evaluation
        cov = [evaluation.coverage(s.points, samples) for s in snaps]
        plot_coverage(pics / "plot_coverage.png", cov, grasps, summary.get("coverage"))
        src["plot_coverage"] = "plot_coverage.png"
    end = float(summary.get("wall_time_s") or 0.0)
    if summary.get("transitions"):
        end = max(end, max(t["t"] for t in summary["transitions"]))
        plot_timeline(pics / "plot_timeline.png", summary["transitions"], summary.get("port_calls") or [],
                      summary.get("failures") or [], end)
        src["plot_timeline"] = "plot_timeline.png"

    page = _html(summary, out, layout, src, grasp_pics, mesh_info, notes,
                 changed_parameters(summary, perception, perception_defaults), end)
    path = out / "report.html"
    path.write_text(page)
    return path


def _html(summary, out, layout, src, grasp_pics, mesh_info, notes, params, end) -> str:
    e = html.escape
    s = summary
    title = f"{s.get('object', '?')}: {s.get('status', '?')}"
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>regrasp session — {e(title)}</title>",
             "<style>body{margin:0;font-family:sans-serif;background:#fff;color:#222}"
             f"#head{{height:{HEADER}px;box-sizing:border-box;padding:10px {GAP}px;background:#f2f2f2;"
             "overflow:hidden}#head h1{font-size:20px;margin:0}#head p{margin:4px 0 0;font-size:13px;white-space:nowrap;"
             "overflow:hidden;text-overflow:ellipsis}"
             f"#board{{position:relative;height:{layout['_height'][3] - HEADER}px}}"
             "#board img{position:absolute;display:block}#board .cap{position:absolute;font-size:12px;color:#444;"
             "white-space:nowrap}table{border-collapse:collapse;margin:8px}td,th{border:1px solid #ccc;"
             "padding:3px 8px;font-size:13px;text-align:left}h2{font-size:16px;margin:14px 8px 4px}"
             ".note{margin:4px 8px;color:#a00;font-size:13px}</style></head><body>",
             f"<div id='head'><h1>{e(title)}</h1><p>{e(str(s.get('detail', '')))}</p></div><div id='board'>"]

    def img(name, alt, caption=None):
        if name not in src:
            return
        x, y, w, h = layout[name]
        parts.append(f"<img id='{name}' src='report/{e(src[name])}' alt='{e(alt)}' width='{w}' height='{h}' "
                     f"style='left:{x}px;top:{y - HEADER}px;width:{w}px;height:{h}px'>")
        if caption:
            parts.append(f"<div class='cap' style='left:{x}px;top:{y - HEADER + h + 2}px'>{e(caption)}</div>")

    def label(name, text):
        x, y, _w, _h = layout[name]
        parts.append(f"<div class='cap' style='left:{x}px;top:{y - HEADER - 16}px'>{e(text)}</div>")

    heat = s.get("_heat") or {}
    label("model_+x", "The model (model.ply), colored, from the object frame's six axis directions")
    label("heat_+x", "Distance to the true surface (heat map, mm; gray: true surface not seen within "
                     f"{HEAT_MAX_MM:g} mm)" + (f" — median {heat['median_mm']:.2f} mm, 90 % within "
                                               f"{heat['p90_mm']:.2f} mm" if heat else ""))
    label("mesh_+x", f"The reconstructed mesh (mesh.ply){': ' + mesh_info if mesh_info else ''}")
    for name, _d, _u in DIRECTIONS:
        img(f"model_{name}", f"model from {name}", name)
        img(f"heat_{name}", f"distance to the true surface from {name}", name)
        img(f"mesh_{name}", f"mesh from {name}", name)
    img("heat_scale", "heat map scale (mm)")
    if grasp_pics:
        x, y, _w, _h = layout["grasp_0"]
        parts.append(f"<div class='cap' style='left:{x}px;top:{y - HEADER - 16}px'>Grasps (the sim's observer camera)"
                     "</div>")
    for k, (gi, g) in enumerate(grasp_pics):
        when = "at the start" if gi == 0 else f"after handover {gi}"
        img(f"grasp_{k}", f"grasp {gi}", f"grasp {gi} {when}: {g.get('arm')} hand, width "
                                         f"{1000 * float(g.get('width', 0)):.0f} mm")
    x, y, _w, _h = layout["plot_views"]
    parts.append(f"<div class='cap' style='left:{x}px;top:{y - HEADER - 16}px'>Plots</div>")
    img("plot_views", "points and update ratio after every view")
    img("plot_coverage", "coverage after every view")
    img("plot_timeline", "timeline of states")
    parts.append("</div>")
    for n in notes:
        parts.append(f"<p class='note'>{e(n)}</p>")

    rows = [("status", f"{s.get('status')} — {s.get('detail', '')}"), ("re-grasps", s.get("regrasps")),
            ("grasp failures", s.get("grasp_failures")), ("views captured", s.get("views_captured")),
            ("points", s.get("points")), ("final update ratio", _fmt(s.get("update_ratio_final"), ".4f")),
            ("coverage", _fmt(s.get("coverage"), ".3f")), ("Chamfer-L1 (mm)", _fmt(s.get("chamfer_l1_mm"), ".2f")),
            ("F@5mm", _fmt(s.get("f_score_5mm"), ".3f")), ("wall time (s)", _fmt(s.get("wall_time_s"), ".1f")),
            ("sim time (s)", _fmt(s.get("sim_time_s"), ".1f")), ("selector", s.get("selector")),
            ("seed", s.get("seed"))]
    parts.append("<h2>Summary</h2><table id='summary'>")
    parts += [f"<tr><th>{e(str(k))}</th><td>{e(str(v))}</td></tr>" for k, v in rows]
    parts.append("</table><h2>Time spent</h2><table id='time'><tr><th>state / activity</th><th>s</th><th>%</th></tr>")
    for name, t in list(state_totals(s.get("transitions") or [], end).items()) + \
            [(f"activity: {a}", t) for a, t in activity_totals(s.get("port_calls") or []).items()]:
        parts.append(f"<tr><td>{e(name)}</td><td>{t:.1f}</td><td>{100 * t / max(end, 1e-9):.0f}</td></tr>")
    parts.append("</table><h2>Grasps</h2><table id='grasps'><tr><th>#</th><th>arm</th><th>width (mm)</th>"
                 "<th>planner id</th></tr>")
    for k, g in enumerate(s.get("grasp_sequence") or []):
        parts.append(f"<tr><td>{k}</td><td>{e(str(g.get('arm')))}</td><td>{1000 * float(g.get('width', 0)):.0f}</td>"
                     f"<td>{g.get('id')}</td></tr>")
    parts.append("</table>")
    if s.get("failures"):
        parts.append("<h2>Grasp failures</h2><table id='failures'><tr><th>t (s)</th><th>arm</th><th>why</th></tr>")
        parts += [f"<tr><td>{f['t']:.1f}</td><td>{e(f['arm'])}</td><td>{e(f['why'])}</td></tr>" for f in s["failures"]]
        parts.append("</table>")
    parts.append("<h2>Parameters that differ from the defaults</h2><table id='parameters'>")
    parts += [f"<tr><th>{e(k)}</th><td>{e(json.dumps(v))}</td></tr>" for k, v in sorted(params.items())] \
        or ["<tr><td>none: every parameter at its default</td></tr>"]
    files = [n for n in ("model.ply", "mesh.ply", "summary.json", "bag", "logs") if (out / n).exists()]
    parts.append("</table><h2>Files</h2><p style='margin:4px 8px;font-size:13px'>"
                 + " · ".join(f"<a href='{e(n)}'>{e(n)}</a>" for n in files) + "</p>")
    parts.append(f"<script type='application/json' id='layout'>{json.dumps(layout)}</script></body></html>")
    return "\n".join(parts)


def build_index(root: str | Path, sessions: list[Path]) -> Path:
    """<root>/index.html: one row per session (a benchmark's objects) linking its report."""
    root = Path(root)
    e = html.escape
    rows = []
    for d in sessions:
        s = json.loads((d / "summary.json").read_text())
        rel = (d / "report.html").relative_to(root)
        rows.append(f"<tr><td><a href='{e(str(rel))}'>{e(str(s.get('object')))}</a></td><td>{e(str(s.get('status')))}</td>"
                    f"<td>{_fmt(s.get('coverage'), '.3f')}</td><td>{_fmt(s.get('chamfer_l1_mm'), '.2f')}</td>"
                    f"<td>{_fmt(s.get('f_score_5mm'), '.3f')}</td><td>{s.get('regrasps')}</td>"
                    f"<td>{s.get('grasp_failures')}</td><td>{s.get('views_captured')}</td>"
                    f"<td>{_fmt(s.get('wall_time_s'), '.1f')}</td><td>{e(str(s.get('detail', '')))}</td></tr>")
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>regrasp sessions</title><style>"
            "body{font-family:sans-serif}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;"
            "font-size:13px}</style></head><body><h1>Sessions</h1><table><tr><th>object</th><th>status</th>"
            "<th>coverage</th><th>Chamfer-L1 (mm)</th><th>F@5mm</th><th>re-grasps</th><th>grasp failures</th>"
            "<th>views</th><th>wall (s)</th><th>why</th></tr>" + "".join(rows) + "</table></body></html>")
    path = root / "index.html"
    path.write_text(page)
    return path
