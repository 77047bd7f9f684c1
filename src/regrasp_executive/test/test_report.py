"""The session report builder on a small hand-made session directory: a box whose model
is known (one face 4 mm off the true surface, the bottom never seen), so each picture,
plot and table can be checked against what it must show."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from regrasp_executive.core import report

BOX = (0.06, 0.04, 0.10)     # m
OFFSET = 0.004               # the +x face of the model lies this far outside the true one


def _box_model():
    """Points on the box's faces (3 mm grid), the +x face moved out by OFFSET, the bottom
    (-z) face left out; red on the +x half, blue on the rest."""
    hx, hy, hz = (e / 2 for e in BOX)
    g = np.arange(-0.05, 0.0501, 0.003)
    pts = []
    for axis, h in enumerate((hx, hy, hz)):
        for sign in (1, -1):
            if axis == 2 and sign < 0:
                continue
            a, b = [k for k in range(3) if k != axis]
            ha, hb = (hx, hy, hz)[a], (hx, hy, hz)[b]
            ua, ub = np.meshgrid(g[np.abs(g) <= ha], g[np.abs(g) <= hb])
            p = np.zeros((ua.size, 3))
            p[:, a], p[:, b], p[:, axis] = ua.ravel(), ub.ravel(), sign * h
            if axis == 0 and sign > 0:
                p[:, 0] += OFFSET
            pts.append(p)
    pts = np.vstack(pts)
    colors = np.where(pts[:, [0]] > 0, [[0.9, 0.1, 0.1]], [[0.1, 0.2, 0.9]])
    return pts, colors


def make_session(out: Path) -> Path:
    import open3d as o3d
    import trimesh
    from PIL import Image
    out.mkdir(parents=True, exist_ok=True)
    box = trimesh.creation.box(extents=BOX)
    box.export(out / "true_mesh.ply")
    pts, colors = _box_model()
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pc.colors = o3d.utility.Vector3dVector(colors)
    o3d.io.write_point_cloud(str(out / "model.ply"), pc)
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(box.vertices), o3d.utility.Vector3iVector(box.faces))
    mesh.vertex_colors = o3d.utility.Vector3dVector(np.full((len(box.vertices), 3), 0.8))
    o3d.io.write_triangle_mesh(str(out / "mesh.ply"), mesh)
    (out / "grasps").mkdir(exist_ok=True)
    ramp = np.zeros((120, 160, 3), np.uint8)
    ramp[..., 0] = np.linspace(0, 255, 160)[None, :]
    ramp[..., 1] = np.linspace(0, 255, 120)[:, None]
    Image.fromarray(ramp).save(out / "grasps" / "grasp_0.png")
    half = pts[:, 0] < 0
    report.write_snapshots(out / "views.npz", [report.Snapshot(0, True, pts[half][::2]),
                                               report.Snapshot(0, True, pts[half]),
                                               report.Snapshot(1, False, pts[half]),
                                               report.Snapshot(1, True, pts)])
    summary = {
        "status": "DONE", "detail": "update ratio 0.0400 < r = 0.1 after 1 re-grasps", "object": "test_box",
        "selector": "paper", "seed": 0, "update_ratio_threshold": 0.1, "regrasps": 1, "grasp_failures": 1,
        "views_captured": 4, "points": len(pts), "update_ratio_final": 0.04, "coverage": 0.83,
        "chamfer_l1_mm": 1.9, "f_score_5mm": 0.9, "sim_time_s": 30.0, "wall_time_s": 14.0,
        "true_mesh": str(out / "true_mesh.ply"), "true_hand_in_mesh": np.eye(4).tolist(),
        "grasp_sequence": [{"id": 0, "arm": "left", "width": 0.06, "picture": "grasps/grasp_0.png"},
                           {"id": 4, "arm": "right", "width": 0.04}],
        "transitions": [{"t": 0.0, "from": "IDLE", "to": "RESETTING"}, {"t": 1.0, "from": "RESETTING", "to": "OBSERVE"},
                        {"t": 5.0, "from": "OBSERVE", "to": "CHECK_FINISH"},
                        {"t": 5.5, "from": "CHECK_FINISH", "to": "PLAN_NEXT_GRASP"},
                        {"t": 8.0, "from": "PLAN_NEXT_GRASP", "to": "HANDOVER"},
                        {"t": 10.0, "from": "HANDOVER", "to": "OBSERVE"}, {"t": 13.0, "from": "OBSERVE", "to": "DONE"}],
        "views": [{"t": 2.0 + k, "grasp": int(k > 1), "view": k, "accepted": k != 2, "points_in_model": 100 * k}
                  for k in range(4)],
        "finish_checks": [{"t": 5.0, "grasp": 0, "update_ratio": 1.0, "views": 2},
                          {"t": 13.0, "grasp": 1, "update_ratio": 0.04, "views": 4}],
        "failures": [{"t": 9.0, "arm": "right", "why": "fingers closed on nothing (-0.950 rad)"}],
        "port_calls": [["planning", "plan_views", 1.0, 1.5], ["motion", "move", 1.5, 3.5],
                       ["perception", "capture_and_add", 3.5, 4.0], ["planning", "plan_next_grasp", 5.5, 8.0],
                       ["motion", "gripper", 8.0, 9.5]],
        "parameters_changed": {"max_regrasps": 3},
    }
    (out / "summary.json").write_text(json.dumps(summary))
    return out


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = make_session(tmp_path_factory.mktemp("report") / "session")
    return out, report.build_session_report(out)


def _picture(out: Path, name: str) -> np.ndarray:
    from PIL import Image
    return np.asarray(Image.open(out / "report" / f"{name}.png").convert("RGB")).astype(float)


def _center(img: np.ndarray, r: int = 6) -> np.ndarray:
    c = img.shape[0] // 2
    return img[c - r:c + r, c - r:c + r].reshape(-1, 3).mean(axis=0)


def test_the_heat_map_colors_each_face_by_its_distance_to_the_true_surface(session):
    out, _ = session
    off, on = report.heat_colors(np.array([OFFSET * 1000.0]))[0] * 255, report.heat_colors(np.array([0.0]))[0] * 255
    # Seen head-on (normal along the view): no shading, the scale's own color.
    assert np.abs(_center(_picture(out, "heat_px")) - off).max() < 25
    for face in ("heat_mx", "heat_py", "heat_pz"):
        assert np.abs(_center(_picture(out, face)) - on).max() < 25, face
    # The bottom was never seen: the true surface shows there, gray.
    assert np.abs(_center(_picture(out, "heat_mz")) - report.UNSEEN).max() < 25


def test_the_model_and_mesh_pictures_show_them_from_six_directions(session):
    out, html = session
    red = _center(_picture(out, "model_px"))
    blue = _center(_picture(out, "model_mx"))
    assert red[0] > 150 > red[2] and blue[2] > 150 > blue[0]   # the model's own colors, head-on
    for name, _d, _u in report.DIRECTIONS:
        for kind in ("model", "mesh"):
            img = _picture(out, f"{kind}_{report._stem(name)}")
            bg = np.all(img == report.BACKGROUND, axis=2)
            assert 0.05 < (~bg).mean() < 0.9, (kind, name)   # the object, framed with room around it
    # The mesh's gray (0.8) head-on, unshaded, also on the bottom the model lacks.
    assert np.abs(_center(_picture(out, "mesh_mz")) - 0.8 * 255).max() < 10


def test_the_page_names_the_outcome_the_grasps_and_the_changed_parameters(session):
    out, html = session
    page = html.read_text()
    for text in ("test_box: DONE", "update ratio 0.0400 &lt; r = 0.1", "grasp 0 at the start: left hand, width 60 mm",
                 "fingers closed on nothing", "executive.max_regrasps", "request.selector", "&quot;paper&quot;",
                 "<th>F@5mm</th><td>0.900</td>", "<th>wall time (s)</th><td>14.0</td>"):
        assert text in page, text
    # Every picture on the board exists beside the page.
    layout = json.loads(page.split("id='layout'>")[1].split("</script>")[0])
    for name in [n for n in layout if not n.startswith("_")]:
        src = page.split(f"<img id='{name}' src='")[1].split("'")[0]
        assert (html.parent / src).is_file(), name
    assert {"plot_views", "plot_coverage", "plot_timeline", "heat_scale", "grasp_0"} <= set(layout)


def test_time_in_each_state_and_activity():
    calls = [["planning", "a", 1.0, 1.5], ["motion", "b", 1.5, 3.5], ["planning", "c", 5.5, 8.0]]
    assert report.activity_totals(calls) == {"planning": 3.0, "motion": 2.0}
    tr = [{"t": 0.0, "to": "RESETTING"}, {"t": 1.0, "to": "OBSERVE"}, {"t": 4.0, "to": "RESETTING"}]
    assert report.state_totals(tr, end=6.0) == {"RESETTING": 3.0, "OBSERVE": 3.0}


def test_update_ratio_after_every_view_is_perceptions():
    v = 0.003
    block = (np.stack(np.meshgrid(*[np.arange(10)] * 3), -1).reshape(-1, 3) + 0.5) * v
    far = block + [100 * v, 0, 0]
    near = block + [10 * v, 0, 0]       # touching the first block: one layer counts as seen
    snaps = [report.Snapshot(0, True, block), report.Snapshot(1, True, np.vstack([block, far])),
             report.Snapshot(2, True, np.vstack([block, far, near]))]
    u = report.update_ratios(snaps, v, radius_voxels=1)
    assert u[0] == 1.0                   # the first grasp has nothing before it
    assert u[1] == pytest.approx(1000 / 2000)
    assert u[2] == pytest.approx(900 / 2900)


def test_make_report_over_a_directory_of_sessions(tmp_path, capsys):
    from regrasp_executive.tools import make_report
    for name in ("a", "b"):
        make_session(tmp_path / "bench" / name)
    assert make_report.main([str(tmp_path / "bench")]) == 0
    printed = capsys.readouterr().out.split()
    assert str(tmp_path / "bench" / "index.html") in printed
    index = (tmp_path / "bench" / "index.html").read_text()
    assert "href='a/report.html'" in index and "href='b/report.html'" in index
    assert (tmp_path / "bench" / "a" / "report.html").exists()
    # Not a results directory: said so, exit 2.
    (tmp_path / "empty").mkdir()
    assert make_report.main([str(tmp_path / "empty")]) == 2
    assert "no summary.json" in capsys.readouterr().err


def test_the_board_layout_places_pictures_apart():
    rects = {k: v for k, v in report.board_layout(6).items() if not k.startswith("_")}
    boxes = list(rects.values())
    for i, (x, y, w, h) in enumerate(boxes):
        assert x >= 0 and y >= report.HEADER and x + w <= 1400
        for (x2, y2, w2, h2) in boxes[i + 1:]:
            assert x + w <= x2 or x2 + w2 <= x or y + h <= y2 or y2 + h2 <= y


def test_the_hand_made_report_in_chromium(session, tmp_path):
    """Opened in headless Chromium, every picture of the board shows, where the page put it."""
    sys.path.insert(0, str(Path(__file__).parent))
    import report_browser
    out, html = session
    shot = report_browser.screenshot(html, tmp_path / "report.png")
    names = [n for n in report_browser.layout_of(html) if not n.startswith("_")]
    report_browser.check_pictures(html, shot, names)
    # The check sees a picture that did not load.
    import shutil
    broken = tmp_path / "broken"
    shutil.copytree(out, broken)
    (broken / "report" / "plot_coverage.png").unlink()
    shot = report_browser.screenshot(broken / "report.html", tmp_path / "broken.png")
    with pytest.raises(AssertionError, match="plot_coverage: blank"):
        report_browser.check_pictures(broken / "report.html", shot, names)
