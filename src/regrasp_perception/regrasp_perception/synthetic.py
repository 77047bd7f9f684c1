"""Synthetic RGB-D captures for tests and benchmarks (ROS-free, no simulator needed).

Ray-casts the true object mesh, held in a hand, together with the robot's collision
geometry from the head camera (pinhole, optical frame z forward, x right, y down), so
that every returned point is labelled object / robot / nothing. It reproduces the one
thing a capture must: a colored cloud in the optical frame whose placement is known
exactly. The MuJoCo sim is the real data source; this keeps unit tests fast and exact.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
import pinocchio as pin

from regrasp_common.core.robot import ARM_JOINTS, HAND_FRAME
from regrasp_common.core.robot_model import RobotModel
from regrasp_common.core.transforms import from_rotvec_translation, invert, transform_points

from .core.self_filter import RobotBody

LABEL_NONE, LABEL_OBJECT, LABEL_ROBOT = 0, 1, 2


@dataclass
class Capture:
    points: np.ndarray          # (N, 3) optical frame
    colors: np.ndarray          # (N, 3) 0..1
    labels: np.ndarray          # (N,) LABEL_OBJECT / LABEL_ROBOT
    joint_names: list
    positions: np.ndarray       # TRUE joint positions used to render
    T_base_object: np.ndarray   # true object (mesh) pose
    T_base_camera: np.ndarray


class SyntheticScene:
    """A held object and the robot, seen by the head camera."""

    def __init__(self, urdf: str, vertices, faces, vertex_colors, holding_arm: str = "left",
                 hand_in_mesh: np.ndarray | None = None, width: int = 320, height: int = 240,
                 fovy_deg: float = 45.0, robot_color=(0.35, 0.35, 0.38)):
        self.robot = RobotModel(urdf)
        self.body = RobotBody(urdf)
        self.vertices = np.asarray(vertices, float)
        self.faces = np.asarray(faces, np.int64)
        self.vertex_colors = np.asarray(vertex_colors, float)
        self.holding_arm = holding_arm
        # Default grasp: the object's center between the fingertips, hand z up the object z.
        if hand_in_mesh is None:
            hand_in_mesh = np.eye(4)
            hand_in_mesh[:3, 3] = -self.body.grasp_center_in_hand(holding_arm)
        self.hand_in_mesh = np.asarray(hand_in_mesh, float)
        self.width, self.height = width, height
        f = 0.5 * height / np.tan(np.radians(fovy_deg) / 2)
        self.K = np.array([[f, 0, width / 2], [0, f, height / 2], [0, 0, 1.0]])
        self.robot_color = np.asarray(robot_color, float)

    # -- kinematics -----------------------------------------------------------------
    def object_pose(self, names, positions) -> np.ndarray:
        q = self.robot.configuration(names, positions)
        return self.robot.hand_pose(q, self.holding_arm) @ invert(self.hand_in_mesh)

    def solve_view(self, direction_in_object, distance: float = 0.5, q0=None, roll: float = 0.0,
                   iters: int = 200, seed: int = 0):
        """Arm configuration that shows the object center to the fixed head camera from
        direction_in_object (object frame, towards the camera). None if unreachable."""
        rm = self.robot
        q = rm.neutral() if q0 is None else np.array(q0, float)
        T_bc = rm.camera_pose(q)
        d = np.asarray(direction_in_object, float)
        d /= np.linalg.norm(d)
        # Object rotation: its -d axis must point along the camera z (looking at it).
        z = -d
        a = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
        x = np.cross(a, z); x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R_obj_cam = np.stack([x, y, z], axis=1)   # camera axes in the object frame
        T_cam_obj = np.eye(4)
        T_cam_obj[:3, :3] = from_rotvec_translation([0, 0, roll], [0, 0, 0])[:3, :3] @ R_obj_cam.T
        T_cam_obj[:3, 3] = [0, 0, distance]
        target = pin.SE3(T_bc @ T_cam_obj @ self.hand_in_mesh)
        fid = rm.frame_id(HAND_FRAME[self.holding_arm])
        idx = [rm.model.joints[rm.model.getJointId(n)].idx_v for n in ARM_JOINTS[self.holding_arm]]
        rng = np.random.default_rng(seed)
        for attempt in range(8):
            if attempt:
                for n in ARM_JOINTS[self.holding_arm]:
                    i = rm.q_index(n)
                    q[i] = rng.uniform(rm.lower[i], rm.upper[i])
            for _ in range(iters):
                pin.framesForwardKinematics(rm.model, rm.data, q)
                err = pin.log6(rm.data.oMf[fid].actInv(target)).vector
                if np.linalg.norm(err[:3]) < 1e-5 and np.linalg.norm(err[3:]) < 1e-4:
                    return q
                J = pin.computeFrameJacobian(rm.model, rm.data, q, fid, pin.LOCAL)[:, idx]
                dq = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), err)
                dq = np.clip(dq, -0.3, 0.3)
                for k, i in enumerate(idx):
                    q[i] = np.clip(q[i] + dq[k], rm.lower[i], rm.upper[i])
        return None

    # -- rendering ------------------------------------------------------------------
    def render(self, names, positions, noise_std: float = 0.0, seed: int = 0, with_robot: bool = True) -> Capture:
        names = list(names)
        positions = np.asarray(positions, float)
        q = self.robot.configuration(names, positions)
        T_bc = self.robot.camera_pose(q)
        T_bo = self.object_pose(names, positions)
        scene = o3d.t.geometry.RaycastingScene()
        ov = transform_points(invert(T_bc) @ T_bo, self.vertices).astype(np.float32)
        oid = scene.add_triangles(o3d.core.Tensor(ov), o3d.core.Tensor(self.faces.astype(np.uint32)))
        if with_robot:
            # The camera sits inside the head's collision shell: leave the head out.
            rv, rt = self.body.posed_mesh(names, positions, links=r"(?!head_|rgbd_).*")
            scene.add_triangles(o3d.core.Tensor(transform_points(invert(T_bc), rv).astype(np.float32)),
                                o3d.core.Tensor(rt))
        u, v = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        dirs = np.stack([(u - self.K[0, 2]) / self.K[0, 0], (v - self.K[1, 2]) / self.K[1, 1],
                         np.ones_like(u)], axis=-1).reshape(-1, 3)
        rays = np.hstack([np.zeros_like(dirs), dirs]).astype(np.float32)
        ans = scene.cast_rays(o3d.core.Tensor(rays))
        t = ans["t_hit"].numpy()
        hit = np.isfinite(t)
        gid = ans["geometry_ids"].numpy()[hit]
        prim = ans["primitive_ids"].numpy()[hit]
        uv = ans["primitive_uvs"].numpy()[hit]
        depth = t[hit]                       # dirs have z = 1: t is the depth
        if noise_std > 0:
            depth = depth + np.random.default_rng(seed).normal(0.0, noise_std, depth.shape)
        pts = dirs[hit] * depth[:, None]
        labels = np.where(gid == oid, LABEL_OBJECT, LABEL_ROBOT).astype(np.uint8)
        cols = np.tile(self.robot_color, (len(pts), 1))
        obj = labels == LABEL_OBJECT
        tri = self.faces[prim[obj]]
        w = np.stack([1 - uv[obj, 0] - uv[obj, 1], uv[obj, 0], uv[obj, 1]], axis=1)
        cols[obj] = np.einsum("nk,nkc->nc", w, self.vertex_colors[tri])
        return Capture(pts, cols, labels, names, positions, T_bo, T_bc)


def view_configurations(scene: SyntheticScene, n_views: int = 6, spread: float = 0.45, seed: int = 0,
                        distance: float = 0.5) -> list[np.ndarray]:
    """Arm configurations showing the held object from n_views nearby directions (a small
    patch of the view sphere, like consecutive views of a tour), seeded."""
    rm = scene.robot
    q0 = rm.neutral()
    q0[rm.q_index("head_1_joint")] = 0.5
    q0[rm.q_index("head_2_joint")] = 0.4 if scene.holding_arm == "left" else -0.4
    q0[rm.q_index(f"gripper_{scene.holding_arm}_joint")] = -0.2
    base = np.array([0.6, 0.3 if scene.holding_arm == "left" else -0.3, 0.5])
    base /= np.linalg.norm(base)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(6 * n_views):
        if len(out) >= n_views:
            break
        d = base + spread * rng.normal(size=3) if out else base
        for roll in (0.0, np.pi / 2, np.pi, -np.pi / 2):
            q = scene.solve_view(d, distance, q0, roll=roll, iters=100)
            if q is not None:
                out.append(q)
                break
    return out


def synthetic_handover(scene: SyntheticScene, names, q: np.ndarray, seed: int = 0):
    """The other hand takes the object: both arms move to a handover posture (the
    planner's dual-arm IK) with the new hand on the far end of the object, turned half a
    turn. Returns (q_handover, scene held by the other hand) or None when unreachable.
    Synthetic: no physics, the object simply follows the new hand afterwards."""
    from regrasp_common.core.kinematics import Kinematics
    new_arm = "right" if scene.holding_arm == "left" else "left"
    rm = scene.robot
    kin = Kinematics(rm)
    half = 0.5 * (scene.vertices.max(axis=0) - scene.vertices.min(axis=0))
    q0 = rm.configuration(names, q)
    for k, (axis, sign) in enumerate(((2, 1.0), (2, -1.0), (1, 1.0), (1, -1.0), (0, 1.0), (0, -1.0))):
        flip = from_rotvec_translation(np.pi * np.eye(3)[(axis + 1) % 3], np.zeros(3))
        shift = np.eye(4)
        shift[axis, 3] = sign * (half[axis] + 0.02)
        grasp = shift @ flip @ scene.hand_in_mesh
        grasps = {scene.holding_arm: scene.hand_in_mesh, new_arm: grasp}
        res = kin.handover_ik(grasps["left"], grasps["right"], np.zeros(3), q0,
                              target_center=rm.camera_pose(q0)[:3, 3] + np.array([0.35, 0.0, -0.3]),
                              seed=seed + k)
        if res.success:
            other = SyntheticScene.__new__(SyntheticScene)
            other.__dict__.update(scene.__dict__)
            other.holding_arm, other.hand_in_mesh = new_arm, grasp
            return np.asarray(res.q, float), other
    return None


def look_at(scene: SyntheticScene, q: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Head pan/tilt so the optical axis passes through point (base frame)."""
    rm = scene.robot
    q = np.array(q, float)
    it, ip = rm.q_index("head_1_joint"), rm.q_index("head_2_joint")
    for _ in range(30):
        T = rm.camera_pose(q)
        d = (point - T[:3, 3]) @ T[:3, :3]          # target in the optical frame
        ex, ey = np.arctan2(d[0], d[2]), np.arctan2(d[1], d[2])
        if abs(ex) < 1e-5 and abs(ey) < 1e-5:
            break
        q[it] = np.clip(q[it] + ey, rm.lower[it], rm.upper[it])
        q[ip] = np.clip(q[ip] - ex, rm.lower[ip], rm.upper[ip])
    return q


def wrist_views(scene: SyntheticScene, names, q: np.ndarray, n: int, seed: int = 0, amplitude: float = 0.35):
    """n configurations around q: the holding arm's wrist turned a little, the head
    looking at the object, the other arm retreated to its neutral posture (as after a
    handover) -- other sides of the object without a full view IK."""
    rng = np.random.default_rng(seed)
    rm = scene.robot
    wrist = [rm.q_index(f"arm_{scene.holding_arm}_{j}_joint") for j in (5, 6, 7)]
    other = "right" if scene.holding_arm == "left" else "left"
    out = []
    for _ in range(n):
        qq = np.array(q, float)
        for j in range(1, 8):
            qq[rm.q_index(f"arm_{other}_{j}_joint")] = 0.0
        for i in wrist:
            qq[i] = np.clip(qq[i] + rng.uniform(-amplitude, amplitude), rm.lower[i], rm.upper[i])
        center = scene.object_pose(names, qq)[:3, 3]
        out.append(look_at(scene, qq, center))
    return out
