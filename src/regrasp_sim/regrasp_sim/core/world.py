"""The simulated world: TALOS holding one object in front of its head RGB-D camera.

ROS-free.  `TalosWorld` owns the MuJoCo model and data and is NOT thread-safe by
itself: the node serializes every call with one lock.  All bad input raises
`SimError` (or `ObjectError`) before any state changes, so the simulation keeps
its previous state.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import math
import os
from typing import Callable, Sequence

import mujoco
import numpy as np

from regrasp_common.core import robot as rd
from regrasp_common.core.gripper import GripperModel
from regrasp_common.core.robot_model import RobotModel
from regrasp_common.core.transforms import (homogeneous, invert, matrix_to_quaternion, quaternion_to_matrix,
                                             rotation_angle)
from regrasp_sim.core import kinematics as kin
from regrasp_sim.core import limits
from regrasp_sim.core.model_builder import (CAMERA_NAME, FT_SENSORS, OBJECT_BODY, PAD_BIT, RENDER_GROUPS,
                                            PhysicsConfig, build_spec)
from regrasp_sim.core.objects import MAX_GRASP_WIDTH, ObjectError, ObjectModel, load_object  # noqa: F401 (re-export)
from regrasp_sim.core.sensors import JointEncoders, SensorConfig, corrupt_depth, corrupt_rgb, noisy_wrench
from regrasp_sim.core.trajectory import TrajectoryFollower, TrajectoryStatus, make_spline

# Joints published on /joint_states, in the planner's RobotModel order.
JOINT_NAMES = (list(rd.ARM_JOINTS["left"]) + [rd.GRIPPER_JOINT["left"]] + list(rd.ARM_JOINTS["right"])
               + [rd.GRIPPER_JOINT["right"]] + list(rd.HEAD_JOINTS))
TRAJECTORY_JOINTS = tuple(rd.ARM_JOINTS["left"] + rd.ARM_JOINTS["right"] + rd.HEAD_JOINTS)
# The window a reset grasp holds the object in (PadWindow) lies this far inside the
# fingertip pads of the gripper model (m): the object counts as between the pads only
# well inside their edges, and stays clear of the palm.
PAD_EDGE_INSET = 0.0025   # across the fingers, from the fingertips' sides
PAD_TOP_INSET = 0.004     # from the pads' palm-side end, fingers open
PAD_TIP_INSET = 0.003     # from the fingertips' far end, fingers closed
PALM_CLEARANCE = 0.001    # the palm's keep-out starts this far past the pads' palm-side end
GRASP_CENTER = np.array([0.0, 0.0, -0.125])   # between the pads, hand frame (mid-closure)
MIN_GRASP_WIDTH = 0.012   # thinner than this the pads cannot squeeze it reliably
# The reset puts the object's top between 4 mm and this far below the palm.
RESET_PALM_CLEARANCE = 0.024
# Where the hand presents the object: grasp center this far in front of the camera.
PRESENT_DISTANCE = 0.55
# The observer's default view (azimuth deg, elevation deg, distance m; render_observer):
# in front of the robot and to its left, from a little above, both hands and the head in view.
OBSERVER_VIEW = (200.0, -15.0, 1.2)
OBSERVER_BACKGROUND = (235, 235, 235)   # where nothing is in view (no skybox)


class SimError(ValueError):
    """Request the sim cannot honour (message names the problem); state is unchanged."""


@dataclasses.dataclass(frozen=True)
class PadWindow:
    """Where, in the hand frame (x across the fingers, y the closing axis, z against the
    approach), a reset grasp holds the object: the points the pads press on and the palm's
    keep-out. From the gripper model the planner uses (pad_window)."""

    half_x: float        # |x| of the points between the pads (m)
    z_range: tuple       # (deepest, shallowest) z of the points between the pads (m)
    palm_z: float        # no object point above this z ...
    palm_half: float     # ... within this |x| and |y| of the hand axis (m)

    def between_pads(self, p: np.ndarray) -> np.ndarray:
        """Mask of hand-frame points the pads press on."""
        return (np.abs(p[:, 0]) < self.half_x) & (p[:, 2] > self.z_range[0]) & (p[:, 2] < self.z_range[1])


def pad_window(gripper: GripperModel) -> PadWindow:
    """The reset's pad window inside the gripper model's fingertips (the PAD_*_INSET
    margins) and below its palm (PALM_CLEARANCE). Each bound is kept on the whole
    millimetre on the safe side (the window inward, the palm's keep-out outward), so that
    a micrometre change of a collision mesh moves no reset grasp."""
    ap = gripper.approach_axis
    if abs(ap[2] + 1.0) > 1e-6 or abs(abs(gripper.closing_axis[1]) - 1.0) > 1e-6:
        raise ValueError(f"gripper '{gripper.arm}': the sim's grasps need the fingers along -z and the "
                         f"closing axis along y of the hand frame (approach {ap}, closing {gripper.closing_axis})")
    # (side, across lo, across hi, depth lo, depth hi) per fingertip, depth along the approach.
    opened = gripper.fingertip_windows(gripper.max_width)
    closed = gripper.fingertip_windows(gripper.min_width)
    across = max(max(-w[1], w[2]) for w in opened)
    top = min(w[3] for w in opened)     # the pads' palm-side end, fingers open
    tip = max(w[4] for w in closed)     # the fingertips' far end, fingers closed
    palm = np.vstack([pc.vertices for pc in gripper.pieces(gripper.open_position) if pc.link == gripper.hand_frame])
    mm = 1000.0
    return PadWindow(half_x=math.floor((across - PAD_EDGE_INSET) * mm) / mm,
                     z_range=(-math.floor((tip - PAD_TIP_INSET) * mm) / mm,
                              -math.ceil((top + PAD_TOP_INSET) * mm) / mm),
                     palm_z=-math.ceil((top + PALM_CLEARANCE) * mm) / mm,
                     palm_half=math.ceil(float(np.abs(palm[:, :2]).max()) * mm) / mm)


@functools.lru_cache(maxsize=4)
def robot_pad_window(urdf: str | None = None) -> PadWindow:
    """The pad window of a robot's left gripper (the right one mirrors it), by URDF string
    (None: TALOS): the grasp model of TalosWorld's static methods."""
    return pad_window(GripperModel(RobotModel(urdf or rd.talos_urdf()), "left"))


@dataclasses.dataclass
class HeldGrasp:
    arm: str
    hand_in_object: np.ndarray   # 4x4, pose of gripper_<arm>_base_link in the object frame
    width: float                 # m, gap between the pads where the fingers closed on it


@dataclasses.dataclass
class CaptureResult:
    points: np.ndarray           # (N, 3) float32, camera optical frame
    colors: np.ndarray           # (N, 3) uint8
    camera_pose: np.ndarray      # 4x4 base_link <- rgbd_optical_frame, from measured joints
    joint_names: list[str]
    joint_positions: np.ndarray  # measured
    stamp: float                 # sim time (s)
    rgb: np.ndarray              # (H, W, 3) uint8 (noisy)
    depth: np.ndarray            # (H, W) float32 m, NaN where the sensor returns nothing
    K: np.ndarray                # 3x3 intrinsics


@dataclasses.dataclass
class GripperResult:
    measured_position: float
    stalled: bool
    settled: bool
    duration: float


class _OffscreenCamera:
    """One offscreen buffer; color and depth read back from a single render pass."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int):
        self.gl = mujoco.GLContext(width, height)
        self.gl.make_current()
        self.ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.ctx)
        self.scene = mujoco.MjvScene(model, maxgeom=2000)
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.camera.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA_NAME)
        self.option = mujoco.MjvOption()
        self.option.geomgroup[:] = 0
        for g in RENDER_GROUPS:
            self.option.geomgroup[g] = 1
        self.perturb = mujoco.MjvPerturb()
        self.rgb = np.empty((height, width, 3), np.uint8)
        self.zbuf = np.empty((height, width), np.float32)
        extent = model.stat.extent
        self.near = np.float32(model.vis.map.znear * extent)
        self.far = np.float32(model.vis.map.zfar * extent)

    def render(self, model: mujoco.MjModel, data: mujoco.MjData,
               camera: mujoco.MjvCamera | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Color and depth from the head camera, or from `camera` (an observer's)."""
        self.gl.make_current()
        mujoco.mjv_updateScene(model, data, self.option, self.perturb, camera or self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                     mujoco.mjtRndFlag.mjRND_SKYBOX):
            self.scene.flags[flag] = 0
        mujoco.mjr_render(self.rect, self.scene, self.ctx)
        mujoco.mjr_readPixels(self.rgb, self.zbuf, self.rect, self.ctx)
        # OpenGL rows start at the bottom; the window depth z in [0, 1] (1 = far plane) maps
        # back to distance along the optical axis as n f / (f - z (f - n)).
        n, f = float(self.near), float(self.far)
        depth = (n * f / (f - self.zbuf[::-1].astype(np.float64) * (f - n))).astype(np.float32)
        return self.rgb[::-1].copy(), depth

    def close(self):
        self.ctx.free()
        self.gl.free()


class _RenderThread:
    """All OpenGL work on one thread: an EGL context is current in one thread only."""

    def __init__(self):
        os.environ.setdefault("MUJOCO_GL", "egl")
        self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="mujoco_render")
        self._cameras: dict[tuple[int, int], _OffscreenCamera] = {}
        self._model = None

    def run(self, fn: Callable, *args):
        return self._pool.submit(fn, *args).result()

    def _close_all(self):
        for cam in self._cameras.values():
            cam.close()
        self._cameras.clear()

    def render(self, model, data, width: int, height: int,
               camera: mujoco.MjvCamera | None = None) -> tuple[np.ndarray, np.ndarray]:
        def work():
            if model is not self._model:
                self._close_all()
                self._model = model
            cam = self._cameras.get((width, height))
            if cam is None:
                cam = self._cameras[(width, height)] = _OffscreenCamera(model, width, height)
            return cam.render(model, data, camera)
        return self.run(work)

    def close(self):
        try:
            self.run(self._close_all)
        finally:
            self._pool.shutdown(wait=True)


@dataclasses.dataclass(frozen=True)
class HoldTest:
    """What the hold test did to the object in the hand."""

    outcome: str     # "held", "slipped" (moved past the limits, still in the hand), "fell", "failed"
    slip: float      # largest displacement in the hand (m)
    turn: float      # largest rotation in the hand (deg)
    why: str         # empty when held


class TalosWorld:
    """TALOS + head RGB-D camera + one free object; physics, sensors and actuation."""

    def __init__(self, urdf: str | None = None, physics: PhysicsConfig | None = None,
                 sensors: SensorConfig | None = None):
        self.urdf = urdf or rd.talos_urdf()
        self.srdf = rd.talos_srdf()
        # Where a reset grasp holds the object, from the same gripper model as the planner's.
        self.pad_window = robot_pad_window(urdf)
        if not self.pad_window.z_range[0] < GRASP_CENTER[2] < self.pad_window.z_range[1]:
            raise SimError(f"the grasp center {GRASP_CENTER} is not between the pads {self.pad_window}")
        self.physics = physics or PhysicsConfig()
        self.sensors = sensors or SensorConfig()
        self.encoders = JointEncoders(JOINT_NAMES, self.sensors)
        self.image_rng = np.random.default_rng(self.sensors.seed + 1)
        self.wrench_rng = np.random.default_rng(self.sensors.seed + 2)
        self._render = _RenderThread()
        self.obj: ObjectModel | None = None
        self.grasp: HeldGrasp | None = None
        self.follower: TrajectoryFollower | None = None
        self._gripper_target = {arm: rd.GRIPPER_OPEN for arm in rd.ARMS}
        # Grasp-failure injection (paper Fig. 7), off unless set_grasp_failure() is called.
        self.grasp_failure_rate = 0.0
        self._failure_rng = np.random.default_rng(0)
        self.injected_grasp_failures = 0
        self._install(build_spec(self.urdf, None, self.physics, self.srdf).compile())
        # What the gripper can hold, measured on this model (limits.check_object).
        self.limits = limits.measure(self.model, self.physics, palm_clearance=RESET_PALM_CLEARANCE)
        self._postures = self._presentation_postures()
        self._set_posture(self.data, self._rest_configuration(), open_grippers=True)
        mujoco.mj_forward(self.model, self.data)
        # Which side of the closing axis (hand y) the single finger is on, fingers open.
        self._single_on_neg = {}
        for arm in rd.ARMS:
            hand = self.frame_pose(rd.HAND_FRAME[arm])
            ys = [((self.data.geom_xpos[g] - hand[:3, 3]) @ hand[:3, 1], mujoco.mj_id2name(
                self.model, mujoco.mjtObj.mjOBJ_BODY, self.model.geom_bodyid[g]).endswith("_3_link"))
                for g in self.pad_geoms[arm]]
            self._single_on_neg[arm] = bool(np.mean([y for y, single in ys if single]) < 0)

    # -- model bookkeeping -------------------------------------------------------------
    def _install(self, model: mujoco.MjModel, data: mujoco.MjData | None = None) -> None:
        self.model = model
        self.data = data or mujoco.MjData(model)
        self.scratch = mujoco.MjData(model)   # kinematics from measured joints
        name = lambda t, n: mujoco.mj_name2id(model, t, n)
        self.jid = {n: name(mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES}
        self.qadr = {n: int(model.jnt_qposadr[j]) for n, j in self.jid.items()}
        self.dadr = {n: int(model.jnt_dofadr[j]) for n, j in self.jid.items()}
        self.act = {n: name(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in JOINT_NAMES}
        self.q_index = np.array([self.qadr[n] for n in JOINT_NAMES])
        self.d_index = np.array([self.dadr[n] for n in JOINT_NAMES])
        self.lower = np.array([model.jnt_range[self.jid[n]][0] for n in JOINT_NAMES])
        self.upper = np.array([model.jnt_range[self.jid[n]][1] for n in JOINT_NAMES])
        self.body = {f: name(mujoco.mjtObj.mjOBJ_BODY, f) for f in
                     [rd.CAMERA_FRAME, *rd.HAND_FRAME.values(), *rd.WRIST_FT_FRAME.values(), OBJECT_BODY]}
        self.camera_id = name(mujoco.mjtObj.mjOBJ_CAMERA, CAMERA_NAME)
        self.ft_adr = {arm: tuple(int(model.sensor_adr[name(mujoco.mjtObj.mjOBJ_SENSOR, s)]) for s in FT_SENSORS[arm])
                       for arm in rd.ARMS}
        self.object_body = self.body[OBJECT_BODY]
        # Mimic equalities: follower joint <- (leader, multiplier, offset), to place fingers kinematically.
        self.mimic = kin.mimic_equalities(model)
        self.pad_geoms = {arm: np.array([g for g in range(model.ngeom) if model.geom_group[g] == 0 and
                                         mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g])
                                         .startswith(f"gripper_{arm}_fingertip")]) for arm in rd.ARMS}
        self._slipping = set()   # a new model has every pad contact on
        # Hands whose next closing is a new grasp (they opened since they last closed):
        # only those closings can fail by injection.
        self._fresh_grasp = set(rd.ARMS)
        self.object_qadr = (int(model.jnt_qposadr[model.body_jntadr[self.object_body]])
                            if self.object_body >= 0 else None)
        self.object_dadr = (int(model.jnt_dofadr[model.body_jntadr[self.object_body]])
                            if self.object_body >= 0 else None)

    def close(self) -> None:
        self._render.close()

    # -- state access ------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    def true_positions(self, data: mujoco.MjData | None = None) -> np.ndarray:
        return (data or self.data).qpos[self.q_index].copy()

    def true_velocities(self) -> np.ndarray:
        return self.data.qvel[self.d_index].copy()

    def joint_efforts(self) -> np.ndarray:
        return np.array([self.data.actuator_force[self.act[n]] for n in JOINT_NAMES])

    def measured_positions(self) -> np.ndarray:
        return self.encoders.measure(self.true_positions())

    def measured_joint_state(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        """(names, measured positions, velocities, efforts) as a real robot reports them."""
        return list(JOINT_NAMES), self.measured_positions(), self.true_velocities(), self.joint_efforts()

    def wrist_wrenches(self, noise: bool = True) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """arm -> (force N, torque N*m) of its wrist F/T sensor, in the sensor link's frame
        (rd.WRIST_FT_FRAME): what the arm exerts on that link and everything below it, as
        the last physics step computed it. Still, the force points up and weighs the hand
        and what it holds."""
        out = {}
        for arm in rd.ARMS:
            fa, ta = self.ft_adr[arm]
            f, t = self.data.sensordata[fa:fa + 3], self.data.sensordata[ta:ta + 3]
            out[arm] = noisy_wrench(f, t, self.sensors, self.wrench_rng) if noise else (f.copy(), t.copy())
        return out

    def frame_pose(self, frame: str, positions: np.ndarray | None = None) -> np.ndarray:
        """4x4 pose of a robot frame in base_link, for the true or the given joint positions."""
        if positions is None:
            mujoco.mj_kinematics(self.model, self.data)
            return kin.body_pose(self.model, self.data, self.body[frame])
        s = self.scratch
        s.qpos[:] = self.data.qpos
        s.qpos[self.q_index] = positions
        self._apply_mimic(s)
        mujoco.mj_kinematics(self.model, s)
        return kin.body_pose(self.model, s, self.body[frame])

    def object_pose(self) -> np.ndarray:
        """Ground truth (evaluation only): object mesh frame in base_link."""
        if self.obj is None:
            raise SimError("no object loaded: call reset first")
        a = self.object_qadr
        return homogeneous(quaternion_to_matrix(self.data.qpos[a + 3:a + 7], scalar_first=True), self.data.qpos[a:a + 3])

    def gripper_position(self, arm: str) -> float:
        return float(self.data.qpos[self.qadr[rd.GRIPPER_JOINT[arm]]])

    def pad_gap(self, arm: str) -> float:
        """Gap (m) between the two sides' fingertip pads along the hand's closing axis (its
        y), from their collision meshes as they are now: the width the fingers hold."""
        hand = self.frame_pose(rd.HAND_FRAME[arm])
        y = hand[:3, 1]
        pos, neg = [], []
        for gid in self.pad_geoms[arm]:
            mid = self.model.geom_dataid[gid]
            if self.model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_MESH and mid >= 0:
                v = self.model.mesh_vert[self.model.mesh_vertadr[mid]:self.model.mesh_vertadr[mid]
                                         + self.model.mesh_vertnum[mid]]
            else:   # a primitive: its bounding box (exact for a box)
                v = np.array([[x, y_, z] for x in (-1, 1) for y_ in (-1, 1) for z in (-1, 1)]) \
                    * self.model.geom_size[gid]
            R = self.data.geom_xmat[gid].reshape(3, 3)
            along = (v @ R.T + self.data.geom_xpos[gid] - hand[:3, 3]) @ y
            # Sides by finger (the single one against the pair), not by where they are now:
            # fingers closed past each other give a negative gap, not a small positive one.
            single = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY,
                                       self.model.geom_bodyid[gid]).endswith("_3_link")
            (neg if single == self._single_on_neg[arm] else pos).append(along)
        if not pos or not neg:
            raise SimError(f"the {arm} gripper has no fingertip pads on both sides")
        return float(min(a.min() for a in pos) - max(a.max() for a in neg))

    def camera_intrinsics(self, width: int, height: int) -> np.ndarray:
        fy = 0.5 * height / math.tan(math.radians(self.model.cam_fovy[self.camera_id]) / 2)
        return np.array([[fy, 0, (width - 1) / 2], [0, fy, (height - 1) / 2], [0, 0, 1.0]])

    # -- posture helpers ---------------------------------------------------------------
    def _apply_mimic(self, data: mujoco.MjData) -> None:
        for follower, leader, mult, off in self.mimic:
            data.qpos[follower] = off + mult * data.qpos[leader]

    def _set_posture(self, data: mujoco.MjData, q: np.ndarray, open_grippers: bool = False) -> None:
        q = np.array(q, float)
        if open_grippers:
            for arm in rd.ARMS:
                q[JOINT_NAMES.index(rd.GRIPPER_JOINT[arm])] = rd.GRIPPER_OPEN
        data.qpos[self.q_index] = q
        data.qvel[:] = 0
        self._apply_mimic(data)
        for n, v in zip(JOINT_NAMES, q):
            data.ctrl[self.act[n]] = v

    def _rest_configuration(self) -> np.ndarray:
        """Arms lowered and slightly out to the side: clear of the body and of the view."""
        q = np.zeros(len(JOINT_NAMES))
        for arm, s in (("left", 1.0), ("right", -1.0)):
            j = rd.ARM_JOINTS[arm]
            q[JOINT_NAMES.index(j[1])] = s * 0.45
            q[JOINT_NAMES.index(j[3])] = -0.6
        return np.clip(q, self.lower, self.upper)

    def _presentation_postures(self) -> dict[str, np.ndarray]:
        """Per arm: the other arm at rest, this hand's grasp center PRESENT_DISTANCE in front
        of the camera with the head tilted down, fingers pointing toward the midline."""
        out, self.presentation_error = {}, {}
        data = mujoco.MjData(self.model)
        for arm, side in (("left", 1.0), ("right", -1.0)):
            q = self._rest_configuration()
            q[JOINT_NAMES.index(rd.HEAD_JOINTS[0])] = 0.45   # head_1 tilts (down > 0), head_2 pans
            self._set_posture(data, q)
            mujoco.mj_kinematics(self.model, data)
            cam = kin.body_pose(self.model, data, self.body[rd.CAMERA_FRAME])
            center = cam[:3, 3] + PRESENT_DISTANCE * cam[:3, 2] + np.array([0, side * 0.04, 0])
            z_h = np.array([-1.0, side, 0.0]) / math.sqrt(2)   # fingers (-z) forward and toward the midline
            y_h = np.array([0.0, 0.0, 1.0])                      # pads close vertically
            target = np.eye(4)
            target[:3, :3] = np.column_stack([np.cross(y_h, z_h), y_h, z_h])
            target[:3, 3] = center
            names = rd.ARM_JOINTS[arm]
            qadr = np.array([self.qadr[n] for n in names])
            dadr = np.array([self.dadr[n] for n in names])
            idx = [JOINT_NAMES.index(n) for n in names]
            best, best_q = np.inf, None
            rng = np.random.default_rng(3)
            for trial in range(8):   # restarts from fixed seeds: deterministic
                data.qpos[qadr] = (rng.uniform(self.lower[idx], self.upper[idx]) if trial
                                   else [side * -1.2, side * 2.0, -side * 1.0, -1.7, side * 0.9, side * 0.9, -0.3])
                err = kin.solve_body_pose(self.model, data, self.body[rd.HAND_FRAME[arm]], target, qadr, dadr,
                                          self.lower[idx], self.upper[idx], point=GRASP_CENTER, iters=300)
                if err < best:
                    best, best_q = err, data.qpos[qadr].copy()
                if best < 1e-4:
                    break
            q[idx] = best_q
            out[arm] = q
            self.presentation_error[arm] = best
        return out

    def presentation_configuration(self, arm: str) -> np.ndarray:
        return self._postures[arm].copy()

    # -- grasps ------------------------------------------------------------------------
    @staticmethod
    def grasp_width(surface: np.ndarray, hand_in_object: np.ndarray,
                    window: PadWindow | None = None) -> tuple[float, str]:
        """Object width between the pads for a grasp, or (nan, why it is infeasible).
        `window`: the gripper's pad window (default TALOS's, robot_pad_window)."""
        w = window or robot_pad_window()
        p = (surface - hand_in_object[:3, 3]) @ hand_in_object[:3, :3]   # object points in the hand frame
        in_pads = w.between_pads(p)
        if in_pads.sum() < 20:
            return math.nan, "the object is not between the fingertip pads"
        palm = (p[:, 2] > w.palm_z) & (np.abs(p[:, 0]) < w.palm_half) & (np.abs(p[:, 1]) < w.palm_half)
        if palm.any():
            return math.nan, "the object intersects the palm"
        y = p[in_pads, 1]
        width = float(y.max() - y.min())
        if width > MAX_GRASP_WIDTH:
            return math.nan, f"object width {width * 1000:.0f} mm between the pads > {MAX_GRASP_WIDTH * 1000:.0f} mm"
        if width < MIN_GRASP_WIDTH:
            return math.nan, f"object width {width * 1000:.0f} mm between the pads < {MIN_GRASP_WIDTH * 1000:.0f} mm"
        offset = abs(y.max() + y.min()) / 2
        if offset > 0.01:   # the pads close symmetrically: far off-center grasps shove the object
            return math.nan, f"the object is {offset * 1000:.0f} mm off the center between the pads"
        return width, ""

    @staticmethod
    def hold_margin(surface: np.ndarray, hand_in_object: np.ndarray, com: np.ndarray, mass: float,
                    pinch_force: float, friction: float, torsion: float = 0.0,
                    single_on_low: bool = True, window: PadWindow | None = None) -> float:
        """How many times over a grasp holds the object's weight (>= 1: it holds), from the
        contact patches the pads would press on.

        A two-sided pinch of `pinch_force` per side with sliding `friction` carries
        2 mu F; the weight also turns the object about the contact line (the closing axis
        through the patches) with the lever of its center of mass, which the patches resist
        with one friction contact per fingertip (where its patch is centered, the side's
        force shared) times its distance from the pivot, plus the contacts' torsional
        friction (`torsion`, m): a face under both fingers of the pair holds, an edge or a
        corner pivots out. `single_on_low`: the single finger is on the hand's -y side.
        `window`: the gripper's pad window (default TALOS's)."""
        p = (surface - hand_in_object[:3, 3]) @ hand_in_object[:3, :3]
        in_pads = (window or robot_pad_window()).between_pads(p)
        if in_pads.sum() < 20:
            return 0.0
        y = p[:, 1]
        band = 0.002   # points this close to the outermost ones touch the pad
        # One contact per fingertip, where its patch is centered, sharing its side's force:
        # the pair of fingers on one side (x < 0, x > 0), the single finger on the other.
        hi = in_pads & (y > y[in_pads].max() - band)
        lo = in_pads & (y < y[in_pads].min() + band)
        contacts = []   # (x, z, share of the pinch force)
        for sel, pair in ((hi, single_on_low), (lo, not single_on_low)):
            groups = [sel & (p[:, 0] < 0), sel & (p[:, 0] >= 0)] if pair else [sel]
            groups = [g for g in groups if g.any()]
            for g in groups:
                contacts.append((*p[g][:, [0, 2]].mean(axis=0), 1.0 / len(groups)))
        c = np.array([(x, z) for x, z, _ in contacts])
        share = np.array([f for _, _, f in contacts])
        c_hand = (np.asarray(com, float) - hand_in_object[:3, 3]) @ hand_in_object[:3, :3]
        # The object pivots about the closing axis through the contacts' center.
        pivot = (share[:, None] * c).sum(axis=0) / share.sum()
        lever = float(np.linalg.norm(c_hand[[0, 2]] - pivot))
        weight = max(mass, 1e-6) * limits.GRAVITY
        resist = pinch_force * float((share * (friction * np.linalg.norm(c - pivot, axis=1) + torsion)).sum())
        carry = 2.0 * friction * pinch_force / weight
        turn = resist / max(weight * lever, 1e-12)
        return float(min(carry, turn))

    @staticmethod
    def sample_grasp(obj: ObjectModel, surface: np.ndarray, rng: np.random.Generator,
                     tries: int = 4000, max_lever: float = 0.07, grip: tuple | None = None,
                     batch: int = 8, window: PadWindow | None = None) -> tuple[np.ndarray, float]:
        """A feasible grasp (hand pose in the object frame) drawn with rng.

        With `grip` = (pinch force N, friction, torsional friction m, single finger on -y):
        the best holding (hold_margin >= 1) of `batch` feasible ones, the closing axis a
        convex-hull face's normal drawn by its area backed by material, so that one pad
        lies flat on a face (a flat box is mostly pinched across its thin side, a bowl not
        across the opening of its rim); the fingers point along a random direction across
        it. Without grip: the first feasible grasp of any orientation. `window`: the
        gripper's pad window (default TALOS's, robot_pad_window)."""
        from scipy.spatial import ConvexHull, cKDTree
        from scipy.spatial.transform import Rotation
        com = obj.center_of_mass
        w = window or robot_pad_window()
        faces = grip is not None
        if faces:
            hull = ConvexHull(surface)
            tri = surface[hull.simplices]
            areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
            # Material under a face: points drawn on it lie near the surface (not over a
            # bowl's opening); fixed barycentric samples, no rng drawn.
            bary = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4], [2, 2, 1], [1, 2, 2], [2, 1, 2]], float)
            bary /= bary.sum(axis=1, keepdims=True)
            probes = np.einsum("kj,fjd->fkd", bary, tri).reshape(-1, 3)
            near = cKDTree(surface).query(probes)[0].reshape(len(tri), -1) < 0.004
            weight = areas * near.mean(axis=1)
            weight = weight if weight.sum() > 0 else areas
            normals = hull.equations[:, :3]
        best, found, weakest = None, 0, 0.0
        for _ in range(tries):
            if not faces:
                R = Rotation.random(random_state=rng.integers(2**31)).as_matrix()   # hand axes in object frame
            else:
                yv = -normals[rng.choice(len(normals), p=weight / weight.sum())]    # closing axis (object frame)
                e1 = np.cross(yv, [1.0, 0.0, 0.0] if abs(yv[0]) < 0.9 else [0.0, 1.0, 0.0])
                e1 /= np.linalg.norm(e1)
                th = rng.uniform(0.0, 2.0 * math.pi)
                zv = math.cos(th) * e1 + math.sin(th) * np.cross(yv, e1)       # fingers' direction
                R = np.column_stack([np.cross(yv, zv), yv, zv])                 # hand axes in object frame
            p = surface @ R                     # object points rotated into hand axes (origin = object center)
            # Slide along the finger width (x) to a random place on the object, approach (z)
            # so the object top sits just below the palm, and center between the pads (y).
            x0 = rng.uniform(p[:, 0].min() + 0.01, max(p[:, 0].max() - 0.01, p[:, 0].min() + 0.011))
            band = np.abs(p[:, 0] - x0) < w.half_x
            if band.sum() < 20:
                continue
            top = p[band, 2].max()
            z0 = top - (w.palm_z - 0.004 - rng.uniform(0.0, RESET_PALM_CLEARANCE - 0.004))
            sel = band & (p[:, 2] - z0 > w.z_range[0]) & (p[:, 2] - z0 < w.z_range[1])
            if sel.sum() < 20:
                continue
            y0 = 0.5 * (p[sel, 1].max() + p[sel, 1].min())
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = R @ np.array([x0, y0, z0])
            width, _ = TalosWorld.grasp_width(surface, T, w)
            # Object center (its center of mass) near the pads: small lever, steady hold.
            lever = np.linalg.norm(T[:3, :3].T @ (com - T[:3, 3]) - GRASP_CENTER)
            if not (np.isfinite(width) and lever < max_lever):
                continue
            if grip is None:
                return T, width
            margin = TalosWorld.hold_margin(surface, T, com, obj.mass, *grip, window=w)
            weakest = max(weakest, margin)
            if margin < 1.0:
                continue
            found += 1
            if best is None or margin > best[0]:
                best = (margin, T, width)
            if found >= batch:
                break
        if best is None and weakest > 0.0:
            raise SimError(f"no grasp on object '{obj.name}' holds its {obj.mass:.2f} kg in {tries} samples: the "
                           f"best carries {weakest:.2f} times its weight and turn (pinch {grip[0]:.1f} N, "
                           f"friction {grip[1]:.2f})")
        if best is None:
            raise SimError(f"no feasible grasp found on object '{obj.name}' in {tries} samples")
        return best[1], best[2]

    # -- reset -------------------------------------------------------------------------
    def reset(self, obj: str | ObjectModel, arm: str = "left", hand_in_object: np.ndarray | None = None,
              seed: int = 0, close_time: float = 0.5, settle_time: float = 0.4,
              max_attempts: int = 10) -> HeldGrasp:
        """Load an object, put it between the fingertips of `arm`, close and settle.

        Deterministic for a given seed.  Raises SimError/ObjectError without touching state."""
        if arm not in rd.ARMS:
            raise SimError(f"unknown arm '{arm}': use 'left' or 'right'")
        model_obj = load_object(obj) if isinstance(obj, str) else obj
        limits.check_object(model_obj, self.limits)
        rng = np.random.default_rng(seed)
        surface = model_obj.sample_surface(0.003, seed=seed)
        # Pads' squeeze, sliding and torsional friction: what a sampled grasp must hold with.
        grip = (self.limits.pinch_force, self.limits.friction, float(self.physics.friction[1]),
                self._single_on_neg[arm])
        if hand_in_object is None:   # first as a person would hand it over: any orientation
            G, width = self.sample_grasp(model_obj, surface, rng, window=self.pad_window)
        else:
            G = np.asarray(hand_in_object, float)
            if G.shape != (4, 4) or not np.all(np.isfinite(G)):
                raise SimError("initial grasp pose is not a finite 4x4 transform")
            if not np.allclose(G[:3, :3] @ G[:3, :3].T, np.eye(3), atol=1e-4):
                raise SimError("initial grasp pose has a non-orthonormal rotation (check the quaternion)")
            width, why = self.grasp_width(surface, G, self.pad_window)
            if not np.isfinite(width):
                raise SimError(f"initial grasp is infeasible for object '{model_obj.name}': {why}")
        try:
            model = build_spec(self.urdf, model_obj, self.physics, self.srdf).compile()
        except Exception as exc:  # MuJoCo reports mesh problems as generic errors
            raise SimError(f"object '{model_obj.name}' cannot be simulated: {exc}") from None
        old = (self.model, self.data, self.scratch, self.obj, self.grasp, self.follower,
               dict(self._gripper_target))
        try:
            self._install(model)
            self.follower = None
            self.obj = model_obj
            why = ""
            for attempt in range(1 if hand_in_object is not None else 2 * max_attempts):
                if attempt:   # the seeded sequence of candidates continues: still deterministic
                    # First any orientation, as a person handing it over would (a thin wall:
                    # a bowl is held across it, where the pinch model's flat patch does not
                    # apply); when none of those holds, pads flat on a hull face, held by the
                    # pinch (hold_margin: a flat box across its thin side). The hold test
                    # judges both.
                    G, width = self.sample_grasp(model_obj, surface, rng,
                                                 grip=grip if attempt >= max_attempts else None,
                                                 window=self.pad_window)
                self.data = mujoco.MjData(model)
                self.data.time = old[1].time   # sim time (/clock) never runs backwards
                ok, why = self._place_and_close(model_obj, arm, G, close_time, settle_time)
                if ok and hand_in_object is None:
                    # The grasp reset reports must itself be a valid given grasp (the object
                    # may have settled towards the palm) ...
                    settled = invert(self.object_pose()) @ self.frame_pose(rd.HAND_FRAME[arm])
                    probe = settled.copy()   # 2 mm of clearance to the palm, whatever the sampling
                    probe[:3, 3] -= 0.002 * settled[:3, 2]
                    width_ok, why_not = self.grasp_width(surface, probe, self.pad_window)
                    if not np.isfinite(width_ok):
                        ok, why = False, f"settled grasp infeasible: {why_not}"
                if ok and hand_in_object is None:
                    # ... and, as a person handing the robot an object would not leave it
                    # wobbling, survive arm motion like the views'.
                    ok, why = self._hold_test(arm)
                if ok:
                    break
            else:
                raise SimError(f"object '{model_obj.name}' slipped out of the {arm} hand during reset "
                               f"({why}); try another grasp or seed")
            T_hand = self.frame_pose(rd.HAND_FRAME[arm])   # kinematics of the current qpos
            # The width where the fingers stopped, not the sampled pose's extent between the
            # pads: the object settles, and a curved or tilted one spans more of the pads'
            # length than their gap (the mug's body and handle 84.5 mm, the pads 78 mm apart).
            width = self.pad_gap(arm)
            if not 0.0 < width <= self.limits.max_opening:   # _place_and_close checked it: a bug
                raise SimError(f"internal error: reset would report a {width * 1000:.1f} mm grasp width "
                               f"(the pads open {self.limits.max_opening * 1000:.0f} mm)")
            self.grasp = HeldGrasp(arm, invert(self.object_pose()) @ T_hand, width)
            self._fresh_grasp = set(rd.ARMS) - {arm}
            self.encoders.reseed(seed)
            self.image_rng = np.random.default_rng(seed + 1)
            self.wrench_rng = np.random.default_rng(seed + 2)
            previous = old[5]
            if previous is not None and previous.status == TrajectoryStatus.RUNNING:
                previous.finish(TrajectoryStatus.PREEMPTED, self.time, "preempted by a sim reset")
        except Exception:
            (self.model, self.data, self.scratch, self.obj, self.grasp, self.follower,
             self._gripper_target) = old
            self._install(self.model, self.data)
            raise
        return self.grasp

    def _place_and_close(self, obj: ObjectModel, arm: str, G: np.ndarray, close_time: float,
                         settle_time: float) -> tuple[bool, str]:
        q = self._postures[arm].copy()
        self._set_posture(self.data, q, open_grippers=True)
        mujoco.mj_kinematics(self.model, self.data)
        T_hand = kin.body_pose(self.model, self.data, self.body[rd.HAND_FRAME[arm]])
        T_obj = T_hand @ invert(G)
        ih = [JOINT_NAMES.index(n) for n in rd.HEAD_JOINTS]
        q[ih] = self._look_at(q, T_obj[:3, 3])
        self._set_posture(self.data, q, open_grippers=True)
        a = self.object_qadr
        placed = np.concatenate([T_obj[:3, 3], matrix_to_quaternion(T_obj, scalar_first=True)])
        self.data.qpos[a:a + 7] = placed
        mujoco.mj_forward(self.model, self.data)
        self._gripper_target = {a_: rd.GRIPPER_OPEN for a_ in rd.ARMS}
        for a_ in rd.ARMS:
            self.command_gripper(a_, rd.GRIPPER_OPEN)
        self.command_gripper(arm, rd.GRIPPER_CLOSED)
        # The object floats where it was put while the fingers close on it ...
        for _ in range(int(close_time / self.model.opt.timestep)):
            self.data.qpos[a:a + 7] = placed
            self.data.qvel[self.object_dadr:self.object_dadr + 6] = 0
            mujoco.mj_step(self.model, self.data)
        # ... then gravity takes over and the grasp must hold it.
        self.step_for(settle_time)
        moved = float(np.linalg.norm(self.object_pose()[:3, 3] - T_obj[:3, 3]))
        if not self.object_in_hand(arm):
            return False, f"no pad contact on both sides after settling, moved {moved * 1000:.0f} mm"
        # Pads touching on both sides can still have closed past each other (on a rim, a
        # wall, or nothing): a held width must be a width the pads can be apart.
        # (A sheet-metal wall pinched between them keeps them about a millimeter apart.)
        gap = self.pad_gap(arm)
        if not 0.0 < gap <= self.limits.max_opening:
            return False, (f"the pads stopped {gap * 1000:.1f} mm apart, outside the "
                           f"0..{self.limits.max_opening * 1000:.0f} mm a held object can keep them")
        if moved > 0.015:
            return False, f"moved {moved * 1000:.0f} mm while settling"
        return True, ""

    # rad, arm joints 1..7: the wrist turns far, so gravity pulls the object along new
    # directions in the hand, as on a view tour.
    HOLD_TEST_SWING = np.array([0.3, 0.25, 0.4, 0.3, 1.2, 0.6, 1.5])

    # The hold test also turns gravity through every direction in the hand (_gravity_sweep).
    hold_sweep = True

    def _hold_test(self, arm: str, duration: float = 3.0, max_slip: float = 0.003,
                   max_turn_deg: float = 3.0) -> tuple[bool, str]:
        t = self.hold_test(arm, duration, max_slip, max_turn_deg)
        return t.outcome == "held", t.why

    def hold_test(self, arm: str, duration: float = 3.0, max_slip: float = 0.003,
                  max_turn_deg: float = 3.0) -> "HoldTest":
        """Swing the holding arm out and back (about 0.5-0.8 rad/s per joint, as the
        executive's view tours), then turn gravity through every direction in the hand with
        the arm still, and measure how far the object moved in the hand. The state is put
        back afterwards (sim time excepted)."""
        names = list(rd.ARM_JOINTS[arm])
        idx = [JOINT_NAMES.index(n) for n in names]
        q0 = self.true_positions()[idx]
        lo, hi = self.lower[idx], self.upper[idx]
        out = np.clip(q0 + self.HOLD_TEST_SWING, lo, hi)
        out = np.where(np.abs(out - q0) < 0.05, np.clip(q0 - self.HOLD_TEST_SWING, lo, hi), out)
        hand = rd.HAND_FRAME[arm]
        before = invert(self.frame_pose(hand)) @ self.object_pose()
        # The test only probes the grasp: afterwards the state is put back as it was
        # (sim time excepted), so the grasp returned by reset is the one placed.
        saved = [a.copy() for a in (self.data.qpos, self.data.qvel, self.data.act, self.data.ctrl,
                                    self.data.qacc_warmstart)]
        f = self.run_trajectory(names, [duration / 2, duration], [out.tolist(), q0.tolist()],
                                abort_on_collision=False)
        self.step_for(0.2)
        after = invert(self.frame_pose(hand)) @ self.object_pose()
        delta = invert(before) @ after
        slip = float(np.linalg.norm(after[:3, 3] - before[:3, 3]))
        turn = math.degrees(rotation_angle(delta))
        held = self.object_in_hand(arm)
        if held and slip <= max_slip and turn <= max_turn_deg and self.hold_sweep:
            # The swing meets gravity from a few directions only: bowl seed 0's grasp passed
            # it (0.6 mm) and pivoted 44 deg at the fourth view of its tour; the sweep
            # reproduces that (37 mm / 44 deg).
            s2, t2, held = self._gravity_sweep(arm)
            slip, turn = max(slip, s2), max(turn, t2)
        for dst, src in zip((self.data.qpos, self.data.qvel, self.data.act, self.data.ctrl,
                             self.data.qacc_warmstart), saved):
            dst[:] = src
        self.follower = None
        mujoco.mj_forward(self.model, self.data)
        if f.status != TrajectoryStatus.SUCCESSFUL:
            return HoldTest("failed", slip, turn, f"hold test motion failed: {f.message}")
        if not held:
            return HoldTest("fell", slip, turn, f"fell out of the hand during the hold test "
                                                f"(moved {slip * 1000:.1f} mm / {turn:.1f} deg)")
        if slip > max_slip or turn > max_turn_deg:
            return HoldTest("slipped", slip, turn, f"moved {slip * 1000:.1f} mm / {turn:.1f} deg in the hand "
                                                   f"during the hold test")
        return HoldTest("held", slip, turn, "")

    # Gravity directions (world frame) the sweep turns through: two great circles through
    # "down", so the object's weight pulls along every axis of the hand in turn.
    GRAVITY_SWEEP = ((0, 0, -1), (1, 0, 0), (0, 0, 1), (-1, 0, 0), (0, 0, -1),
                     (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, -1))

    def _gravity_sweep(self, arm: str, rate: float = 1.0, settle: float = 0.3) -> tuple[float, float, bool]:
        """Turn gravity (rad/s `rate`) through GRAVITY_SWEEP with the arm still: the hand
        meets the object's weight from every side, as in the views of a tour, without the
        arm having to reach those orientations. Returns (largest slip m, largest turn deg,
        held) of the object in the hand; the caller restores the state."""
        hand = rd.HAND_FRAME[arm]
        g0 = self.model.opt.gravity.copy()
        mag = float(np.linalg.norm(g0))
        before = invert(self.frame_pose(hand)) @ self.object_pose()
        dt = self.model.opt.timestep
        worst_slip, worst_turn, held = 0.0, 0.0, True
        try:
            dirs = [np.asarray(d, float) for d in self.GRAVITY_SWEEP]
            for a, b in zip(dirs[:-1], dirs[1:]):
                ang = float(np.arccos(np.clip(a @ b, -1.0, 1.0)))
                n = max(int(round(ang / rate / dt)), 1)
                for k in range(1, n + 1):
                    t = k / n
                    d = (np.sin((1 - t) * ang) * a + np.sin(t * ang) * b) / np.sin(ang)
                    self.model.opt.gravity[:] = mag * d
                    mujoco.mj_step(self.model, self.data)
                after = invert(self.frame_pose(hand)) @ self.object_pose()
                delta = invert(before) @ after
                worst_slip = max(worst_slip, float(np.linalg.norm(after[:3, 3] - before[:3, 3])))
                worst_turn = max(worst_turn, math.degrees(rotation_angle(delta)))
                held = held and self.object_in_hand(arm)
            self.step_for(settle)
        finally:
            self.model.opt.gravity[:] = g0
        return worst_slip, worst_turn, held

    def look_at_angles(self, point: np.ndarray) -> tuple[float, float]:
        """Head (head_1, head_2) angles that aim the optical axis at a base_link point."""
        return self._look_at(self.true_positions(), np.asarray(point, float))

    def _look_at(self, q: np.ndarray, point: np.ndarray) -> tuple[float, float]:
        """Head pan/tilt so the optical axis passes through point (a few Newton steps)."""
        data = self.scratch
        iq = [JOINT_NAMES.index(n) for n in rd.HEAD_JOINTS]
        h = q[iq].astype(float)
        for _ in range(20):
            qq = q.copy()
            qq[iq] = h
            data.qpos[self.q_index] = qq
            mujoco.mj_kinematics(self.model, data)
            T = kin.body_pose(self.model, data, self.body[rd.CAMERA_FRAME])
            d = (point - T[:3, 3]) @ T[:3, :3]     # target in the optical frame
            ex, ey = math.atan2(d[0], d[2]), math.atan2(d[1], d[2])
            if abs(ex) < 1e-4 and abs(ey) < 1e-4:
                break
            h = h + np.array([ey, -ex])   # tilt (y-axis joint) fixes the vertical error, pan the horizontal
            h = np.clip(h, self.lower[iq], self.upper[iq])
        return float(h[0]), float(h[1])

    # -- physics -----------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance the physics n steps, driving an active trajectory."""
        for _ in range(n):
            f = self.follower
            if f is not None and f.status == TrajectoryStatus.RUNNING:
                self._drive(f)
            mujoco.mj_step(self.model, self.data)

    def step_for(self, seconds: float) -> None:
        self.step(max(int(round(seconds / self.model.opt.timestep)), 1))

    @property
    def busy(self) -> bool:
        """True while something moves on command (the node then runs as fast as it can)."""
        f = self.follower
        return f is not None and f.status == TrajectoryStatus.RUNNING

    def robot_collisions(self) -> list[tuple[str, str]]:
        """Robot-robot contacts (the held object's contacts excluded)."""
        out = []
        ob = self.object_body
        for c in self.data.contact[:self.data.ncon]:
            b1, b2 = self.model.geom_bodyid[c.geom1], self.model.geom_bodyid[c.geom2]
            if b1 != ob and b2 != ob and c.dist < 0:
                out.append((mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, b1),
                            mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, b2)))
        return out

    def object_in_hand(self, arm: str) -> bool:
        """True when at least one fingertip pad on each side touches the object."""
        if self.obj is None:
            return False
        pads = set(self.pad_geoms[arm].tolist())
        sides = set()
        for c in self.data.contact[:self.data.ncon]:
            for g, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if g in pads and self.model.geom_bodyid[other] == self.object_body:
                    name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, self.model.geom_bodyid[g])
                    sides.add("single" if name.endswith("_3_link") else "double")
        return len(sides) == 2

    # -- trajectories ------------------------------------------------------------------
    def start_trajectory(self, names: Sequence[str], times: Sequence[float],
                         positions: Sequence[Sequence[float]], velocities=None, timeout: float = 1.0,
                         abort_on_collision: bool = True) -> TrajectoryFollower:
        """Validate and start following a trajectory (raises TrajectoryError, nothing changes)."""
        idx = [JOINT_NAMES.index(n) if n in JOINT_NAMES else 0 for n in names]
        start = self.true_positions()[idx]
        spline = make_spline(names, times, positions, velocities, start, TRAJECTORY_JOINTS,
                             self.lower[idx], self.upper[idx])
        if self.follower is not None and self.follower.status == TrajectoryStatus.RUNNING:
            self.follower.finish(TrajectoryStatus.PREEMPTED, self.time, "preempted by a new trajectory")
        f = TrajectoryFollower(list(names), spline, self.time, max(float(timeout), 0.0), bool(abort_on_collision))
        f.index = np.array([JOINT_NAMES.index(n) for n in names])
        f.act = np.array([self.act[n] for n in names])
        # Position actuators: biasprm = (0, -kp, -kv).
        f.kv_over_kp = np.array([self.model.actuator_biasprm[a][2] / self.model.actuator_biasprm[a][1]
                                 for a in f.act])
        self.follower = f
        return f

    def _drive(self, f: TrajectoryFollower) -> None:
        now = self.time
        t = now - f.start_time
        q_ref, qd_ref = f.spline(t)
        # Position actuator force = kp (ctrl - q) - kv qd: shifting ctrl by (kv/kp) qd_ref
        # gives kp (q_ref - q) + kv (qd_ref - qd), velocity feed-forward with implicit damping.
        self.data.ctrl[f.act] = q_ref + f.kv_over_kp * qd_ref
        q = self.data.qpos[self.q_index[f.index]]
        f.tracking_error = float(np.max(np.abs(q_ref - q)))
        f.max_tracking_error = max(f.max_tracking_error, f.tracking_error)
        if f.abort_on_collision and self.data.ncon:
            hits = self.robot_collisions()
            if hits:
                self.data.ctrl[f.act] = q          # stop where we are
                f.finish(TrajectoryStatus.COLLISION, now, f"collision between {hits[0][0]} and {hits[0][1]}")
                return
        if t >= f.duration:
            if f.tracking_error < f.goal_tolerance:
                f.finish(TrajectoryStatus.SUCCESSFUL, now)
            elif t > f.duration + f.timeout:
                f.finish(TrajectoryStatus.TIMEOUT, now,
                         f"goal not reached {f.timeout:.2f} s after the trajectory end "
                         f"(tracking error {f.tracking_error:.3f} rad)")

    def cancel_trajectory(self) -> None:
        f = self.follower
        if f is not None and f.status == TrajectoryStatus.RUNNING:
            self.data.ctrl[f.act] = self.data.qpos[self.q_index[f.index]]
            f.finish(TrajectoryStatus.PREEMPTED, self.time, "canceled")

    def run_trajectory(self, names, times, positions, velocities=None, timeout: float = 1.0,
                       abort_on_collision: bool = True,
                       on_step: Callable[[TrajectoryFollower], None] | None = None) -> TrajectoryFollower:
        """Blocking form for scripts and tests."""
        f = self.start_trajectory(names, times, positions, velocities, timeout, abort_on_collision)
        while f.status == TrajectoryStatus.RUNNING:
            self.step(10)
            if on_step:
                on_step(f)
        return f

    # -- gripper -----------------------------------------------------------------------
    def command_gripper(self, arm: str, target: float, effort: float | None = None) -> None:
        if arm not in rd.ARMS:
            raise SimError(f"unknown arm '{arm}': use 'left' or 'right'")
        if not np.isfinite(target):
            raise SimError("gripper target is not a finite number")
        lo, hi = sorted((rd.GRIPPER_OPEN, rd.GRIPPER_CLOSED))
        if target < lo - 1e-3 or target > hi + 1e-3:
            raise SimError(f"gripper target {target:.3f} rad outside [{lo:.3f}, {hi:.3f}]")
        effort = self.physics.gripper_effort if effort is None or effort <= 0 else float(effort)
        if not np.isfinite(effort):
            raise SimError("gripper effort is not a finite number")
        # The motor cannot exceed the URDF effort limit (MuJoCo clamps it at the joint).
        joint = self.jid[rd.GRIPPER_JOINT[arm]]
        if self.model.jnt_actfrclimited[joint]:
            effort = min(effort, float(self.model.jnt_actfrcrange[joint][1]))
        a = self.act[rd.GRIPPER_JOINT[arm]]
        self.model.actuator_forcerange[a] = [-effort, effort]
        self.data.ctrl[a] = target
        self._gripper_target[arm] = float(target)

    def gripper_stalled(self, arm: str, tolerance: float = 0.05) -> bool:
        return abs(self.gripper_position(arm) - self._gripper_target[arm]) > tolerance

    def set_grasp_failure(self, rate: float, seed: int = 0) -> None:
        """Make a fraction `rate` of handover closings fail, seeded.

        In a failed closing the receiving fingertips slide off the object (their contacts
        are off until that gripper opens again), so the fingers close fully on nothing —
        the failure the executive must detect from the finger position (paper Fig. 7)."""
        if not 0.0 <= rate <= 1.0:
            raise SimError(f"grasp failure rate {rate} outside [0, 1]")
        self.grasp_failure_rate = float(rate)
        self._failure_rng = np.random.default_rng(seed)

    def _set_pad_contacts(self, arm: str, enabled: bool) -> None:
        for gid in self.pad_geoms[arm]:
            bits = PAD_BIT if enabled else 0
            self.model.geom_contype[gid] = self.model.geom_conaffinity[gid] = bits
        (self._slipping.discard if enabled else self._slipping.add)(arm)

    def run_gripper(self, arm: str, target: float, effort: float | None = None, timeout: float = 2.0,
                    step_hook: Callable[[], None] | None = None) -> GripperResult:
        """Command the gripper and step until the fingers stop (or timeout, sim time)."""
        self.command_gripper(arm, target, effort)   # validates; the fingers move on the next step
        current = self.gripper_position(arm)
        closing, opening = target < current - 0.05, target > current + 0.05
        other = "right" if arm == "left" else "left"
        # Only a new grasp can fail: a hand closing onto the object the other hand holds,
        # with no closing since it last opened. Re-tightening a grasp (the executive's
        # hold checks and release probe) cannot make it vanish, even when only one side's
        # pads touch.
        fresh = arm in self._fresh_grasp
        if closing:
            self._fresh_grasp.discard(arm)
        if (closing and fresh and self.grasp_failure_rate > 0 and self.obj is not None
                and arm not in self._slipping and self.object_in_hand(other) and not self.object_in_hand(arm)
                and self._failure_rng.random() < self.grasp_failure_rate):
            self._set_pad_contacts(arm, False)
            self.injected_grasp_failures += 1
        j = self.dadr[rd.GRIPPER_JOINT[arm]]
        t0, still = self.time, 0.0
        settled = False
        while self.time - t0 < timeout:
            self.step(10)
            if step_hook:
                step_hook()
            moving = abs(self.data.qvel[j]) > 0.02
            still = 0.0 if moving else still + 10 * self.model.opt.timestep
            if still >= 0.1 and self.time - t0 > 0.1:
                settled = True
                break
        if opening:
            self._fresh_grasp.add(arm)
            if arm in self._slipping:
                self._set_pad_contacts(arm, True)   # fingers are clear of the object again
        measured = float(self.encoders.measure(self.true_positions())[JOINT_NAMES.index(rd.GRIPPER_JOINT[arm])])
        return GripperResult(measured, self.gripper_stalled(arm), settled, self.time - t0)

    # -- camera ------------------------------------------------------------------------
    def render(self, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free RGB (uint8) and depth (m, inf = nothing) of the head camera."""
        if width < 8 or height < 8 or width > self.model.vis.global_.offwidth \
                or height > self.model.vis.global_.offheight:
            raise SimError(f"render size {width}x{height} outside 8x8..{self.model.vis.global_.offwidth}x"
                           f"{self.model.vis.global_.offheight}")
        mujoco.mj_forward(self.model, self.data)   # cameras follow the joints only after mj_forward
        rgb, depth = self._render.render(self.model, self.data, width, height)
        far = self.model.vis.map.zfar * self.model.stat.extent
        depth = depth.astype(np.float32)
        depth[depth >= 0.99 * far] = np.inf
        return rgb, depth

    def render_observer(self, width: int = 640, height: int = 480, azimuth: float = OBSERVER_VIEW[0],
                        elevation: float = OBSERVER_VIEW[1], distance: float = OBSERVER_VIEW[2]) -> np.ndarray:
        """Noise-free color picture (uint8, H x W x 3) of the robot and what it holds, from an
        observer's free camera:
        `azimuth` and `elevation` (deg) in MuJoCo's free-camera convention in base_link
        (azimuth 180 = in front of the robot looking back at it, elevation < 0 = from above),
        `distance` (m) from the aim point. For people (session reports), never for perception."""
        for name, v in (("azimuth", azimuth), ("elevation", elevation), ("distance", distance)):
            if not math.isfinite(v):
                raise SimError(f"observer {name} is not a finite number")
        if not -90.0 < elevation < 90.0 or distance <= 0.0:
            raise SimError(f"observer elevation {elevation:g} deg must be in (-90, 90) and distance "
                           f"{distance:g} m positive")
        if width < 8 or height < 8 or width > self.model.vis.global_.offwidth \
                or height > self.model.vis.global_.offheight:
            raise SimError(f"render size {width}x{height} outside 8x8..{self.model.vis.global_.offwidth}x"
                           f"{self.model.vis.global_.offheight}")
        mujoco.mj_forward(self.model, self.data)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        # Aimed at the middle of the hands, the head camera and the object: all of them in view.
        aim = [self.frame_pose(f)[:3, 3] for f in (rd.CAMERA_FRAME, *rd.HAND_FRAME.values())]
        if self.obj is not None:
            aim.append(self.object_pose()[:3, 3])
        cam.lookat[:] = np.mean(aim, axis=0)
        cam.azimuth, cam.elevation, cam.distance = float(azimuth), float(elevation), float(distance)
        rgb, depth = self._render.render(self.model, self.data, width, height, cam)
        rgb[depth >= 0.99 * self.model.vis.map.zfar * self.model.stat.extent] = OBSERVER_BACKGROUND
        return rgb

    def capture(self, max_range: float | None = None, width: int | None = None,
                height: int | None = None, noise: bool = True) -> CaptureResult:
        """One synchronized RGB-D view: colored cloud in the optical frame, the camera pose from
        the MEASURED joints, and those measured joints."""
        width = width or self.sensors.width
        height = height or self.sensors.height
        max_range = self.sensors.max_range if max_range is None or max_range <= 0 else float(max_range)
        rgb, depth = self.render(width, height)
        K = self.camera_intrinsics(width, height)
        valid = np.isfinite(depth) & (depth > 0)
        if noise:
            z, ok = corrupt_depth(np.where(valid, depth, 0.0), K, self.sensors, self.image_rng, valid)
            rgb = corrupt_rgb(rgb, self.sensors, self.image_rng)
        else:
            z, ok = depth, valid
        ok &= (z > 0) & (z <= max_range) & np.isfinite(z)
        v, u = np.nonzero(ok)
        zz = z[v, u]
        pts = np.stack([(u - K[0, 2]) * zz / K[0, 0], (v - K[1, 2]) * zz / K[1, 1], zz], axis=1)
        measured = self.measured_positions()
        cam = self.frame_pose(rd.CAMERA_FRAME, measured)
        depth_out = np.where(ok, z, np.nan).astype(np.float32)
        return CaptureResult(pts.astype(np.float32), rgb[v, u], cam, list(JOINT_NAMES), measured, self.time,
                             rgb, depth_out, K)
