"""MuJoCo model of TALOS (from the one URDF string) plus the held object.

The settings are the ones measured to make the gripper hold an object while the arm
moves (docs/architecture.md, "Simulation"): fixed base, legs and torso locked, gravity
compensation on the robot, gripper joint frictionloss 0, contacts with the object
only on the fingertip pads, timestep 2 ms with contact solref (0.004, 1).
"""
from __future__ import annotations

import dataclasses
import re

import mujoco
import numpy as np

from regrasp_common.core import robot as rd
from regrasp_sim.core.objects import ObjectModel

CAMERA_NAME = "head_rgbd"
OBJECT_BODY = "object"
# Geom groups: 0 robot collision, 1 robot visual, 2 object visual, 3 object collision,
# 4 visuals not drawn for the head camera (head shell: the camera looks through its visor).
RENDER_GROUPS = (1, 2)
HEAD_SHELL_BODIES = ("head_1_link", "head_2_link")
# Never in the head camera's view for any head pan/tilt (checked with segmentation
# renders over the head's range): not drawn, which saves a third of the triangles.
UNSEEN_BODY_PATTERN = re.compile(r"^(leg_.*|.*_sole_link|base_link|torso_[12]_link|imu_link)$")
# Contact bits: pads and object collide (1); robot links collide with each other (2).
PAD_BIT, ROBOT_BIT = 1, 2
FINGERTIP_PATTERN = re.compile(r"^gripper_(left|right)_fingertip_\d_link$")
# Each wrist's force and torque sensors (MuJoCo sensor names), at a site on the F/T link.
FT_SENSORS = {arm: (f"wrist_{arm}_ft_force", f"wrist_{arm}_ft_torque") for arm in rd.ARMS}
FT_SITE_GROUP = 5   # not drawn by any of our renders (site groups 0-2 are by default)


@dataclasses.dataclass
class PhysicsConfig:
    """Physics and actuation settings (defaults: the measured ones that hold an object)."""

    timestep: float = 0.002
    contact_solref: tuple[float, float] = (0.004, 1.0)
    friction: tuple[float, float, float] = (1.0, 0.01, 0.0001)
    arm_kp: float = 1500.0
    arm_damping_ratio: float = 1.0
    arm_armature: float = 0.1
    arm_damping: float = 2.0
    head_kp: float = 200.0
    gripper_kp: float = 10.0
    gripper_damping: float = 0.2
    gripper_armature: float = 0.005
    gripper_effort: float = 1.0       # N*m, the URDF effort limit
    cone: str = "elliptic"            # elliptic + impratio 10: no creeping slip in the pinch
    impratio: float = 10.0
    noslip_iterations: int = 3        # post-solve slip removal: ~40 % less slip while the arm moves
    camera_fovy_deg: float = 45.0      # vertical field of view of the head RGB-D camera
    max_render_size: tuple[int, int] = (1280, 960)


def _mujoco_urdf(urdf: str) -> str:
    """Keep visuals and every link frame (fusestatic off) so the camera and hand frames exist."""
    tag = ('<mujoco><compiler discardvisual="false" fusestatic="false" balanceinertia="true" '
           'strippath="false"/></mujoco>')
    out, n = re.subn(r"(<robot\b[^>]*>)", r"\1" + tag, urdf, count=1)
    if n != 1:
        raise ValueError("robot description has no <robot> element")
    return out


def build_spec(urdf: str, obj: ObjectModel | None, physics: PhysicsConfig,
               srdf: str | None = None) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_string(_mujoco_urdf(urdf))
    spec.modelname = "talos_regrasp"
    spec.option.timestep = physics.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = (mujoco.mjtCone.mjCONE_ELLIPTIC if physics.cone == "elliptic"
                        else mujoco.mjtCone.mjCONE_PYRAMIDAL)
    spec.option.impratio = physics.impratio
    spec.option.noslip_iterations = physics.noslip_iterations
    spec.visual.global_.offwidth, spec.visual.global_.offheight = physics.max_render_size
    spec.visual.quality.shadowsize = 0
    # No multisampling: a depth sensor does not antialias, and software GL renders twice as fast.
    spec.visual.quality.offsamples = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.visual.headlight.specular = [0.05, 0.05, 0.05]

    body_names = {b.name for b in spec.bodies}
    for body in spec.bodies:
        if body.name != "world":
            body.gravcomp = 1.0
    for g in spec.geoms:
        if g.group == 1 or g.contype == 0 and g.conaffinity == 0:   # visual
            g.contype = g.conaffinity = 0
            hidden = g.parent.name in HEAD_SHELL_BODIES or UNSEEN_BODY_PATTERN.match(g.parent.name)
            g.group = 4 if hidden else 1
            continue
        if FINGERTIP_PATTERN.match(g.parent.name):
            g.contype = g.conaffinity = PAD_BIT
            g.condim = 4
            g.solref = list(physics.contact_solref)
            g.friction = list(physics.friction)
        else:
            g.contype = g.conaffinity = ROBOT_BIT
        g.group = 0
    if srdf:
        for a, b in rd.disabled_collision_pairs(srdf):
            if a in body_names and b in body_names and a != b:
                spec.add_exclude(bodyname1=a, bodyname2=b)
    for arm in rd.ARMS:
        # The links of one gripper interleave as it closes (the real linkage never jams; its
        # convex hulls would): no contacts among them.
        links = sorted(n for n in body_names if n.startswith(f"gripper_{arm}_"))
        for i in range(len(links)):
            for k in range(i + 1, len(links)):
                spec.add_exclude(bodyname1=links[i], bodyname2=links[k])

    joints = {j.name: j for j in spec.joints}
    for arm in rd.ARMS:
        for name in rd.ARM_JOINTS[arm]:
            j = joints[name]
            j.frictionloss, j.armature, j.damping = 0.0, physics.arm_armature, [physics.arm_damping, 0, 0]
            _position_actuator(spec, name, physics.arm_kp, physics.arm_damping_ratio)
        g = joints[rd.GRIPPER_JOINT[arm]]
        g.frictionloss, g.armature, g.damping = 0.0, physics.gripper_armature, [physics.gripper_damping, 0, 0]
        act = _position_actuator(spec, rd.GRIPPER_JOINT[arm], physics.gripper_kp, -1)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-physics.gripper_effort, physics.gripper_effort]
    for name in rd.HEAD_JOINTS:
        j = joints[name]
        j.frictionloss, j.armature, j.damping = 0.0, 0.05, [1.0, 0, 0]
        _position_actuator(spec, name, physics.head_kp, 1.0)
    for j in spec.joints:   # mimic finger joints: passive, light
        if j.name.startswith("gripper_") and j.name not in rd.GRIPPER_JOINT.values():
            j.frictionloss = 0.0
            j.damping = [0.01, 0, 0]
            j.armature = 0.001

    for arm in rd.ARMS:
        # MuJoCo's force/torque sensor reads the interaction between the site's body and its
        # parent: here the F/T link against the arm's flange, the force the arm exerts on the
        # link and everything below it, in the link frame. Gravity compensation acts at the
        # joints, so the sensor still carries the hand's weight, as a real one does. Sensors
        # read the state only.
        site = spec.body(rd.WRIST_FT_FRAME[arm]).add_site(name=f"{rd.WRIST_FT_FRAME[arm]}_site",
                                                        group=FT_SITE_GROUP)
        for name, kind in zip(FT_SENSORS[arm], (mujoco.mjtSensor.mjSENS_FORCE, mujoco.mjtSensor.mjSENS_TORQUE)):
            spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site.name)

    optical = spec.body(rd.CAMERA_FRAME)
    # MuJoCo cameras look along -z with y up; the optical frame looks along +z with
    # y down: a half turn about x maps one onto the other.
    optical.add_camera(name=CAMERA_NAME, pos=[0, 0, 0], quat=[0, 1, 0, 0], fovy=physics.camera_fovy_deg)
    spec.worldbody.add_light(name="key", pos=[1.5, 0.5, 2.0], dir=[-0.6, -0.2, -0.75],
                             diffuse=[0.45, 0.45, 0.45], castshadow=False)
    if obj is not None:
        _add_object(spec, obj, physics)
    return spec


def _position_actuator(spec: mujoco.MjSpec, joint: str, kp: float, dampratio: float):
    act = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=kp, dampratio=dampratio) if dampratio > 0 else act.set_to_position(kp=kp)
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    return act


def palette_groups(colors: np.ndarray, faces: np.ndarray, levels: int = 6) -> dict[tuple, np.ndarray]:
    """Faces grouped by quantized color: MuJoCo has no vertex colors, so one visual geom
    per color (the face takes its majority vertex color)."""
    q = np.round(np.clip(colors, 0, 1) * (levels - 1)).astype(int)
    fq = q[faces]                                     # (M, 3, 3)
    same01 = np.all(fq[:, 0] == fq[:, 1], axis=1)
    face_col = np.where(same01[:, None], fq[:, 0], fq[:, 2])
    same12 = np.all(fq[:, 1] == fq[:, 2], axis=1)
    face_col = np.where(same12[:, None], fq[:, 1], face_col)
    keys, inv = np.unique(face_col, axis=0, return_inverse=True)
    inv = inv.ravel()
    # MuJoCo needs 4 vertices per mesh: a color on fewer (one stray triangle of a user
    # mesh) joins the nearest color that has enough.
    n_verts = np.array([len(np.unique(faces[inv == k])) for k in range(len(keys))])
    big = np.nonzero(n_verts >= 4)[0]
    if len(big):
        for k in np.nonzero(n_verts < 4)[0]:
            inv[inv == k] = big[np.argmin(np.linalg.norm(keys[big] - keys[k], axis=1))]
    groups = {}
    for k in np.unique(inv):
        fidx = np.nonzero(inv == k)[0]
        # the true mean color of those vertices (not the quantized one)
        mean = colors[faces[fidx]].reshape(-1, 3).mean(axis=0)
        groups[tuple(mean)] = fidx
    return groups


def _add_object(spec: mujoco.MjSpec, obj: ObjectModel, physics: PhysicsConfig) -> None:
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=[0.5, 0, 0.3])
    body.add_freejoint(name="object_freejoint")
    ext = np.maximum(obj.extents, 1e-3)
    body.explicitinertial = True
    body.mass = float(obj.mass)
    body.ipos = obj.center_of_mass.tolist()    # uniform density, not the box center
    body.inertia = (obj.mass / 12.0 * np.array([ext[1] ** 2 + ext[2] ** 2, ext[0] ** 2 + ext[2] ** 2,
                                                  ext[0] ** 2 + ext[1] ** 2])).tolist()
    for i, piece in enumerate(obj.convex_pieces):
        mesh = spec.add_mesh(name=f"object_piece_{i}", uservert=np.asarray(piece, float).ravel().tolist())
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_CONVEX
        g = body.add_geom(name=f"object_piece_{i}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name,
                          contype=PAD_BIT, conaffinity=PAD_BIT, group=3, condim=4,
                          solref=list(physics.contact_solref), friction=list(physics.friction),
                          rgba=[0.5, 0.5, 0.5, 1])
        g.density = 0.0
    for i, (col, fidx) in enumerate(palette_groups(obj.vertex_colors, obj.faces).items()):
        f = obj.faces[fidx]
        used, remap = np.unique(f, return_inverse=True)
        mesh = spec.add_mesh(name=f"object_visual_{i}", uservert=obj.vertices[used].ravel().tolist(),
                             userface=remap.reshape(-1, 3).ravel().astype(int).tolist())
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        g = body.add_geom(name=f"object_visual_{i}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name,
                          contype=0, conaffinity=0, group=2, rgba=[*col, 1.0])
        g.density = 0.0


def compile_model(urdf: str, obj: ObjectModel | None, physics: PhysicsConfig,
                  srdf: str | None = None) -> mujoco.MjModel:
    return build_spec(urdf, obj, physics, srdf).compile()
