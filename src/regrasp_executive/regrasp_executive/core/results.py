"""Session results: summary.json and the evaluation against the true mesh.

Evaluation is the only place that touches simulator ground truth (the true mesh and
the initial grasp), and only after the session ended.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Optional

import numpy as np

SUMMARY_KEYS = ("status", "object", "selector", "regrasps", "grasp_failures", "views_captured", "points",
                "update_ratio_final", "end_reason", "predicted_unseen_fraction", "coverage", "chamfer_l1_mm", "f_score_5mm", "sim_time_s",
                "wall_time_s")


def evaluate_model(model_ply: str, mesh_path: str, hand_in_mesh: np.ndarray, tau: float = 0.005) -> dict:
    """Coverage / Chamfer-L1 / F-score of the saved model against the true mesh.

    The model lives in the object frame = the holding hand's frame at the first grasp;
    the true mesh is mapped into it with the sim's initial grasp (hand pose in the
    mesh frame)."""
    import open3d as o3d
    import trimesh

    from regrasp_common.core import metrics as evaluation

    cloud = o3d.io.read_point_cloud(model_ply)
    points = np.asarray(cloud.points)
    if len(points) == 0:
        return {"coverage": 0.0, "chamfer_l1_mm": -1.0, "f_score_5mm": 0.0}
    mesh = trimesh.load(mesh_path, force="mesh", process=False)
    T_object_mesh = np.linalg.inv(np.asarray(hand_in_mesh, dtype=float))
    m = evaluation.evaluate(points, np.asarray(mesh.vertices), np.asarray(mesh.faces), tau=tau,
                            T_object_mesh=T_object_mesh)
    return {"coverage": m.coverage, "chamfer_l1_mm": m.chamfer_l1_mm, "f_score_5mm": m.f_score,
            "accuracy_mm": m.accuracy_mm, "completeness_mm": m.completeness_mm}


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def write_summary(out_dir: str, summary: dict) -> Path:
    path = Path(out_dir) / "summary.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    if missing:
        raise ValueError(f"summary lacks {missing}")
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(_clean(summary), indent=2, sort_keys=False) + "\n")
    tmp.replace(path)
    return path


def read_summary(out_dir: str) -> Optional[dict]:
    path = Path(out_dir) / "summary.json"
    return json.loads(path.read_text()) if path.exists() else None


def session_trace(stats) -> dict:
    """What the session report plots, from a session's SessionStats: every view, finish
    check, grasp failure, taker closing and port call, with its time (s of wall time since
    the start)."""
    return {"views": list(stats.views), "finish_checks": list(stats.finish_checks),
            "failures": list(stats.failures), "closings": list(stats.closings),
            "port_calls": list(stats.port_calls)}


def keep_true_mesh(mesh_path: str, out_dir: str) -> str:
    """Copy the sim's true mesh (evaluation only) into the output directory as true_mesh.ply,
    so the directory stays complete after the sim's temporary files are gone; returns the
    copy's path (the original's when it cannot be copied)."""
    import shutil
    src, dst = Path(mesh_path), Path(out_dir) / ("true_mesh" + Path(mesh_path).suffix)
    try:
        shutil.copyfile(src, dst)
        return str(dst)
    except OSError:
        return str(src)
