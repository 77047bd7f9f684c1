"""One modeling session in one process, without ROS: the executive's state machine wired
straight to the sim, perception and planner cores (the code the nodes call).

For diagnosis and quick experiments: no node graph to start, the object's true pose at
hand for tracing, grasp-failure injection and the encoder-noise draw from the command
line, and, with no wall clock in the loop, the same outcome for the same seeds. The node
graph paces motions by wall time and idles the sim between calls, so its outcome for a
seed can differ.

  python -m regrasp_executive.tools.in_process box --seed 1 --grasp-failure-rate 0.6 \
      --grasp-failure-seed 1 [--selector paper] [--noise-seed 7] [--finish-rule update_ratio] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np

from regrasp_executive.core.session import (FinishCheck, GraspSpec, GripperResult, Handover, ModelingSession,
                                            Motion, PortError, SessionConfig, View, ViewAdded, motion_duration)


class InProcessPorts:
    """The session's Ports on the ROS-free cores: TalosWorld, ModelBuilder, Planner."""

    def __init__(self, max_joint_speed: float = 0.4, min_motion_time: float = 0.6,
                 noise_seed: Optional[int] = None):
        from regrasp_perception.core.model_builder import ModelBuilder
        from regrasp_planner.core.planner import Planner, PlannerConfig
        from regrasp_sim.core.world import TalosWorld
        self.world = TalosWorld()
        # No wall-clock budget: the search ends by its counts (max_plans, alternative_tries), so an
        # in-process session is the same on a quiet and a loaded machine.
        self.planner = Planner(self.world.urdf, self.world.srdf, PlannerConfig(time_budget=3600.0))
        self.model = ModelBuilder(self.world.urdf)
        self.speed, self.min_time, self.noise_seed = max_joint_speed, min_motion_time, noise_seed
        self.truth = None
        self.snapshots = []      # the model after every view (the report's per-view plots)
        self._grasp = 0
        self._scale = None       # the wrist load model, built at the first weighing

    def _q(self):
        names, q, _, _ = self.world.measured_joint_state()
        return self.planner.robot.configuration(list(names), list(q), base=self.planner.rest_configuration())

    @staticmethod
    def _held(g: GraspSpec):
        from regrasp_planner.core.selectors import HeldGrasp
        return HeldGrasp(np.asarray(g.pose, float), g.arm, float(g.width), int(g.id))

    def reset_sim(self, obj, arm, seed):
        try:
            self.truth = self.world.reset(obj, arm, None, seed=seed)
        except (ValueError, RuntimeError, OSError) as e:   # what the sim node answers as a failed reset
            raise PortError(f"reset: {e}") from None
        if self.noise_seed is not None:
            self.world.encoders.reseed(self.noise_seed)
        return GraspSpec(arm=arm, pose=self.truth.hand_in_object, width=self.truth.width)

    def reset_model(self, arm):
        self.model.reset(arm, np.eye(4))

    def _model_points(self):
        return self.model.model_arrays()[0].astype(np.float32).astype(float)   # as sent in a PointCloud2

    def plan_views(self, grasp):
        pts = self._model_points()
        nv = self.planner.plan_views(self._held(grasp), self._q(), pts if len(pts) else None)
        names = self.planner.view_joint_names[grasp.arm]
        return [View(int(v.index), list(names), list(self.planner.robot.positions(v.q, names))) for v in nv.reachable]

    def move(self, joint_names, positions, allow_contact=False):
        from regrasp_sim.core.trajectory import TrajectoryStatus
        names, q, _, _ = self.world.measured_joint_state()
        duration = motion_duration(dict(zip(names, q)), joint_names, positions, self.speed, self.min_time)
        f = self.world.run_trajectory(list(joint_names), [duration], [list(positions)],
                                      timeout=10.0, abort_on_collision=not allow_contact)
        if f.status != TrajectoryStatus.SUCCESSFUL:
            return Motion(False, f"code {int(f.status)}: {f.message}", collision=f.status == TrajectoryStatus.COLLISION)
        return Motion(True)

    def capture_and_add(self, object_may_have_moved=False):
        cap = self.world.capture()
        if object_may_have_moved:
            self.model.suspect_object_moved()
        # Colors 0..1, as perception receives them from a PointCloud2 (conversions.cloud_to_arrays).
        r = self.model.add_view(cap.points, cap.colors.astype(float) / 255.0, "rgbd_optical_frame", cap.joint_names,
                                cap.joint_positions, cap.camera_pose)
        from regrasp_executive.core.report import Snapshot
        self.snapshots.append(Snapshot(self._grasp, bool(r.accepted), self._model_points()))
        return ViewAdded(int(r.points_in_model), bool(r.accepted), self.model.hand_in_object())

    def check_finish(self, threshold):
        f = self.model.check_finish(threshold)
        return FinishCheck(f.finished, f.update_ratio, f.new_voxels, f.model_voxels)

    def plan_next_grasp(self, current, history, selector, seed):
        # Weighed at the holding wrist, as the planner node does from /wrist_ft.
        mass = max(self.wrist_loads().get(current.arm, 0.0), 0.0)
        out = self.planner.plan_next_grasp(self._model_points(), self._held(current),
                                           [self._held(h) for h in history], selector, int(seed), self._q(),
                                           object_mass=mass)
        if not out.success:
            return [], out.message, float(out.predicted_unseen_fraction)
        plans = []
        for p in out.plans:
            n = p.node
            plans.append(Handover(GraspSpec(arm=n.arm, pose=np.asarray(n.pose, float), width=float(n.width),
                                            score=float(max(n.score, 0.0)), id=int(n.grasp_id)),
                                  list(p.joint_names), list(p.approach), list(p.handover), list(p.retreat),
                                  float(p.expected_gripper_position), float(p.predicted_update_ratio),
                                  float(p.predicted_unseen_fraction)))
        return plans, "", float(out.predicted_unseen_fraction)

    def gripper(self, arm, target):
        r = self.world.run_gripper(arm, float(target), None, 2.0)
        return GripperResult(True, float(r.measured_position), bool(r.stalled), "")

    def commit_grasp(self, new_arm):
        names, q, _, _ = self.world.measured_joint_state()
        self.model.commit_grasp(list(names), list(q), new_arm)
        self._grasp += 1
        return len(self.model.model)

    def render_observer(self):
        return self.world.render_observer()

    # Wrist readings per weighing (the sim's 2 ms steps: 0.2 s of them).
    WEIGH_STEPS = 100

    def wrist_loads(self):
        """Each wrist's load (kg), the median over WEIGH_STEPS physics steps with the arms still."""
        from regrasp_common.core.robot import ARMS
        from regrasp_common.core.wrist_load import WristLoadModel
        if self._scale is None:
            self._scale = WristLoadModel(self.planner.robot)
        masses = {arm: [] for arm in ARMS}
        for _ in range(self.WEIGH_STEPS):
            self.world.step()
            names, q, _, _ = self.world.measured_joint_state()
            for arm, (f, t) in self.world.wrist_wrenches().items():
                masses[arm].append(self._scale.load(arm, list(names), list(q), f, t).mass)
        return {arm: float(np.median(m)) for arm, m in masses.items() if m}

    def save_model(self, out_dir):
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        return self.model.save(str(Path(out_dir) / "model.ply"), True, str(Path(out_dir) / "mesh.ply"))

    def evaluate(self) -> dict:
        """The model against the true mesh (evaluation only: the sim's initial grasp)."""
        from regrasp_common.core import metrics as evaluation
        pts = self.model.model_arrays()[0]
        if self.truth is None or len(pts) == 0:
            return {}
        obj = self.world.obj
        m = evaluation.evaluate(pts, obj.vertices, obj.faces, T_object_mesh=np.linalg.inv(self.truth.hand_in_object))
        return {"coverage": m.coverage, "chamfer_l1_mm": m.chamfer_l1_mm, "f_score_5mm": m.f_score}


def run(obj: str, seed: int = 0, selector: str = "view_aware", grasp_failure_rate: float = 0.0,
        grasp_failure_seed: int = 0, noise_seed: Optional[int] = None, out_dir: str = "",
        log=print, finish_rule: str = "auto") -> dict:
    ports = InProcessPorts(noise_seed=noise_seed)
    if grasp_failure_rate > 0:
        ports.world.set_grasp_failure(grasp_failure_rate, grasp_failure_seed)
    t0 = time.monotonic()
    session = ModelingSession(SessionConfig(obj, selector=selector, seed=seed, output_dir=out_dir,
                                            finish_rule=finish_rule), ports,
                              log=lambda m: log(f"{time.monotonic() - t0:7.1f} s  {m}"))
    stats = session.run()
    result = {"status": stats.state.name, "detail": stats.detail, "object": obj, "selector": selector,
              "seed": seed, "regrasps": stats.regrasps, "grasp_failures": stats.grasp_failures,
              "injected_grasp_failures": ports.world.injected_grasp_failures,
              "views_captured": stats.views_captured, "update_ratio_final": stats.last_update_ratio,
              "end_reason": stats.end_reason, "predicted_unseen_fraction": stats.predicted_unseen_fraction,
              "wall_time_s": time.monotonic() - t0,
              "sim_time_s": ports.world.time, "grasp_sequence": stats.grasp_sequence}
    result.update(ports.evaluate())
    if out_dir:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        (Path(out_dir) / "in_process.json").write_text(json.dumps(result, indent=1))
        _write_outputs(out_dir, result, session, ports,
                       {"sim.grasp_failure_rate": grasp_failure_rate, "sim.grasp_failure_seed": grasp_failure_seed,
                        "sim.noise_seed": noise_seed})
    return result


def _write_outputs(out_dir: str, result: dict, session: ModelingSession, ports: InProcessPorts,
                   sim_params: dict) -> None:
    """What a node session's output directory holds (summary.json, the true mesh, the model
    after every view in place of the bag) and its report."""
    from regrasp_executive.core import report, results
    out = Path(out_dir)
    stats = session.stats
    summary = {**result, "update_ratio_threshold": session.cfg.update_ratio_threshold,
               "points": int(session.saved.get("points", stats.points_in_model)),
               "update_ratio_final": stats.last_update_ratio, "failed_views": stats.failed_views,
               "output_dir": str(out), "model_ply": session.saved.get("model"), "mesh_ply": session.saved.get("mesh"),
               "transitions": stats.transitions, **results.session_trace(stats),
               "parameters_changed": {k: v for k, v in sim_params.items() if v not in (None, 0, 0.0)}}
    for k in ("coverage", "chamfer_l1_mm", "f_score_5mm"):
        summary.setdefault(k, None)
    if ports.truth is not None:
        summary["true_mesh"] = str(ports.world.obj.write_mesh(out / "true_mesh.ply"))
        summary["true_hand_in_mesh"] = np.asarray(ports.truth.hand_in_object, float).round(9).tolist()
    results.write_summary(str(out), summary)
    report.write_snapshots(out / "views.npz", ports.snapshots)
    report.build_session_report(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("object", help="built-in object name or mesh path")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--selector", default="view_aware")
    ap.add_argument("--grasp-failure-rate", type=float, default=0.0, help="fraction of new grasps that fail")
    ap.add_argument("--grasp-failure-seed", type=int, default=0)
    ap.add_argument("--noise-seed", type=int, default=None, help="encoder-noise draw (default: the seed's)")
    ap.add_argument("--finish-rule", default="auto", choices=["auto", "prediction", "update_ratio"],
                    help="when the session is finished (auto: Algorithm 3 for the paper selector, else the "
                         "prediction; regrasp_planner/core/finish.py)")
    ap.add_argument("--out", default="", help="directory for model.ply, mesh.ply, summary.json, report.html and "
                                              "in_process.json")
    a = ap.parse_args(argv)
    try:
        r = run(a.object, a.seed, a.selector, a.grasp_failure_rate, a.grasp_failure_seed, a.noise_seed, a.out,
                finish_rule=a.finish_rule)
    except Exception as e:   # a bad object name or mesh: say so, no traceback
        print(f"in_process: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    print(json.dumps({k: v for k, v in r.items() if k != "grasp_sequence"}, indent=1))
    return 0 if r["status"] == "DONE" else 1


if __name__ == "__main__":
    sys.exit(main())
