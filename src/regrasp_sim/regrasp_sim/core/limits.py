"""Which objects the robot can model: limits measured on the robot's own model.

Every number here comes from the MuJoCo model compiled from the one TALOS URDF (the
fingertip collision meshes, the gripper joint's range and effort limit) and from the
sim's physics settings (pad friction); nothing is retyped. `check_object` refuses an
object before anything moves, naming what was measured on it and the limit:

- too large for the gripper: its narrowest width exceeds the usable pad opening;
- too small for two hands side by side: the holding hand's fingers cover the object
  from its top (as the reset grasps it, just below the palm) to the fingertips, and the
  taking hand's fingertips reach past its own contact line; a smaller object leaves no
  room for the second contact line outside the first hand;
- too heavy or too slippery: a two-sided pinch holds a weight up to 2 mu F, with F the
  pads' squeeze at the gripper's effort limit (virtual work: F = tau / |d gap / d q|);
- too large for the view: the bounding-box diagonal against the paper's 0.31 m (looser
  than the camera's field of view at the closest view, which is reported too).
"""
from __future__ import annotations

import dataclasses
import functools
import math

import mujoco
import numpy as np

from regrasp_common.core import robot as rd
from regrasp_sim.core import kinematics as kin
from regrasp_sim.core.objects import MAX_DIAGONAL, MAX_GRASP_WIDTH, ObjectError, ObjectModel, maximum_width

GRAVITY = rd.GRAVITY   # m/s^2, as in the MuJoCo model


@dataclasses.dataclass(frozen=True)
class GripperLimits:
    """What one TALOS gripper can do, measured on the compiled robot model (m, N, kg)."""

    max_opening: float          # pad gap fully open
    max_grasp_width: float      # widest object the pads close on (opening less the approach margin)
    finger_breadth: float       # extent of the fingertip pads across the fingers
    pad_top: float              # pads' palm-side end, depth along the fingers from the hand frame (open)
    pad_tip: float              # fingertips' far end, same axis (deepest over the closing range)
    contact_depth: float        # depth of the pads' inner-face center (where the contact line lies)
    palm_clearance: float       # the reset puts the object's top at least this far below the palm
    pinch_force: float          # least squeeze per side at the effort limit over the closing range
    effort: float               # gripper joint effort limit used (N*m)
    friction: float             # sliding friction between pads and object
    view_diagonal: float        # largest bounding-box diagonal modeled (m)
    camera_fov_diagonal: float  # what the camera sees at the closest view distance (m)

    @property
    def tip_past_contact(self) -> float:
        """How far a hand's fingertips reach past its contact line along the fingers."""
        return self.pad_tip - self.contact_depth

    @property
    def two_hand_length(self) -> float:
        """Longest extent an object needs for a second grasp beside the holding hand: that
        hand covers it from its top (palm clearance below the palm) to the fingertips, the
        second hand's contact line lies past them by its own fingertips' reach."""
        return (self.pad_tip - (self.pad_top + self.palm_clearance)) + self.tip_past_contact

    @property
    def max_mass(self) -> float:
        """Heaviest object a two-sided pinch holds against gravity (kg)."""
        return 2.0 * self.friction * self.pinch_force / GRAVITY

    def summary(self) -> dict:
        d = dataclasses.asdict(self)
        d.update(tip_past_contact=self.tip_past_contact, two_hand_length=self.two_hand_length,
                 max_mass=self.max_mass)
        return d


def measure(model: mujoco.MjModel, physics, arm: str = "left", samples: int = 25,
            palm_clearance: float = 0.024, view_distance: float = 0.5,
            max_diagonal: float = MAX_DIAGONAL) -> GripperLimits:
    """Measure the limits on a compiled robot model (no object needed).

    `palm_clearance`: the largest gap the reset leaves between the palm and the object's
    top (TalosWorld.sample_grasp); `view_distance`: the closest camera distance of a view."""
    data = mujoco.MjData(model)
    hand = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, rd.HAND_FRAME[arm])
    gj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, rd.GRIPPER_JOINT[arm])
    pads = [g for g in range(model.ngeom) if model.geom_group[g] == 0 and mujoco.mj_id2name(
        model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]).startswith(f"gripper_{arm}_fingertip")]
    mimic = kin.mimic_equalities(model)

    def pad_vertices(q: float) -> list[np.ndarray]:
        data.qpos[:] = model.qpos0
        data.qpos[model.jnt_qposadr[gj]] = q
        for follower, leader, mult, off in mimic:
            data.qpos[follower] = off + mult * data.qpos[leader]
        mujoco.mj_kinematics(model, data)
        H = kin.body_pose(model, data, hand)
        out = []
        for g in pads:
            mid = model.geom_dataid[g]
            v = model.mesh_vert[model.mesh_vertadr[mid]:model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]
            R = data.geom_xmat[g].reshape(3, 3)
            out.append((v @ R.T + data.geom_xpos[g] - H[:3, 3]) @ H[:3, :3])   # hand frame
        return out

    # Sides by where the pads are when open (closing axis = hand y, fingers along -z).
    open_v = pad_vertices(rd.GRIPPER_OPEN)
    side = [np.sign(v[:, 1].mean()) for v in open_v]

    def gap(vs):
        pos = min(v[:, 1].min() for v, s in zip(vs, side) if s > 0)
        neg = max(v[:, 1].max() for v, s in zip(vs, side) if s < 0)
        return pos - neg

    qs = np.linspace(rd.GRIPPER_OPEN, rd.GRIPPER_CLOSED, samples)
    verts = [pad_vertices(q) for q in qs]
    gaps = np.array([gap(vs) for vs in verts])
    max_opening = float(gaps[0])
    effort = float(physics.gripper_effort)
    if model.jnt_actfrclimited[gj]:
        effort = min(effort, float(model.jnt_actfrcrange[gj][1]))
    # Squeeze per side over the range where the pads still face each other (gap > 0).
    closing = gaps > 0
    rate = np.abs(np.gradient(gaps, qs))[closing]
    pinch = float(effort / rate.max())
    depth = [-np.vstack(vs)[:, 2] for vs in verts]   # along the fingers, positive away from the palm
    pad_top = float(depth[0].min())
    pad_tip = float(max(d.max() for d, c in zip(depth, closing) if c))
    # Contact line: the center of the pads' inner faces (within 4 mm of the closing plane),
    # mid-way through the closing range, as the planner's grasp center.
    k = int(np.argmin(np.abs(gaps - 0.5 * max_opening)))
    inner = []
    for v, s in zip(verts[k], side):
        face = v[:, 1].min() if s > 0 else v[:, 1].max()
        inner.append(v[np.abs(v[:, 1] - face) < 0.004])
    contact = float(-np.vstack(inner)[:, 2].mean())
    breadth = float(np.ptp(np.vstack(open_v)[:, 0]))
    fovy = math.radians(float(model.cam_fovy[0])) if model.ncam else math.radians(physics.camera_fovy_deg)
    return GripperLimits(
        max_opening=max_opening, max_grasp_width=min(MAX_GRASP_WIDTH, max_opening),
        finger_breadth=breadth, pad_top=pad_top, pad_tip=pad_tip,
        contact_depth=contact, palm_clearance=palm_clearance, pinch_force=pinch, effort=effort,
        friction=float(physics.friction[0]), view_diagonal=max_diagonal,
        camera_fov_diagonal=2.0 * view_distance * math.tan(fovy / 2))


@functools.lru_cache(maxsize=4)
def robot_limits(urdf: str | None = None) -> GripperLimits:
    """The limits of the TALOS model the sim builds (compiled once per URDF)."""
    from regrasp_sim.core.model_builder import PhysicsConfig, build_spec
    physics = PhysicsConfig()
    model = build_spec(urdf or rd.talos_urdf(), None, physics, None).compile()
    return measure(model, physics)


def check_object(obj: ObjectModel, limits: GripperLimits) -> None:
    """Raise ObjectError, with the measured value and the limit, for an object the robot
    cannot model (see the module docstring); silent for one it can."""
    obj.check_fits_robot(max_diagonal=limits.view_diagonal, max_width=limits.max_grasp_width)
    across = maximum_width(obj.vertices)
    need = limits.two_hand_length
    if across < need:
        raise ObjectError(
            f"object '{obj.name}' too small for two hands side by side: {across * 1000:.0f} mm across: a second "
            f"grasp beside this one needs {need * 1000:.0f} mm (the holding hand's fingers cover "
            f"{(need - limits.tip_past_contact) * 1000:.0f} mm of it, the other hand's fingertips reach "
            f"{limits.tip_past_contact * 1000:.0f} mm past its contact)")
    weight = obj.mass * GRAVITY
    hold = 2.0 * limits.friction * limits.pinch_force
    if weight > hold:
        raise ObjectError(
            f"object '{obj.name}' too heavy or too slippery for the grip: {obj.mass:.2f} kg weighs {weight:.1f} N; "
            f"the pads squeeze {limits.pinch_force:.1f} N each (effort limit {limits.effort:.1f} N*m) with "
            f"friction {limits.friction:.2f}, which holds {hold:.1f} N ({limits.max_mass:.2f} kg; friction "
            f"{weight / (2.0 * limits.pinch_force):.2f} would be needed)")
