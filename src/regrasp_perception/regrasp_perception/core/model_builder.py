"""The in-hand object model: views in, colored voxel model out (paper Algorithm 1, steps 1-3).

`ModelBuilder` is the one code path shared by the online node and the offline rebuild:
reset (fix the object frame), add_view (named stages: validate, crop, self filter,
outliers, normals, register, then merge into P_i or set aside for re-location), commit_grasp (P <- P + P_i, hand the object frame to the new hand), check_finish
(update ratio of Algorithm 3). Every refusal leaves the model exactly as it was.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from regrasp_common.core.robot import ARMS, ARM_JOINTS, CAMERA_FRAME
from regrasp_common.core.robot_model import RobotModel
from regrasp_common.core.transforms import fraction_of, invert, rotate_vectors, rotation_angle, transform_points
from regrasp_common.core.voxel_map import VoxelMap, pack, update_ratio, voxel_coords, voxel_downsample

from . import meshing
from .object_frame import FrameError, ObjectFrame, check_arm
from .registration import Registrar, RegistrationParams, make_cloud
from .self_filter import CONTACT_LINKS, DEFAULT_LINKS, RobotBody, SelfFilter


@dataclass
class PerceptionConfig:
    """Everything that changes the model; recorded with each session so a rebuild matches."""

    voxel_size: float = 0.003                 # voxel map resolution (m)
    min_range: float = 0.1                    # drop points nearer to the sensor (m)
    max_range: float = 2.0                    # drop points farther from the sensor (m)
    crop_radius: float = 0.2                  # keep points within this of the expected object (m)
    self_filter_padding: float = 0.015        # robot geometry inflation for the self filter (m)
    self_filter_contact_padding: float = 0.002   # ... for the fingers touching the object (m)
    self_filter_contact_links: str = CONTACT_LINKS
    self_filter_register_hand: bool = True    # fit the holding hand's pose to its points first
    self_filter_links: str = DEFAULT_LINKS    # regex of links whose collision geometry is removed
    outlier_neighbors: int = 3                # remove points with fewer neighbours (0 = off)...
    outlier_radius_factor: float = 2.5        # ...within this many voxels
    min_view_points: int = 50                 # fewer surviving points: the view is rejected
    novelty_radius_voxels: int = 1            # update ratio: P voxels this near count as seen
    hand_remnant_radius: float = 0.008        # after a handover: unseen points this near the holding hand go (m, 0 = off)
    camera_pose_tolerance: float = 0.01       # warn when the given camera pose differs more (m)
    update_hand_from_registration: bool = True
    # Within a grasp every view's correction holds that view's own kinematic error (the
    # encoder bias differs per configuration) and sometimes a real slip. Followed whole,
    # the hand's pose carries each view's error to the next; not followed at all, an object
    # sliding in the hand is lost. Half is the compromise. 0 = only the first view after a
    # handover or push.
    hand_follow_fraction: float = 0.5
    # A view of mostly unseen surface keeps its kinematic pose in any grasp (False: only the
    # first view after a handover). Refusing them starves the model: the first view after
    # the next handover then has little to register against.
    new_surface_in_any_view: bool = True
    # ... provided this fraction of its points lies within 2 cm of the model: new surface of
    # the same object borders what was seen, a view in a shifted frame does not and would
    # otherwise be merged as "new".
    new_surface_min_adjacent: float = 0.3
    # After a handover (or a suspected push), when this many views in a row are refused, they
    # are registered together against the model from rotations all over SO(3) (0 = off): the
    # object moved in the hand past every bound but held still since, so the views agree
    # among themselves; each alone is refused, and without re-locating the whole grasp
    # would be lost.
    relocate_after_views: int = 3
    # After a suspected push (a failed handover attempt), the rest of the grasp is registered
    # as a re-located one: handover bounds, the hand's pose follows each correction whole and
    # the kinematic pose needs a clear overlap: a pushed object may have turned past the
    # normal bounds, and a first view that places it short leaves the rest of the turn to
    # the next views.
    pushed_grasp_keeps_bounds: bool = True
    mesh_method: str = "poisson"
    poisson_depth: int = 8
    registration: RegistrationParams = field(default_factory=RegistrationParams)

    def to_flat(self) -> dict:
        out = {k: v for k, v in dataclasses.asdict(self).items() if k != "registration"}
        for k, v in dataclasses.asdict(self.registration).items():
            out["registration." + k] = v
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in out.items()}

    @classmethod
    def from_flat(cls, flat: dict) -> "PerceptionConfig":
        """From a flat dict (ROS parameters, recorded sessions); unknown keys are errors."""
        base = {f.name: f for f in dataclasses.fields(cls)}
        regf = {f.name: f for f in dataclasses.fields(RegistrationParams)}
        kw, rkw = {}, {}
        for k, v in flat.items():
            if k.startswith("registration."):
                name = k[len("registration."):]
                if name not in regf:
                    raise KeyError(f"unknown registration parameter '{name}'")
                rkw[name] = _coerce(RegistrationParams().__getattribute__(name), v)
            elif k in base and k != "registration":
                kw[k] = _coerce(getattr(cls(), k), v)
            else:
                raise KeyError(f"unknown perception parameter '{k}'")
        return cls(registration=RegistrationParams(**rkw), **kw)


def _coerce(default, value):
    if isinstance(default, tuple):
        if isinstance(default[0], tuple):
            flat = list(value)
            n = len(default[0])
            return tuple(tuple(float(x) for x in flat[i:i + n]) for i in range(0, len(flat), n)) \
                if flat and not isinstance(flat[0], (list, tuple)) else tuple(tuple(map(float, x)) for x in flat)
        return tuple(type(default[0])(x) for x in value)
    if isinstance(default, bool):
        return bool(value)
    return type(default)(value)


@dataclass
class ViewResult:
    accepted: bool
    message: str
    points_in_view: int = 0
    points_in_grasp: int = 0
    points_in_model: int = 0
    registration: str = ""
    fitness: float = 0.0
    rmse: float = 0.0
    correction: np.ndarray = field(default_factory=lambda: np.eye(4))
    camera_in_object: np.ndarray | None = None
    timings: dict = field(default_factory=dict)


@dataclass
class FinishResult:
    finished: bool
    update_ratio: float
    new_voxels: int
    model_voxels: int
    message: str


@dataclass
class _View:
    """One view on its way through ModelBuilder._add_view's stages."""

    names: Sequence[str]
    positions: Sequence[float]
    points: np.ndarray              # sensor frame until the crop, base frame after it
    colors: np.ndarray
    q: np.ndarray                   # the configuration the view was taken in
    T_base_sensor: np.ndarray
    T_base_obj: np.ndarray
    t0: float                       # when add_view started (perf_counter)
    notes: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    cloud: o3d.geometry.PointCloud | None = None   # after the outlier removal (base frame)
    n_view: int = 0
    t_prepare: float = 0.0
    T_obj_base: np.ndarray | None = None
    vp: np.ndarray | None = None    # points, normals, colors in the object frame
    vn: np.ndarray | None = None
    vc: np.ndarray | None = None


class _Refused(Exception):
    """A stage of _add_view refused the view; `result` says why (nothing changed)."""

    def __init__(self, why: str, **fields):
        super().__init__(why)
        self.result = ViewResult(False, "view rejected: " + why, **fields)


class ModelBuilder:
    """P (earlier grasps), P_i (current grasp) and the object frame that places views."""

    def __init__(self, urdf: str, config: PerceptionConfig | None = None):
        self.config = config or PerceptionConfig()
        self.robot = RobotModel(urdf)
        self.body = RobotBody(urdf, links=self.config.self_filter_links)
        self.self_filter = SelfFilter(self.body, self.config.self_filter_padding,
                                      self.config.self_filter_contact_padding, self.config.self_filter_contact_links,
                                      self.config.self_filter_register_hand)
        self.registrar = Registrar(self.config.registration)
        self.frame = ObjectFrame(self.robot)
        v = self.config.voxel_size
        self.P, self.P_i, self.model = VoxelMap(v), VoxelMap(v), VoxelMap(v)
        self.crop_center = np.zeros(3)   # expected object center, object frame
        self.views_accepted = 0
        self.views_rejected = 0
        self.grasp_index = 0
        # The hand's pose in the object frame rests on handover kinematics no view has
        # confirmed yet (set at commit_grasp, cleared by the first registered view).
        self.handover_unverified = False
        self._unplaced: list = []   # refused views of an unverified grasp, set aside for _relocate (last 8)
        self._refused_in_a_row = 0
        # The object is known to move in this grasp (re-located in it, or pushed by a failed
        # handover attempt): its views keep the handover bounds until the next handover.
        self._object_moves = False

    # -- session --------------------------------------------------------------------
    def reset(self, holding_arm: str, hand_in_object: np.ndarray | None = None) -> str:
        """Clear the model; the object frame becomes the holding hand's frame composed with
        hand_in_object. Raises FrameError on a bad arm or pose (model then unchanged)."""
        arm = check_arm(holding_arm)
        H = np.eye(4) if hand_in_object is None else np.asarray(hand_in_object, dtype=float)
        self.frame.reset(arm, H)
        for m in (self.P, self.P_i, self.model):
            m.clear()
        # The object sits between the fingertips: crop around that point, fixed in the object frame.
        self.crop_center = transform_points(H, self.body.grasp_center_in_hand(arm)[None])[0]
        self.views_accepted = self.views_rejected = self.grasp_index = 0
        self.handover_unverified = False
        self._clear_unplaced()
        self._object_moves = False
        return f"model cleared; object frame fixed at the {arm} hand"

    @property
    def is_set(self) -> bool:
        return self.frame.is_set

    def add_view(self, points: np.ndarray, colors: np.ndarray | None, frame_id: str,
                 joint_names: Sequence[str], positions: Sequence[float],
                 camera_pose_base: np.ndarray | None = None) -> ViewResult:
        """Filter one captured cloud, place it in the object frame, register, merge into P_i."""
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            res = self._add_view(points, colors, frame_id, joint_names, positions, camera_pose_base, t0)
        except FrameError as exc:
            res = ViewResult(False, f"view rejected: {exc}")
        if not res.accepted:
            self.views_rejected += 1
        res.points_in_grasp, res.points_in_model = len(self.P_i), len(self.model)
        res.timings["total"] = time.perf_counter() - t0
        # CPU time of this process (all threads): the cost without other processes' load.
        res.timings["cpu_total"] = time.process_time() - c0
        return res

    def _add_view(self, points, colors, frame_id, names, positions, camera_pose_base, t0) -> ViewResult:
        """One view through the stages; a stage that refuses it returns before the model changes."""
        try:
            view = self._validate(points, colors, frame_id, names, positions, t0)
            self._check_camera_pose(view, camera_pose_base)
            self._crop(view)
            self._filter_robot(view)
            self._remove_outliers(view)
            self._estimate_normals(view)
            reg = self._register(view)
            if reg is not None and not reg.accepted:
                return self._set_aside(view, reg)
            return self._accept(view, reg)
        except _Refused as exc:
            return exc.result

    # -- the stages of _add_view --------------------------------------------------------
    def _validate(self, points, colors, frame_id, names, positions, t0) -> "_View":
        """Refuse what cannot be a view of the object (no model frame, no points, no color,
        no known frame): nothing downstream has to guess."""
        if not self.is_set:
            raise _Refused("the model is not reset (call reset with the holding arm)")
        pts = np.asarray(points, dtype=float).reshape(-1, 3) if points is not None else np.empty((0, 3))
        if len(pts) == 0:
            raise _Refused("the cloud is empty")
        if colors is None:
            raise _Refused("the cloud has no color (rgb field); color ICP needs it")
        cols = np.asarray(colors, dtype=float).reshape(-1, 3)
        if len(cols) != len(pts):
            raise _Refused(f"{len(pts)} points but {len(cols)} colors")
        finite = np.all(np.isfinite(pts), axis=1) & np.all(np.isfinite(cols), axis=1)
        if not finite.any():
            raise _Refused("every point is NaN/inf")
        pts, cols = pts[finite], cols[finite]
        if not np.any(cols > 0):
            raise _Refused("the cloud is colorless (every rgb is 0)")
        if not frame_id:
            raise _Refused("the cloud has no frame_id")
        q = self.frame.configuration(names, positions, required_arms=(self.frame.holding_arm,))
        try:
            T_base_sensor = self.robot.frame_pose(q, frame_id)
        except KeyError:
            raise _Refused(f"unknown frame '{frame_id}' (not a frame of the robot)") from None
        return _View(names, positions, pts, cols, q, T_base_sensor, self.frame.object_in_base(q), t0)

    def _check_camera_pose(self, view: "_View", camera_pose_base) -> None:
        """Warn when the given camera pose is far from the kinematic one: the kinematics
        place the view, the given pose only cross-checks them."""
        if camera_pose_base is not None:
            T_cam = self.robot.frame_pose(view.q, CAMERA_FRAME)
            d = np.linalg.norm(T_cam[:3, 3] - np.asarray(camera_pose_base)[:3, 3])
            if d > self.config.camera_pose_tolerance:
                view.notes.append(f"warning: given camera pose is {d * 1000:.1f} mm from the kinematic one "
                                  f"(using kinematics)")

    def _crop(self, view: "_View") -> None:
        """Keep the points in range and within crop_radius of the expected object, then one
        per voxel: everything after this costs per voxel, not per pixel."""
        cfg = self.config
        # Range gate and crop (a sphere around the expected object), both in the sensor
        # frame: only the points kept are moved to the base frame.
        center_b = transform_points(view.T_base_obj, self.crop_center[None])[0]
        center_s = transform_points(invert(view.T_base_sensor), center_b[None])[0]
        pts = view.points
        r2 = np.einsum("ij,ij->i", pts, pts)
        keep = (r2 >= cfg.min_range ** 2) & (r2 <= cfg.max_range ** 2)
        keep &= SelfFilter.sphere_mask(pts, center_s, cfg.crop_radius)
        pts_b, cols = transform_points(view.T_base_sensor, pts[keep]), view.colors[keep]
        view.points, view.colors, _ = voxel_downsample(pts_b, cols, cfg.voxel_size)
        view.timings["crop"] = time.perf_counter() - view.t0

    def _filter_robot(self, view: "_View") -> None:
        """Remove the robot's own points (its geometry posed by the view's joint state): a
        finger merged into the model would be modeled as the object."""
        t1 = time.perf_counter()
        pts_b = view.points
        robot = (self.self_filter.robot_mask(pts_b, view.names, view.positions, self.frame.holding_arm,
                                             camera=view.T_base_sensor[:3, 3])
                 if len(pts_b) else np.zeros(0, bool))
        view.points, view.colors = pts_b[~robot], view.colors[~robot]
        view.timings["self_filter"] = time.perf_counter() - t1

    def _remove_outliers(self, view: "_View") -> None:
        """Drop isolated points (sensor speckle, mixed pixels at edges), and refuse a view
        with too few object points left to register or to trust."""
        cfg = self.config
        view.t_prepare = time.perf_counter()
        pcd = make_cloud(view.points, view.colors)
        if cfg.outlier_neighbors > 0 and len(view.points):
            pcd, _ = pcd.remove_radius_outlier(cfg.outlier_neighbors, cfg.outlier_radius_factor * cfg.voxel_size)
        view.cloud, view.n_view = pcd, len(pcd.points)
        if view.n_view < cfg.min_view_points:
            raise _Refused(f"only {view.n_view} object points left after the crop and self filter "
                           f"(< {cfg.min_view_points}); is the object in view?",
                           points_in_view=view.n_view, timings=view.timings)

    def _estimate_normals(self, view: "_View") -> None:
        """Normals facing the camera, then the view in the object frame: registration and
        the model compare surfaces there."""
        pcd = view.cloud
        pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.5 * self.config.voxel_size, max_nn=30))
        pcd.orient_normals_towards_camera_location(view.T_base_sensor[:3, 3])
        view.T_obj_base = invert(view.T_base_obj)
        view.vp = transform_points(view.T_obj_base, np.asarray(pcd.points))
        view.vn = rotate_vectors(view.T_obj_base, np.asarray(pcd.normals))
        view.vc = np.asarray(pcd.colors)
        view.timings["prepare"] = time.perf_counter() - view.t_prepare

    def _register(self, view: "_View"):
        """The view against everything modeled so far (P and P_i), under the bounds this
        grasp's state calls for; None for the first view (nothing to register against)."""
        cfg = self.config
        t1 = time.perf_counter()
        if not len(self.model):
            view.timings["registration"] = 0.0
            return None
        # A view of mostly unseen surface (the side the previous hand hid; in the first
        # tour, a side no view has shown yet) keeps its kinematic pose. Whether it borders
        # the model is asked only of such a view (a KD-tree over the model).
        if len(self.P_i) == 0 and len(self.P) > 0:
            new_surface_ok = True
        elif cfg.new_surface_in_any_view:
            new_surface_ok = lambda pts=view.vp: self._adjacent_fraction(pts) >= cfg.new_surface_min_adjacent  # noqa: E731
        else:
            new_surface_ok = False
        cam_obj = transform_points(view.T_obj_base, view.T_base_sensor[:3, 3][None])[0]
        reg = self.registrar.register(view.vp, view.vc, view.vn, self.model.points(), self.model.colors(),
                                      self.model.normals(), camera_origin=cam_obj, allow_new_surface=new_surface_ok,
                                      unverified_handover=self.handover_unverified,
                                      trust_kinematics=not self._object_moves)
        view.timings["registration"] = time.perf_counter() - t1
        return reg

    def _set_aside(self, view: "_View", reg) -> ViewResult:
        """A refused view of an unconfirmed grasp waits (the last 8) for re-location: the
        object may have moved past every bound, and the refused views together can find
        where to (at the N-th refused view in a row, then at every third one more)."""
        cfg = self.config
        message = "view rejected: " + reg.message
        if self.handover_unverified and cfg.relocate_after_views > 0:
            self._unplaced.append((view.vp, view.vc, view.vn, np.asarray(view.cloud.points), list(view.names),
                                   list(view.positions), view.T_obj_base @ view.T_base_sensor))
            self._refused_in_a_row += 1
            self._unplaced = self._unplaced[-8:]
            # At the N-th refused view, then at every third one more (each try ~2 s).
            k = self._refused_in_a_row - cfg.relocate_after_views
            if k >= 0 and k % 3 == 0:
                relocated = self._relocate(view.n_view, view.timings)
                if isinstance(relocated, ViewResult):
                    return relocated
                message += f"; the {len(self._unplaced)} refused views of this grasp together: {relocated}"
        return ViewResult(False, message, points_in_view=view.n_view,
                          registration=reg.method, fitness=reg.fitness, rmse=reg.rmse, timings=view.timings)

    def _accept(self, view: "_View", reg) -> ViewResult:
        """Merge the registered view into P_i and the model, and let the hand's pose in the
        object frame follow the correction as far as the grasp's state allows."""
        cfg = self.config
        vp, vc, vn, notes, timings = view.vp, view.vc, view.vn, view.notes, view.timings
        method, fit, rmse, delta, reg_msg = "kinematic", 0.0, 0.0, np.eye(4), ""
        observed, slip = delta, False
        if reg is not None:
            method, fit, rmse, delta, reg_msg = reg.method, reg.fitness, reg.rmse, reg.transformation, reg.message
            observed = delta if reg.observed is None else reg.observed
            slip = reg.slip
            if slip:
                notes.append("the object moved in the hand: its pose follows")
            view_center = vp.mean(axis=0)
            vp, vn = transform_points(delta, vp), rotate_vectors(delta, vn)
        t1 = time.perf_counter()
        self._merge(vp, vc, vn, np.asarray(view.cloud.points), view.names, view.positions)
        timings["remnants"] = time.perf_counter() - t1
        self._clear_unplaced()
        camera_in_object = delta @ view.T_obj_base @ view.T_base_sensor
        if method != "kinematic":
            if cfg.update_hand_from_registration and (self.handover_unverified or slip):
                # After a handover (or a suspected push), or a slip: the whole correction,
                # the pose is being found.
                self.frame.correct(delta)
            elif cfg.update_hand_from_registration and cfg.hand_follow_fraction > 0:
                # Only what the view observes: no slide along a symmetry accumulates.
                self.frame.correct(fraction_of(observed, min(cfg.hand_follow_fraction, 1.0), view_center))
            # In a grasp the object had to be re-located in, it may move on: every view is
            # registered as the first after a handover (and the kinematic pose needs the
            # stricter overlap), until the next handover.
            self.handover_unverified = self._object_moves
        self.views_accepted += 1
        timings["merge"] = time.perf_counter() - t1
        if reg_msg.startswith("kinematic pose kept"):
            notes.insert(0, reg_msg.split(";")[0])
        elif reg_msg and method != cfg.registration.method:
            notes.insert(0, "fallback after " + reg_msg.split(";")[0])
        msg = (f"view accepted ({method}, correction {np.linalg.norm(delta[:3, 3]) * 1000:.1f} mm / "
               f"{np.degrees(rotation_angle(delta)):.2f} deg)")
        if notes:
            msg += "; " + "; ".join(notes)
        return ViewResult(True, msg, points_in_view=view.n_view, registration=method, fitness=fit, rmse=rmse,
                          correction=delta, camera_in_object=camera_in_object, timings=timings)

    def _merge(self, vp, vc, vn, points_base, names, positions) -> None:
        """Into P_i and the model, without the holding hand's remnants (after a handover)."""
        if self.config.hand_remnant_radius > 0 and len(self.P):
            keep = ~self._hand_remnants(vp, points_base, names, positions)
            vp, vc, vn = vp[keep], vc[keep], vn[keep]
        self.P_i.insert(vp, vc, vn)
        self.model.insert(vp, vc, vn)

    def _relocate(self, n_view: int, timings: dict) -> "ViewResult | str":
        """The refused views of this grasp, together, against the model: where the object
        moved to in the hand. Found: the hand's pose follows, every view is registered again
        from there (normal bounds) and merged, and the current view is accepted. Not found:
        why (the views stay set aside, the last 8; tried again at every third refused view)."""
        cfg, t1 = self.config, time.perf_counter()
        views = self._unplaced
        pts, cols, nrms = voxel_downsample(np.vstack([u[0] for u in views]), np.vstack([u[1] for u in views]),
                                           cfg.voxel_size, np.vstack([u[2] for u in views]))
        r = self.registrar.relocate(pts, cols, nrms, self.model.points(), self.model.colors(), self.model.normals())
        timings["relocate"] = time.perf_counter() - t1
        if not r.accepted:
            return r.message
        T = r.transformation
        self.frame.correct(T)
        # Found, but it moved once in this grasp and may again: the next views keep the
        # handover bounds (see _add_view); one that moved far again is re-located again.
        self.handover_unverified = True
        self._object_moves = True
        merged = 0
        for vp, vc, vn, points_base, names, positions, cam in views:
            vp, vn = transform_points(T, vp), rotate_vectors(T, vn)
            reg = self.registrar.register(vp, vc, vn, self.model.points(), self.model.colors(), self.model.normals(),
                                          camera_origin=transform_points(T @ cam, np.zeros((1, 3)))[0])
            if not reg.accepted:
                continue
            vp, vn = transform_points(reg.transformation, vp), rotate_vectors(reg.transformation, vn)
            self._merge(vp, vc, vn, points_base, names, positions)
            merged += 1
        self._clear_unplaced()
        self.views_accepted += 1
        return ViewResult(True, f"view accepted (relocated: the {len(views)} refused views of this grasp together, "
                                f"{r.message}; {merged} merged)", points_in_view=n_view, registration="relocate",
                          fitness=r.fitness, rmse=r.rmse, correction=T, camera_in_object=T @ views[-1][6],
                          timings=timings)

    def _clear_unplaced(self) -> None:
        """No refused views set aside (a view registered, or the grasp or the model changed)."""
        self._unplaced, self._refused_in_a_row = [], 0

    def _adjacent_fraction(self, points_obj: np.ndarray, radius: float = 0.02) -> float:
        """Fraction of the view's points (object frame) within `radius` of the model."""
        model = self.model.points()
        if len(model) == 0 or len(points_obj) == 0:
            return 0.0
        d, _ = cKDTree(model).query(points_obj, distance_upper_bound=radius)
        return float(np.mean(np.isfinite(d)))

    def _hand_remnants(self, points_obj, points_base, names, positions) -> np.ndarray:
        """Mask of robot remnants: points near the holding hand that no earlier grasp saw.

        The self filter pads the fingers touching the object by only 2 mm (more would eat
        the object at the pads), and a few of their points get through (sensor noise at
        their edges). After a handover the earlier grasps have seen the object around the
        new hand's fingers (the previous hand was elsewhere), so a point within
        `hand_remnant_radius` of the holding hand that is also new to P is a remnant: it
        would be merged ~4 cm off the object and counted as new surface by the update ratio.
        """
        cfg = self.config
        keys = pack(voxel_coords(points_obj, cfg.voxel_size))
        new = ~self.P.near_keys(keys, cfg.novelty_radius_voxels + 1)
        out = np.zeros(len(points_obj), bool)
        if not new.any():
            return out
        arm = self.frame.holding_arm
        links = rf"gripper_{arm}_.*"
        near = self.body.within(points_base[new], names, positions, [(links, cfg.hand_remnant_radius)], hand=True,
                                signed=False, correction=(links, self.self_filter.last_hand_correction))
        out[np.flatnonzero(new)[near]] = True
        return out

    def suspect_object_moved(self) -> None:
        """The object may have moved in the holding hand (a handover attempt pushed it): until
        a view is registered, corrections up to the handover bounds are accepted and the
        hand's pose in the object frame follows them."""
        if self.is_set:
            self.handover_unverified = True
            self._object_moves = self._object_moves or self.config.pushed_grasp_keeps_bounds
            self._clear_unplaced()

    def commit_grasp(self, joint_names: Sequence[str], positions: Sequence[float], new_arm: str) -> str:
        """End grasp i: P <- P + P_i; the new hand's pose in the object frame from both
        hands' kinematics at the handover posture. Raises FrameError (model unchanged)."""
        if not self.is_set:
            raise FrameError("the model is not reset (call reset with the holding arm)")
        arm = check_arm(new_arm)
        if arm == self.frame.holding_arm:
            raise FrameError(f"the {arm} hand already holds the object; a handover goes to the other arm")
        q = self.frame.configuration(joint_names, positions, required_arms=ARMS)
        self.frame.handover(q, arm)
        self.P.merge(self.P_i)
        self.P_i.clear()
        self.grasp_index += 1
        self.handover_unverified = True
        self._clear_unplaced()
        self._object_moves = False
        return f"grasp {self.grasp_index - 1} committed ({len(self.P)} voxels); the {arm} hand holds the object"

    def check_finish(self, threshold: float) -> FinishResult:
        """Algorithm 3 of the paper: finished when u = |P_i \\ P| / (|P| + |P_i \\ P|) < r."""
        if not 0.0 <= threshold <= 1.0:
            raise ValueError(f"threshold {threshold} is outside 0..1")
        u, added = update_ratio(self.P, self.P_i, self.config.novelty_radius_voxels)
        finished = bool(u < threshold)
        msg = (f"u = {u:.4f} ({added} new voxels in grasp {self.grasp_index}, {len(self.P)} before) "
               f"{'<' if finished else '>='} r = {threshold:.4f}")
        return FinishResult(finished, u, added, len(self.model), msg)

    # -- outputs --------------------------------------------------------------------
    def model_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(points, colors, normals) of P + P_i in the object frame, one per voxel."""
        return self.model.points(), self.model.colors(), self.model.normals()

    def save(self, path: str, with_mesh: bool = False, mesh_path: str = "") -> tuple[str, str, int]:
        """Write the cloud (and a mesh beside it). Raises meshing.SaveError / ValueError."""
        p, c, n = self.model_arrays()
        if len(p) == 0:
            raise ValueError("the model is empty: nothing to save")
        cloud = meshing.check_writable(path)
        mpath = None
        if with_mesh:
            mpath = meshing.check_writable(mesh_path or meshing.default_mesh_path(cloud))
        meshing.write_cloud(cloud, p, c, n)
        if with_mesh:
            mesh = meshing.reconstruct_mesh(p, c, n, self.config.voxel_size, self.config.mesh_method,
                                            self.config.poisson_depth)
            meshing.write_mesh(mpath, mesh)
        return str(cloud), (str(mpath) if mpath else ""), len(p)

    @property
    def holding_arm(self) -> str | None:
        return self.frame.holding_arm

    def hand_in_object(self) -> np.ndarray:
        return self.frame.hand_in_object.copy()


__all__ = ["ModelBuilder", "PerceptionConfig", "ViewResult", "FinishResult", "FrameError", "ARM_JOINTS"]
