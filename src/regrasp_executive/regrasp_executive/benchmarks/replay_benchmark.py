"""Replay recorded sessions through perception, with changed parameters, against the truth.

    replay_benchmark DIR [DIR ...] [--set registration.slip_min_gain=0.2 ...]
                     [--objects toy_airplane,banana] [--out replay.json]

DIR is a session directory (summary.json and bag/) or any directory holding such
directories (a modeling_benchmark output, results/): searched recursively. Each session's
perception is re-run from its bag -- the same ModelBuilder calls in the same order, with
the configuration recorded at reset plus the --set overrides -- and the model is scored
against the sim's true mesh (coverage, Chamfer-L1, F@5mm, beside the online values).

Where the bag holds the sim's ground truth (/regrasp/sim/ground_truth/object_pose and
.../joint_states, recorded since they exist), every view is also checked for where it was
placed: the camera's pose in the object frame from kinematics and registration against
the true one, as the displacement of the object center and an angle, and as how far the
object's true surface, moved by that error, lands from itself (90th percentile over the
surface: blind to the object's symmetries, so a bowl turned about its axis is placed right). This
is the object frame's tracking error through grasps and handovers: what a model's
precision comes from.
The true hand pose on the object at every view also gives how far the object really moved
in the hand within each grasp (the physics, apart from what perception made of it).

The robot's motions stay as recorded: a replay shows what a perception change does to
the same views, not what the planner would then have done differently. About 8 s per
session on these machines; a benchmark run of nine objects replays in about a minute.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

from regrasp_common.core import metrics as evaluation
from regrasp_common.core.transforms import invert, rotation_angle
from regrasp_perception import conversions as conv
from regrasp_perception import recording
from regrasp_perception.core.model_builder import PerceptionConfig
from regrasp_perception.tools.rebuild_model import BagError, builder_factory, make_typestore, read_session

TRUE_POSE_TOPIC = "/regrasp/sim/ground_truth/object_pose"
TRUE_JOINTS_TOPIC = "/regrasp/sim/ground_truth/joint_states"
MAX_TRUTH_AGE_NS = 250_000_000    # a view without ground truth this near in sim time is not checked
BAD_PLACEMENT_MM = 5.0            # a view whose surface lands farther off than this is misplaced


def find_sessions(paths: list[str]) -> list[Path]:
    """Session directories (summary.json beside a bag/) under the given paths, in order."""
    out = []
    for p in map(Path, paths):
        if not p.exists():
            raise FileNotFoundError(f"'{p}' does not exist")
        cands = [p] if (p / "summary.json").exists() else sorted(s.parent for s in p.rglob("summary.json"))
        out += [c for c in cands if (c / "bag").is_dir() and c not in out]
    return out


def parse_overrides(items: list[str]) -> dict:
    """key=value pairs (values as JSON where they parse: numbers, true/false, lists)."""
    out = {}
    for it in items:
        if "=" not in it:
            raise ValueError(f"--set '{it}': expected key=value")
        k, v = it.split("=", 1)
        try:
            out[k.strip()] = json.loads(v)
        except json.JSONDecodeError:
            out[k.strip()] = v
    PerceptionConfig.from_flat(out)   # unknown keys are an error now, not per session
    return out


class Samples:
    """Time-stamped ground-truth samples in stamp order: the one nearest a stamp, if it is
    within MAX_TRUTH_AGE_NS (the stamps are indexed once, not per view)."""

    def __init__(self, samples: list):
        self.samples = sorted(samples, key=lambda x: x[0])
        self.stamps = np.array([x[0] for x in self.samples], dtype=np.int64)

    def near(self, stamp: int):
        if not len(self.samples):
            return None
        k = int(np.argmin(np.abs(self.stamps - stamp)))
        return self.samples[k] if abs(int(self.stamps[k]) - stamp) <= MAX_TRUTH_AGE_NS else None


def read_ground_truth(bag: Path) -> tuple[Samples, Samples]:
    """(Samples of (stamp_ns, T_base_mesh), Samples of (stamp_ns, names, positions)) from
    the sim's ground-truth topics (empty where the bag has none)."""
    from rosbags.highlevel import AnyReader
    poses, joints = [], []
    reader = AnyReader([bag], default_typestore=make_typestore())
    reader.open()
    try:
        conns = [c for c in reader.connections if c.topic in (TRUE_POSE_TOPIC, TRUE_JOINTS_TOPIC)]
        if not conns:   # (messages() with no connections would read every topic)
            return Samples(poses), Samples(joints)
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = conv.stamp_to_ns(msg.header.stamp)
            if conn.topic == TRUE_POSE_TOPIC:
                poses.append((stamp, conv.pose_msg_to_matrix(msg.pose)))
            else:
                joints.append((stamp, *conv.joint_state_arrays(msg)))
    finally:
        reader.close()
    return Samples(poses), Samples(joints)


class Truth:
    """The true mesh and first grasp of a session: from its summary (recorded since
    true_hand_in_mesh exists) or, for a built-in object, regenerated by the sim's seeded reset."""

    def __init__(self):
        self._world = None

    def world(self):
        if self._world is None:
            from regrasp_sim.core.world import TalosWorld
            self._world = TalosWorld()
        return self._world

    def __call__(self, summary: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        mesh = summary.get("true_mesh")
        H = summary.get("true_hand_in_mesh")
        if mesh and H is not None and Path(mesh).exists():
            import trimesh
            m = trimesh.load(mesh, force="mesh", process=False)
            return np.asarray(m.vertices), np.asarray(m.faces), np.asarray(H, float)
        seq = summary.get("grasp_sequence") or [{}]
        arm = seq[0].get("arm", "left")
        w = self.world()
        g = w.reset(summary["object"], arm, seed=int(summary.get("seed", 0)))
        return np.asarray(w.obj.vertices), np.asarray(w.obj.faces), np.asarray(g.hand_in_object, float)


def replay_session(session: Path, overrides: dict, urdf: str, truth: Truth) -> dict:
    summary = json.loads((session / "summary.json").read_text())
    row = {"session": str(session), "object": summary.get("object"), "seed": summary.get("seed"),
           "status": summary.get("status"), "grasp_failures": summary.get("grasp_failures"),
           "online": {k: summary.get(k) for k in ("coverage", "chamfer_l1_mm", "f_score_5mm")}}
    _, events, views, states = read_session(session / "bag")
    resets = [e for e in events if e["event"] == "reset"]
    if not resets:
        raise BagError("the bag holds no reset event: nothing to replay")
    poses, joints = read_ground_truth(session / "bag")
    vertices, faces, hand_in_mesh = truth(summary)
    H0 = np.asarray(resets[-1]["hand_in_object"], float)
    T_mesh_O = hand_in_mesh @ invert(H0)           # the object frame, fixed to the object
    surface = Surface(vertices, faces, invert(T_mesh_O))
    builders, placements, first_hand = [], [], {}
    factory = builder_factory(urdf, overrides)

    def make_builder(flat: dict):
        builders.append(factory(flat))
        return builders[-1]

    def on_view(ev, js, hand_before, result):
        b = builders[-1]
        place = {"view": ev.get("view"), "grasp": b.grasp_index, "accepted": bool(result.accepted),
                 "message": result.message}
        pose, gj = poses.near(int(ev["stamp_ns"])), joints.near(int(ev["stamp_ns"]))
        if pose is not None and gj is not None:
            try:
                q_meas = b.frame.configuration(js.names, js.positions)
                q_true = b.robot.configuration(gj[1], list(gj[2]))
                frame = ev.get("frame_id") or "rgbd_optical_frame"
                arm = b.holding_arm
                cam_true = invert(T_mesh_O) @ invert(pose[1]) @ b.robot.frame_pose(q_true, frame)
                cam_kin = hand_before @ invert(b.robot.hand_pose(q_meas, arm)) @ b.robot.frame_pose(q_meas, frame)
                place["kinematic"] = _placement_error(cam_kin, cam_true, b.crop_center, surface)
                # Where the holding hand really was on the object: its change over a grasp's
                # views is how far the object moved in the hand (physics, not perception).
                hand_true = invert(T_mesh_O) @ invert(pose[1]) @ b.robot.hand_pose(q_true, arm)
                first = first_hand.setdefault(b.grasp_index, hand_true)
                place["moved_in_hand"] = _placement_error(hand_true, first, b.crop_center)
                if result.accepted and result.camera_in_object is not None:
                    place["placed"] = _placement_error(result.camera_in_object, cam_true, b.crop_center,
                                                       surface)
            except (KeyError, ValueError) as exc:
                place["truth_error"] = str(exc)
        placements.append(place)

    builder, report = recording.replay(events, views, states, make_builder, on_view)
    if factory.dropped:
        report.messages.append("recorded parameters unknown to this version: " + ", ".join(factory.dropped))
    points = builder.model_arrays()[0]
    m = evaluation.evaluate(points, vertices, faces, T_object_mesh=invert(T_mesh_O))
    row["replay"] = {"coverage": m.coverage, "chamfer_l1_mm": m.chamfer_l1_mm, "f_score_5mm": m.f_score,
                     "precision": m.precision, "points": int(len(points))}
    row.update(views=report.views, accepted=report.accepted, handovers=report.commits,
               verdicts_changed=len(report.mismatches), messages=report.messages)
    checked = [p for p in placements if "placed" in p]
    row["ground_truth"] = bool(checked)
    if checked:
        mm = [p["placed"]["mm"] for p in checked]
        on_surface = [p["placed"]["surface_mm"] for p in checked]
        row["tracking"] = {
            "views_checked": len(checked), "median_mm": statistics.median(mm), "max_mm": max(mm),
            "surface_median_mm": statistics.median(on_surface), "surface_max_mm": max(on_surface),
            "misplaced": sum(1 for x in on_surface if x > BAD_PLACEMENT_MM),
            "per_grasp": {str(g): round(statistics.median([p["placed"]["mm"] for p in checked if p["grasp"] == g]), 2)
                          for g in sorted({p["grasp"] for p in checked})},
            # The object's largest true motion in the hand within each grasp (mm at its center, deg).
            "moved_in_hand": {str(g): {u: max(p["moved_in_hand"][u] for p in checked if p["grasp"] == g)
                                       for u in ("mm", "deg")}
                              for g in sorted({p["grasp"] for p in checked})}}
    row["placements"] = placements
    return row


class Surface:
    """The true surface in the object frame: samples to move (3 mm apart) and a denser set
    (1 mm) standing for the surface they are measured against."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, T_object_mesh: np.ndarray,
                 spacing: float = 0.003, reference_spacing: float = 0.001):
        from scipy.spatial import cKDTree

        def in_object(spacing):
            p = evaluation.sample_surface(vertices, faces, spacing)
            return p @ T_object_mesh[:3, :3].T + T_object_mesh[:3, 3]
        self.points = in_object(spacing)
        self.tree = cKDTree(in_object(reference_spacing))

    def misfit(self, E: np.ndarray) -> float:
        """How far (m) the surface moved by E lies from the surface itself: the 90th
        percentile over the surface (the parts that moved most, without a few outliers)."""
        moved = self.points @ E[:3, :3].T + E[:3, 3]
        return float(np.percentile(self.tree.query(moved)[0], 90))


def _placement_error(cam_est: np.ndarray, cam_true: np.ndarray, point: np.ndarray,
                     surface: Surface | None = None) -> dict:
    """How far a view's points near `point` (object frame) land from where they belong; with
    `surface`, also how far the true surface lands from itself (symmetries cost nothing)."""
    E = cam_est @ invert(cam_true)
    p = np.asarray(point, float)
    out = {"mm": round(float(np.linalg.norm(E[:3, :3] @ p + E[:3, 3] - p)) * 1000, 2),
           "deg": round(float(np.degrees(rotation_angle(E))), 2)}
    if surface is not None:
        out["surface_mm"] = round(surface.misfit(E) * 1000, 2)
    return out


def _fmt(v, f=".3f"):
    return "-" if v is None else format(v, f)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="+", help="session directories, or directories holding them")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="perception parameter override, e.g. registration.slip_min_gain=0.2 (repeatable)")
    ap.add_argument("--objects", default="", help="only these objects (comma-separated)")
    ap.add_argument("--urdf", default="", help="robot description file (default: the sim's TALOS)")
    ap.add_argument("--out", default="", help="JSON results file")
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--ros-args" in argv:
        argv = argv[:argv.index("--ros-args")]
    a = ap.parse_args(argv)
    try:
        overrides = parse_overrides(a.set)
        sessions = find_sessions(a.paths)
        if a.urdf:
            urdf = Path(a.urdf).read_text()
        else:
            from regrasp_common.core.robot import talos_urdf
            urdf = talos_urdf()
    except (ValueError, KeyError, OSError) as exc:
        print(f"replay_benchmark: error: {exc}", file=sys.stderr)
        return 2
    only = {o for o in a.objects.split(",") if o}
    truth, rows = Truth(), []
    print(f"{'object':14} {'online F5':>9} {'replay F5':>9} {'coverage':>8} {'track med/max mm':>17} "
          f"{'surface med/max':>15} {'misplaced':>9} {'moved in hand':>14}  session")
    for s in sessions:
        obj = json.loads((s / "summary.json").read_text()).get("object")
        if only and obj not in only:
            continue
        try:
            row = replay_session(s, overrides, urdf, truth)
        except (BagError, OSError, ValueError, KeyError) as exc:
            print(f"{obj or '?':14} cannot replay {s}: {exc}", file=sys.stderr)
            rows.append({"session": str(s), "object": obj, "error": str(exc)})
            continue
        rows.append(row)
        tr = row.get("tracking")
        track = f"{tr['median_mm']:.1f}/{tr['max_mm']:.1f}" if tr else "no truth"
        on_surface = f"{tr['surface_median_mm']:.1f}/{tr['surface_max_mm']:.1f}" if tr else "-"
        moved = (f"{max(e['mm'] for e in tr['moved_in_hand'].values()):.0f}mm/"
                 f"{max(e['deg'] for e in tr['moved_in_hand'].values()):.0f}deg") if tr else "-"
        print(f"{row['object']:14} {_fmt(row['online']['f_score_5mm']):>9} {_fmt(row['replay']['f_score_5mm']):>9} "
              f"{_fmt(row['replay']['coverage']):>8} {track:>17} {on_surface:>15} {tr['misplaced'] if tr else '-':>9} "
              f"{moved:>14}  {s}",
              flush=True)
    done = [r for r in rows if "replay" in r]
    changed = [r for r in done if r["online"]["f_score_5mm"] is not None
               and abs(r["replay"]["f_score_5mm"] - r["online"]["f_score_5mm"]) > 0.002]
    agg = {"sessions": len(done), "errors": len(rows) - len(done), "overrides": overrides,
           "f5_below_0.95": sum(1 for r in done if r["replay"]["f_score_5mm"] < 0.95),
           "coverage_below_0.98": sum(1 for r in done if r["replay"]["coverage"] < 0.98),
           "f5_changed": len(changed),
           "f5_mean_online": statistics.mean([r["online"]["f_score_5mm"] for r in done
                                              if r["online"]["f_score_5mm"] is not None] or [0.0]),
           "f5_mean_replay": statistics.mean([r["replay"]["f_score_5mm"] for r in done] or [0.0])}
    print(json.dumps(agg))
    for r in changed:
        print(f"changed: {r['object']} {r['online']['f_score_5mm']:.4f} -> {r['replay']['f_score_5mm']:.4f}  "
              f"{r['session']}")
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps({"summary": agg, "sessions": rows}, indent=1))
    return 0 if done and len(done) == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
