"""Parallel-jaw model of one gripper, derived from the URDF (no hard-coded lengths).

What the rest of the system needs from the gripper, all in the hand frame
(`gripper_<arm>_base_link`):
- the closing axis and the approach axis (the fingers' direction),
- the grasp center: the midpoint between the fingertip pads,
- opening width <-> gripper joint position (the executive commands the width of
  a grasp; grasp-failure detection compares the measured finger position with
  `position_for_width(grasp.width)`),
- the hand's convex pieces at a given opening (gripper-vs-object, gripper-vs-gripper
  and occlusion checks).

The fingertip links are the leaves of the gripper's link subtree; each fingertip's
side is found from the direction it moves when the gripper closes, so a 2+1 finger
hand (TALOS) and a plain two-finger hand are handled alike.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from regrasp_common.core.robot import GRIPPER_JOINT, HAND_FRAME
from regrasp_common.core.robot_model import RobotModel
from regrasp_common.core.transforms import cross3, vector_norm

from regrasp_common.core.urdf_geometry import LinkShape, joint_types, link_tree, robot_shapes, subtree


@dataclasses.dataclass
class HandPiece:
    """A convex piece of the hand (vertices in the hand frame at some opening)."""

    link: str
    vertices: np.ndarray
    faces: np.ndarray
    fingertip: bool


class GripperModel:
    """Geometry of one parallel-jaw gripper as a function of its joint position."""

    def __init__(self, robot: RobotModel, arm: str = "left", samples: int = 97,
                 shapes: list[LinkShape] | None = None):
        self.robot, self.arm = robot, arm
        self._data = robot.full_model.createData()
        self._center_cache: dict[int, np.ndarray] = {}
        self.hand_frame = HAND_FRAME[arm]
        self.joint = GRIPPER_JOINT[arm]
        urdf = robot.urdf
        parent, children = link_tree(urdf)
        jtypes = joint_types(urdf)
        shapes = robot_shapes(urdf) if shapes is None else shapes
        by_link: dict[str, list[LinkShape]] = {}
        for s in shapes:
            by_link.setdefault(s.link, []).append(s)
        grip_links = subtree(children, self.hand_frame)
        # Links rigidly attached to the hand (up the chain until a moving joint): the
        # wrist occludes and collides like the palm does.
        rigid = []
        link = self.hand_frame
        while link in parent and jtypes[link][1] == "fixed":
            link = parent[link]
            rigid.append(link)  # ends with the last arm link, which moves with the hand
        self.hand_links = [l for l in grip_links + rigid if l in by_link]
        # Fingertips: the deepest leaves of the gripper subtree (motor/linkage links
        # are shallower leaves).
        depth = {}
        for l in grip_links:
            d, x = 0, l
            while x != self.hand_frame:
                x, d = parent[x], d + 1
            depth[l] = d
        leaves = [l for l in grip_links if not children.get(l) and l in by_link]
        dmax = max((depth[l] for l in leaves), default=0)
        self.fingertip_links = [l for l in leaves if depth[l] == dmax]
        if len(self.fingertip_links) < 2:
            raise ValueError(f"gripper '{arm}': found {len(self.fingertip_links)} fingertip links, need >= 2")
        self._shapes = {l: by_link[l] for l in self.hand_links}
        iq = robot.q_index(self.joint)
        self.lower, self.upper = float(robot.lower[iq]), float(robot.upper[iq])
        self._iq = iq
        # Fingertip side: the direction each fingertip moves between the two limits.
        c_lo = {l: self._link_pose(l, self.lower)[:3, 3] for l in self.fingertip_links}
        c_hi = {l: self._link_pose(l, self.upper)[:3, 3] for l in self.fingertip_links}
        moves = {l: c_hi[l] - c_lo[l] for l in self.fingertip_links}
        ref = max(moves.values(), key=np.linalg.norm)
        ref = ref / np.linalg.norm(ref)
        # Sides: split the fingertips by the principal direction of their motion.
        M = np.array([m for m in moves.values()])
        axis0 = np.linalg.svd(M, full_matrices=False)[2][0]
        side_a = [l for l in self.fingertip_links if moves[l] @ axis0 > 0]
        side_b = [l for l in self.fingertip_links if moves[l] @ axis0 <= 0]
        if not side_a or not side_b:
            raise ValueError(f"gripper '{arm}': fingertips do not close against each other")
        # Closing axis: from side B's fingertips to side A's at the wider limit (the
        # fingertips swing on arcs, so their motion alone has an approach component).
        sep = []
        for c in (c_lo, c_hi):
            d = np.mean([c[l] for l in side_a], axis=0) - np.mean([c[l] for l in side_b], axis=0)
            sep.append(d)
        axis = max(sep, key=np.linalg.norm)
        axis = axis / np.linalg.norm(axis)
        # Tabulate the pad gap along the axis over the joint range.
        g = np.linspace(self.lower, self.upper, samples)
        gaps = np.array([self._gap(side_a, side_b, axis, gi) for gi in g])
        # Orient the closing axis so that side A (the "+axis" fingers) sits on +axis
        # when the gripper is open; the open limit is the one with the larger gap.
        if np.max(np.abs(gaps)) == 0:
            raise ValueError(f"gripper '{arm}': zero opening")
        open_i = int(np.argmax(gaps)) if gaps.max() > -gaps.min() else int(np.argmin(gaps))
        if gaps[open_i] < 0:
            axis, side_a, side_b, gaps = -axis, side_b, side_a, -gaps
        # Hand frame convention: close along +/-y; keep whichever sign the URDF gives.
        self.closing_axis = axis
        self.side_a, self.side_b = side_a, side_b
        self.open_position = float(g[open_i])
        self.closed_position = float(self.upper if open_i == 0 else self.lower) if open_i in (0, samples - 1) \
            else float(g[np.argmin(gaps)])
        self.max_width = float(gaps[open_i])
        # Monotone branch from open towards closed, for width <-> position.
        order = np.arange(open_i, -1, -1) if open_i == samples - 1 else np.arange(open_i, samples)
        if open_i not in (0, samples - 1):
            order = np.arange(open_i, samples) if gaps[-1] < gaps[0] else np.arange(open_i, -1, -1)
        gg, ww = g[order], gaps[order]
        keep = np.concatenate([[True], np.diff(ww) < 0])
        keep = np.logical_and.accumulate(keep)
        self._table_g, self._table_w = gg[keep], ww[keep]
        self.min_width = float(self._table_w[-1])
        c_open = self.grasp_center(self.open_position)
        a = c_open - (c_open @ axis) * axis
        self.approach_axis = a / np.linalg.norm(a)  # from the palm towards the fingertips
        # Depth of the pads from the hand origin along the approach axis.
        self.finger_depth = float(c_open @ self.approach_axis)

    # -- kinematics of the fingers -------------------------------------------------
    def _link_pose(self, link: str, g: float) -> np.ndarray:
        q = self.robot.neutral()
        q[self._iq] = g
        full = self.robot.full_model
        data = self._data
        pin.framesForwardKinematics(full, data, self.robot.full_configuration(q))
        H = data.oMf[full.getFrameId(self.hand_frame)]
        return (H.inverse() * data.oMf[full.getFrameId(link)]).homogeneous

    def link_poses(self, g: float) -> dict[str, np.ndarray]:
        q = self.robot.neutral()
        q[self._iq] = g
        full, data = self.robot.full_model, self._data
        pin.framesForwardKinematics(full, data, self.robot.full_configuration(q))
        Hi = data.oMf[full.getFrameId(self.hand_frame)].inverse()
        return {l: (Hi * data.oMf[full.getFrameId(l)]).homogeneous for l in self.hand_links}

    def _verts(self, link: str, g: float, T: np.ndarray | None = None) -> np.ndarray:
        T = self._link_pose(link, g) if T is None else T
        v = np.vstack([s.vertices for s in self._shapes[link]])
        return v @ T[:3, :3].T + T[:3, 3]

    def _gap(self, side_a, side_b, axis, g) -> float:
        a = min(float((self._verts(l, g) @ axis).min()) for l in side_a)
        b = max(float((self._verts(l, g) @ axis).max()) for l in side_b)
        return a - b

    # -- public API ----------------------------------------------------------------
    def width(self, position: float) -> float:
        """Pad-to-pad opening (m) at a gripper joint position (rad)."""
        return self._gap(self.side_a, self.side_b, self.closing_axis, float(position))

    def position_for_width(self, width: float) -> float:
        """Gripper joint position (rad) at which the pads are `width` apart: the
        position the fingers stop at when closing on an object of that width."""
        w = np.clip(width, self._table_w[-1], self._table_w[0])
        return float(np.interp(w, self._table_w[::-1], self._table_g[::-1]))

    def grasp_center(self, position: float | None = None) -> np.ndarray:
        """Midpoint between the pads (hand frame) at a joint position (default open)."""
        g = self.open_position if position is None else float(position)
        ax = self.closing_axis
        pads = []
        for side, sign in ((self.side_a, 1.0), (self.side_b, -1.0)):
            v = np.vstack([self._verts(l, g) for l in side])
            s = v @ ax
            inner = s.min() if sign > 0 else s.max()
            pads.append(v[np.abs(s - inner) < 0.004].mean(axis=0))
        return 0.5 * (pads[0] + pads[1])

    def grasp_center_for_width(self, width: float) -> np.ndarray:
        """Grasp center with the pads at `width` (cached per 0.1 mm: candidates ask often)."""
        key = int(round(float(width) * 1e4))
        c = self._center_cache.get(key)
        if c is None:
            c = self._center_cache[key] = self.grasp_center(self.position_for_width(key * 1e-4))
        return c.copy()

    def glyph(self, width: float) -> np.ndarray:
        """Line segments (2k x 3, hand frame) of a sketch of the hand closed to `width`: the
        two fingers ending at the pads, the bar joining them and the wrist stem, for markers."""
        c = self.grasp_center_for_width(width)
        ax, ap = self.closing_axis, self.approach_axis
        finger = max(self.finger_depth, 0.02)
        tips = [c + s * 0.5 * width * ax for s in (1.0, -1.0)]
        roots = [t - finger * ap for t in tips]
        palm = 0.5 * (roots[0] + roots[1])
        return np.array([roots[0], tips[0], roots[1], tips[1], roots[0], roots[1], palm, palm - 0.5 * finger * ap])

    def fingertip_windows(self, width: float) -> list[tuple[float, float, float, float, float]]:
        """Per fingertip, with the pads `width` apart: (side, b_lo, b_hi, a_lo, a_hi) -- side
        +1 for side A (on +closing axis), -1 for side B, and the extent of the fingertip
        across the fingers (b = closing x approach) and along the approach axis, hand frame.
        What a contact patch must cover (cached per 0.5 mm of width)."""
        key = int(round(float(width) * 2000))
        cache = self.__dict__.setdefault("_window_cache", {})
        if key not in cache:
            g = self.position_for_width(key / 2000.0)
            b = np.cross(self.closing_axis, self.approach_axis)
            out = []
            for side, sign in ((self.side_a, 1.0), (self.side_b, -1.0)):
                for link in side:
                    v = self._verts(link, g)
                    vb, va = v @ b, v @ self.approach_axis
                    out.append((sign, float(vb.min()), float(vb.max()), float(va.min()), float(va.max())))
            cache[key] = out
        return cache[key]

    def pieces(self, position: float | None = None) -> list[HandPiece]:
        """Convex pieces of the hand (palm, wrist, fingers) in the hand frame."""
        g = self.open_position if position is None else float(position)
        poses = self.link_poses(g)
        out = []
        for l in self.hand_links:
            T = poses[l]
            for s in self._shapes[l]:
                out.append(HandPiece(l, s.vertices @ T[:3, :3].T + T[:3, 3], s.faces,
                                     l in self.fingertip_links))
        return out

    def hand_pose_for_contacts(self, p1: np.ndarray, p2: np.ndarray, approach: np.ndarray,
                               clearance: float = 0.0) -> tuple[np.ndarray, float]:
        """Hand pose (in the frame of p1, p2) that puts the pads on p1 (side A) and p2
        (side B), fingers extending along `approach`; returns (pose, width)."""
        p1, p2 = np.asarray(p1, float), np.asarray(p2, float)
        w = vector_norm(p1 - p2)
        u = (p1 - p2) / w
        a = np.asarray(approach, float)
        a = a - (a @ u) * u
        a /= vector_norm(a)
        # Rotation mapping hand axes (closing, approach) onto (u, a).
        hc, ha = self.closing_axis, self.approach_axis
        Rh = np.column_stack([hc, ha, cross3(hc, ha)])
        Rw = np.column_stack([u, a, cross3(u, a)])
        R = Rw @ Rh.T
        c = self.grasp_center_for_width(min(w + clearance, self.max_width))
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = 0.5 * (p1 + p2) - R @ c
        return T, w


def gripper_models(robot: RobotModel) -> dict[str, GripperModel]:
    """Both grippers, sharing one parse of the URDF collision geometry."""
    shapes = robot_shapes(robot.urdf)
    return {arm: GripperModel(robot, arm, shapes=shapes) for arm in ("left", "right")}
