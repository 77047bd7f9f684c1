"""Registration of a view against the accumulated model (paper §VI-A, "color ICP").

Joint encoders and the depth sensor have errors and the object can slip in the hand,
so each view, already placed in the object frame by kinematics, is refined against the
model. Two methods, selectable for comparison:

* ``colored_icp`` -- Open3D's colored ICP (Park et al. 2017), multi-scale, warm-started
  at the kinematic pose (the identity correction);
* ``paper_icp`` -- the paper's own: 6-D distance sqrt(dx²+dy²+dz²+α(dr²+dg²+db²)), the
  sum of nearest-neighbour distances under a threshold, minimized by downhill simplex
  (scipy Nelder-Mead) over a rotation vector and a translation.

A result is accepted only if it is plausible (fitness, inlier RMSE, and a bounded
correction); otherwise point-to-plane ICP is tried, then the kinematic pose itself, and
if even that disagrees with the model the view is rejected -- so a bad frame can never
wreck the model.

`Registrar.register` is a function of its inputs and the parameters: what one call checks
against (the bounds, the view's centroid, the model near it) is a `RegistrationProblem`
built for that call and passed along explicitly, never kept on the Registrar, so calls
may nest or run in threads. The result carries its decision and the reasons for it as
data (`Reason`: which criterion, what was measured), besides the log message.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import open3d as o3d
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation
from scipy.spatial import cKDTree
from regrasp_common.core.transforms import from_rotvec_translation, rotation_angle, transform_points


METHODS = ("colored_icp", "paper_icp", "point_to_plane", "kinematic")


@dataclass
class RegistrationParams:
    """Tuning of the registration; defaults suit 3 mm voxels and ~5 mm kinematic error."""

    method: str = "colored_icp"                  # colored_icp, paper_icp (or kinematic: baseline, no checks)
    voxel_sizes: tuple = (0.006, 0.003)          # coarse to fine (m)
    max_correspondence: tuple = (0.015, 0.004)    # fine: ~1.3 voxel (6 mm let mismatched pairs drag a slide)
    iterations: tuple = (12, 10)
    # Robust (Tukey) kernel width per scale (m, 0 = plain least squares): at the coarse scale
    # pairs across an edge (15 mm apart) would pull a view into a tilt of a degree or two;
    # at the fine scale it softens the hard correspondence cut-off.
    tukey_k: tuple = (0.01, 0.008)
    lambda_geometric: float = 0.999               # Open3D colored ICP weight of geometry vs color (0.995: slides on the box)
    color_mode: str = "chromaticity"              # rgb, or chromaticity (shading-invariant)
    normal_radius_factor: float = 2.5             # normal estimation radius = factor * voxel
    # Acceptance (evaluated at eval_distance for every method, kinematic included).
    eval_distance: float = 0.006
    min_fitness: float = 0.3
    min_fitness_gain: float = 0.05                # point-to-plane must beat the kinematic pose by this
    max_color_worsening: float = 0.01             # chromaticity L1 a correction may worsen the colors by
    max_rmse: float = 0.0035
    max_translation: float = 0.02                 # largest plausible move of the view's centroid (m)
    max_rotation_deg: float = 8.0
    # Until a view of a new grasp is registered, the hand's pose in the object frame comes
    # from the handover kinematics, and the object can pivot or slip in the taking hand when
    # the giver opens (tens of degrees and centimeters): wider bounds, then.
    handover_max_translation: float = 0.04
    handover_max_rotation_deg: float = 40.0
    handover_min_fitness: float = 0.6             # ... and a stricter overlap for the wide bounds
    # A larger turn, up to this, must fit clearly better than the kinematic pose (by this
    # much fitness): an object can turn far in the taking hand, and refusing the view that
    # shows it merges the next views at the old pose (two copies of the object in one
    # model). A turn a symmetric object cannot show fits no better than where it was, and
    # stays refused.
    handover_turn_max_rotation_deg: float = 75.0
    handover_turn_min_gain: float = 0.2
    # Within a grasp, a correction past the normal bounds but within the handover bounds
    # is a slip when it fits better than the kinematic pose by this much (with fitness >=
    # handover_min_fitness and colors agreeing): the view is merged there and the hand's
    # pose follows it whole (0 = off, the default: a wrong ICP optimum past the bounds is
    # as likely as a slip, and taken for one it corrupts the rest of the grasp).
    slip_min_gain: float = 0.0
    # Re-locating an object that moved past every bound (see ModelBuilder: the refused views
    # of a new grasp, together): the best fit from rotations all over SO(3) must reach this
    # fitness (and beat the kinematic pose by min_fitness_gain). Not higher: the new grasp
    # shows surface the model lacks, so even the right pose overlaps it only in part.
    relocate_min_fitness: float = 0.5
    relocate_refine: int = 3                      # best coarse starts refined at every scale
    # Under the handover bounds, a fit from the kinematic pose below this fitness is tried
    # again from turns of handover_restart_deg about three axes through the view (6 starts
    # per angle; 0 = off): an object pushed far in the hand by a failed handover attempt
    # leaves ICP from the kinematic pose stuck short of the turn, and every later view then
    # agrees with the wrong pose. The best accepted restart replaces the fit from the
    # kinematic pose only when it fits better by handover_restart_min_gain: restarts that
    # find the real turn gain a lot of overlap, those that gain a little have slid onto a
    # wrong overlap.
    handover_restart_below: float = 0.9
    handover_restart_deg: tuple = (15.0, 30.0)
    handover_restart_min_gain: float = 0.1
    fallbacks: bool = True                        # point-to-plane, then kinematic
    min_expected_points: int = 150                # fewer model voxels should be in view: new surface
    target_margin: float = 0.02                   # model points farther from the view are ignored (m)
    overlap_normal_cos: float = 0.7               # ICP uses only view points with a model point this aligned nearby (-1 = all)
    # The hand's pose in the object frame follows only what a view observes: a correction's
    # components along motions its geometry cannot see (point-to-plane information below
    # this fraction of the strongest: the turn of a bowl or can about its axis, a face sliding
    # in its plane) move that view, not the hand (0 = all of it). Bowl, 19 views: ICP slid
    # 2-11 deg per view about the axis and, accumulated, the hand's pose drifted 18 deg from
    # the truth with the bowl still in the hand (grasps planned on it missed its rim); the
    # same rule applied to the views too took the toy airplane's model from Chamfer 1.7 to
    # 5.2 mm (its flat wings leave weak directions in most views), so the views keep ICP's.
    min_observability: float = 0.01
    # Paper variant.
    paper_color_weight: float = 3e-3              # α (m² per unit RGB²); colors in 0..1
    paper_thresholds: tuple = (0.012, 0.005)      # threshold of each simplex stage (m)
    paper_simplex: tuple = ((0.006, 0.05), (0.002, 0.015))  # (translation m, rotation rad) steps
    paper_max_points: int = 600
    paper_max_evaluations: int = 600


# What a registration decided (RegistrationResult.decision).
ACCEPTED = "accepted"        # an attempt passed every check (method: which; tier: whose bounds)
NEW_SURFACE = "new_surface"  # kinematic pose kept: mostly surface the model lacks, nothing to check
BASELINE = "baseline"        # method 'kinematic': the kinematic pose, unchecked
NO_OVERLAP = "no_overlap"    # refused: the model has no points near the view
DISAGREES = "disagrees"      # refused: every attempt failed a check
RELOCATED = "relocated"      # relocate found where the object is
NOT_RELOCATED = "not_relocated"


@dataclass(frozen=True)
class Reason:
    """One ground of a decision: the criterion (fitness, rmse, translation, rotation, gain,
    colors, finite, icp, bounds, overlap, new_surface, relocate) and what was measured
    against what, as the log says it."""

    criterion: str
    text: str
    method: str = ""   # the attempt it concerns ("" = the view as a whole)


@dataclass(frozen=True)
class Tier:
    """Bounds of a correction and the evidence it needs within them: a larger correction
    needs a clearer case."""

    name: str                  # normal, handover, turn, slip
    max_translation: float     # of the view's centroid (m)
    max_rotation_deg: float
    min_fitness: float
    min_gain: float            # fitness over the kinematic pose's it must beat by (0 = none)


@dataclass(frozen=True)
class Attempt:
    """One method's correction and its check (`reasons` empty when accepted)."""

    method: str
    transformation: np.ndarray
    fitness: float
    rmse: float
    accepted: bool
    reasons: tuple = ()           # Reason, why refused
    color_residual: float = 0.0   # mean chromaticity difference of the inlier pairs
    tier: str = ""                # the bounds it passed or was checked against ("" = the kinematic pose)
    shift: float = 0.0            # how far it moves the view's centroid (m)
    turn_deg: float = 0.0         # its rotation angle (deg)
    min_fitness: float = 0.0      # the overlap it needed

    @property
    def reason(self) -> str:
        """Why refused, as one line ("" when accepted)."""
        return "; ".join(r.text for r in self.reasons)


@dataclass
class RegistrationResult:
    """Correction to apply to the (kinematically placed) view, how it was found, and why."""

    accepted: bool
    method: str
    transformation: np.ndarray = field(default_factory=lambda: np.eye(4))
    fitness: float = 0.0
    rmse: float = 0.0
    message: str = ""
    attempts: list = field(default_factory=list)
    # The correction without what the view cannot observe: what the hand's pose follows.
    observed: np.ndarray | None = None
    # Accepted as a slip (past the normal bounds within a grasp): the hand's pose follows it whole.
    slip: bool = False
    decision: str = ""          # ACCEPTED, NEW_SURFACE, BASELINE, NO_OVERLAP, DISAGREES, RELOCATED, NOT_RELOCATED
    tier: str = ""              # the bounds the accepted correction passed ("" = none checked)
    reasons: tuple = ()         # Reason: why accepted (and what was refused before) or why refused


@dataclass(frozen=True, eq=False)
class RegistrationProblem:
    """What one register call checks corrections against, built from that call's inputs
    and passed explicitly (nothing of it is kept on the Registrar)."""

    tiers: tuple                      # Tier, tried in order
    centroid: np.ndarray              # the view's center: corrections are measured there (m)
    trust_kinematics: bool
    src: o3d.geometry.PointCloud      # the view, colors as registration compares them
    icp_src: o3d.geometry.PointCloud  # the part of it ICP matches (overlapping, similar normals)
    tgt: o3d.geometry.PointCloud      # the model near the view
    tree: cKDTree | None              # over tgt's points, for the acceptance checks
    points: np.ndarray                # the view's points
    src_chroma: np.ndarray            # measured colors' chromaticity, view ...
    tgt_chroma: np.ndarray            # ... and model near it
    nearest_at_identity: tuple | None = None   # (distance, index) of each view point at the kinematic pose


def chromaticity(colors: np.ndarray, dark: float = 0.05) -> np.ndarray:
    """rgb / (r + g + b): unchanged when a surface turns brighter or darker, which it does
    between views (the light, or a camera headlight, is not fixed to the object)."""
    c = np.asarray(colors, dtype=float)
    return c / (c.sum(axis=1, keepdims=True) + dark)


def color_features(src_colors: np.ndarray, tgt_colors: np.ndarray, mode: str, scalar: bool):
    """Colors as the registration sees them.

    rgb: as measured. chromaticity: for the 6-D distance the chromaticity vector; for
    Open3D's colored ICP -- which compares one intensity, the mean of the channels -- the
    chromaticity projected on its main axis of variation over the model (the most
    contrasted hue direction of this object), in all three channels.
    """
    if mode == "rgb":
        return src_colors, tgt_colors
    if mode != "chromaticity":
        raise ValueError(f"unknown color_mode '{mode}' (use 'rgb' or 'chromaticity')")
    cs, ct = chromaticity(src_colors), chromaticity(tgt_colors)
    if not scalar:
        return cs, ct
    mean = ct.mean(axis=0)
    cov = np.cov((ct - mean).T) if len(ct) > 3 else np.eye(3)
    axis = np.linalg.eigh(cov)[1][:, -1]
    f = lambda c: np.repeat(np.clip(0.5 + (c - mean) @ axis, 0.0, 1.0)[:, None], 3, axis=1)
    return f(cs), f(ct)


def expected_in_view(view_points: np.ndarray, model_points: np.ndarray, model_normals: np.ndarray,
                     camera: np.ndarray, margin_deg: float = 2.0, depth_margin: float = 0.05) -> int:
    """How many model voxels this view should have seen if it is placed right: inside the
    cone of the view's rays, no deeper than its farthest point, facing the camera. Many
    such voxels and no agreement = a bad frame; few = new surface (nothing to check)."""
    if len(view_points) == 0 or len(model_points) == 0:
        return 0
    rays = view_points - camera
    depth = np.linalg.norm(rays, axis=1)
    axis = (rays / depth[:, None]).mean(axis=0)
    axis /= np.linalg.norm(axis)
    half_angle = np.arccos(np.clip((rays / depth[:, None]) @ axis, -1, 1)).max() + np.radians(margin_deg)
    w = model_points - camera
    dw = np.linalg.norm(w, axis=1)
    inside = np.arccos(np.clip((w / dw[:, None]) @ axis, -1, 1)) <= half_angle
    facing = np.einsum("ij,ij->i", model_normals, -w / dw[:, None]) > 0.2
    return int(np.sum(inside & facing & (dw <= depth.max() + depth_margin)))


def centroid_shift(T: np.ndarray, centroid: np.ndarray) -> float:
    """How far T moves the point `centroid` (the view's center): the size of a correction
    independent of where the frame's origin is."""
    c = np.asarray(centroid, float)
    return float(np.linalg.norm(T[:3, :3] @ c + T[:3, 3] - c))


def observable_correction(T: np.ndarray, points: np.ndarray, normals: np.ndarray,
                          min_ratio: float) -> tuple[np.ndarray, int]:
    """T without its components along motions the surface cannot observe, and how many
    such directions there are.

    Point-to-plane information of the view's points (normals n) for a small twist about
    their centroid c: rows [((p - c) x n) / L, n], rotation scaled by the points' RMS radius
    L so both parts are lengths. An eigen-direction whose information is below `min_ratio`
    of the largest moves the points along the surface (a surface of revolution about its
    axis, a plane in itself): ICP's motion there is noise, not evidence."""
    p = np.asarray(points, float).reshape(-1, 3)
    n = np.asarray(normals, float).reshape(-1, 3)
    if len(p) < 6 or min_ratio <= 0:
        return T, 0
    c = p.mean(axis=0)
    d = p - c
    L = max(float(np.sqrt((d ** 2).sum(axis=1).mean())), 1e-6)
    J = np.hstack([np.cross(d, n) / L, n])
    w, V = np.linalg.eigh(J.T @ J / len(p))
    weak = w < min_ratio * max(w[-1], 1e-12)
    if not weak.any():
        return T, 0
    R = T[:3, :3]
    x = np.r_[Rotation.from_matrix(R).as_rotvec() * L, R @ c + T[:3, 3] - c]
    keep = V[:, ~weak]
    x = keep @ (keep.T @ x)
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(x[:3] / L).as_matrix()
    out[:3, 3] = c + x[3:] - out[:3, :3] @ c
    return out, int(weak.sum())


def make_cloud(points, colors=None, normals=None) -> o3d.geometry.PointCloud:
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=float)))
    if colors is not None:
        pcd.colors = o3d.utility.Vector3dVector(np.asarray(colors, dtype=float))
    if normals is not None:
        pcd.normals = o3d.utility.Vector3dVector(np.asarray(normals, dtype=float))
    return pcd


def ensure_normals(pcd: o3d.geometry.PointCloud, radius: float) -> o3d.geometry.PointCloud:
    """Unit normals; estimated where missing or degenerate (voxel-averaged normals can
    cancel or shrink, and point-to-plane residuals scale with the normal's length)."""
    if not pcd.has_normals() or np.any(np.linalg.norm(np.asarray(pcd.normals), axis=1) < 0.5):
        pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=30))
    pcd.normalize_normals()
    return pcd


def evaluate(source: o3d.geometry.PointCloud, target: o3d.geometry.PointCloud, T: np.ndarray,
             distance: float) -> tuple[float, float]:
    """(fitness, inlier RMSE) of source moved by T against target, within distance."""
    r = o3d.pipelines.registration.evaluate_registration(source, target, distance, T)
    return float(r.fitness), float(r.inlier_rmse)


class Registrar:
    """Register views to the model with acceptance checks and fallbacks."""

    def __init__(self, params: RegistrationParams | None = None):
        self.params = params or RegistrationParams()
        if self.params.method not in ("colored_icp", "paper_icp", "kinematic"):
            raise ValueError(f"unknown registration method '{self.params.method}' "
                             "(use 'colored_icp', 'paper_icp' or 'kinematic')")

    # -- public ---------------------------------------------------------------------
    def register(self, src_points, src_colors, src_normals, tgt_points, tgt_colors, tgt_normals,
                 camera_origin=None, allow_new_surface: bool | Callable[[], bool] = False,
                 unverified_handover: bool = False, trust_kinematics: bool = True) -> RegistrationResult:
        """Correction of the view (object frame) against the model.

        camera_origin (object frame): the model's back side (normals facing away from the
        camera) is left out -- the view cannot have seen it. allow_new_surface: a view of
        mostly unseen surface, which the model can neither confirm nor refute, keeps its
        kinematic pose instead of being refused (a callable: asked only for such a view).
        unverified_handover: the kinematic pose
        rests on a handover no view has confirmed yet (the object may have pivoted in the
        hand): the handover bounds apply to the correction. trust_kinematics False: the
        object is known to move in this grasp, so the kinematic pose is kept only with the
        stricter overlap of the wide bounds.
        """
        p = self.params
        may_allow = callable(allow_new_surface) or bool(allow_new_surface)

        def new_surface_allowed() -> bool:
            return bool(allow_new_surface()) if callable(allow_new_surface) else bool(allow_new_surface)

        tiers = self.tiers(unverified_handover)
        nearest_at_identity = None
        model_points, model_normals = np.asarray(tgt_points, float), tgt_normals
        raw_src_colors, raw_tgt_colors = np.asarray(src_colors, float), np.asarray(tgt_colors, float)
        src_colors, tgt_colors = color_features(raw_src_colors, raw_tgt_colors,
                                                p.color_mode, scalar=(p.method != "paper_icp"))
        # Only the part of the model the view can overlap matters (within the largest
        # correspondence distance): the cost per view then does not grow with the model.
        tgt_points = np.asarray(tgt_points, float)
        sp = np.asarray(src_points, float)
        # A box test first: the KD-tree query then only sees the model around the view.
        lo, hi = sp.min(axis=0) - p.target_margin, sp.max(axis=0) + p.target_margin
        cand = np.flatnonzero(np.all((tgt_points >= lo) & (tgt_points <= hi), axis=1))
        if camera_origin is not None and tgt_normals is not None and len(cand):
            n = np.asarray(tgt_normals, float)[cand]
            to_cam = np.asarray(camera_origin, float) - tgt_points[cand]
            cand = cand[np.einsum("ij,ij->i", n, to_cam) > -0.3 * np.linalg.norm(to_cam, axis=1)]
        near = np.zeros(len(tgt_points), bool)
        if len(cand):
            d, _ = cKDTree(sp).query(tgt_points[cand], distance_upper_bound=p.target_margin)
            near[cand[np.isfinite(d)]] = True
        tgt_tree = cKDTree(tgt_points[near]) if near.any() else None
        src = make_cloud(sp, src_colors, src_normals)
        icp_src = src
        if p.overlap_normal_cos > -1 and src_normals is not None and tgt_normals is not None and near.sum() >= 10:
            # New surface next to the model (a face seen for the first time) has no true
            # correspondence, only the model's edge: matched to it, it drags the view along
            # the seen faces. ICP gets the view points with a model point of a similar normal nearby.
            tn = np.asarray(tgt_normals, float)[near]
            dd, ii = tgt_tree.query(sp, k=4, distance_upper_bound=p.max_correspondence[0])
            if p.eval_distance <= p.max_correspondence[0]:
                nearest_at_identity = (dd[:, 0], ii[:, 0])
            ok = np.isfinite(dd)
            ii = np.minimum(ii, len(tn) - 1)
            dots = np.einsum("ij,ikj->ik", np.asarray(src_normals, float), tn[ii])
            sel = np.any(ok & (dots > p.overlap_normal_cos), axis=1)
            if sel.sum() >= 50:
                icp_src = make_cloud(sp[sel], np.asarray(src_colors)[sel], np.asarray(src_normals, float)[sel])
        tgt = make_cloud(tgt_points[near], np.asarray(tgt_colors)[near],
                         None if tgt_normals is None else np.asarray(tgt_normals)[near])
        # What the acceptance checks compare: positions, and the measured colors' chromaticity.
        # Corrections are measured where the view is: a small rotation about the object
        # moves the object frame's origin (the first hand, ~16 cm away) by centimeters.
        prob = RegistrationProblem(tuple(tiers), sp.reshape(-1, 3).mean(axis=0), trust_kinematics, src, icp_src,
                                   tgt, tgt_tree, sp, chromaticity(raw_src_colors),
                                   chromaticity(raw_tgt_colors[near]), nearest_at_identity)
        if len(tgt.points) < 10:
            if may_allow and camera_origin is not None and model_normals is not None and expected_in_view(
                    np.asarray(src_points, float), model_points, np.asarray(model_normals, float),
                    np.asarray(camera_origin, float)) < p.min_expected_points and new_surface_allowed():
                return RegistrationResult(True, "kinematic", np.eye(4), 0.0, 0.0,
                                          "kinematic pose kept: the view shows only new surface",
                                          decision=NEW_SURFACE, reasons=(Reason(
                                              "new_surface", "the model has no points near the view and few "
                                              "of its voxels are in view: only new surface"),))
            return RegistrationResult(False, "none", message="the model has no points near this view",
                                      decision=NO_OVERLAP,
                                      reasons=(Reason("overlap", "the model has no points near this view"),))
        ensure_normals(tgt, p.normal_radius_factor * p.voxel_sizes[-1])
        if p.method == "kinematic":   # baseline: trust the kinematics, never reject
            fit, rmse = evaluate(src, tgt, np.eye(4), p.eval_distance)
            return RegistrationResult(True, "kinematic", np.eye(4), fit, rmse, "kinematic pose (no registration)",
                                      decision=BASELINE,
                                      reasons=(Reason("method", "method 'kinematic': no registration, no checks"),))
        # A view of mostly new surface (possible for the first view after a handover) gives
        # registration little to hold on to: a geometric fallback would slide along it.
        new_surface = None
        if may_allow and camera_origin is not None and model_normals is not None:
            n_exp = expected_in_view(np.asarray(src_points, float), model_points, np.asarray(model_normals, float),
                                     np.asarray(camera_origin, float))
            if n_exp < max(p.min_expected_points, 0.2 * len(src_points)) and new_surface_allowed():
                new_surface = n_exp
        order = [p.method] + (["point_to_plane", "kinematic"] if p.fallbacks and new_surface is None else [])
        attempts = []
        for method in order:
            try:
                T = self._run(method, prob.icp_src, tgt)
            except RuntimeError as exc:  # Open3D raises on degenerate input
                attempts.append(Attempt(method, np.eye(4), 0.0, 0.0, False, (Reason("icp", f"failed: {exc}", method),)))
                continue
            a = self._check(method, prob, T)
            if unverified_handover and method == p.method and method != "paper_icp" \
                    and a.fitness < p.handover_restart_below:
                T, a = self._restarted(method, prob, T, a)
            if a.accepted and method != "kinematic":
                # ICP can slide along flat or symmetric surfaces onto a wrong overlap (more
                # overlap, not the right one): the colors then disagree. A move away from
                # the kinematic pose must not make colors worse, and a purely geometric one
                # must also clearly improve the overlap.
                kin = self._check("kinematic", prob, np.eye(4))
                if kin.fitness > 0 and a.color_residual > kin.color_residual + p.max_color_worsening:
                    a = dataclasses.replace(a, accepted=False, reasons=(Reason(
                        "colors", f"colors agree worse than at the kinematic pose ({a.color_residual:.3f} vs "
                                  f"{kin.color_residual:.3f})", method),))
                elif method == "point_to_plane" and kin.accepted and a.fitness < kin.fitness + p.min_fitness_gain:
                    a = dataclasses.replace(a, accepted=False, reasons=(Reason(
                        "gain", f"fitness {a.fitness:.2f} not better than the kinematic pose's {kin.fitness:.2f}",
                        method),))
            attempts.append(a)
            if a.accepted:
                observed = T
                if src_normals is not None and p.min_observability > 0:
                    observed = observable_correction(T, src_points, src_normals, p.min_observability)[0]
                return RegistrationResult(True, method, T, a.fitness, a.rmse,
                                          self._summary(attempts), attempts, observed, slip=a.tier == "slip",
                                          decision=ACCEPTED, tier=a.tier,
                                          reasons=(self._acceptance(a),) + self._refusals(attempts))
        if new_surface is not None:
            fit, rmse = evaluate(src, tgt, np.eye(4), p.eval_distance)
            return RegistrationResult(True, "kinematic", np.eye(4), fit, rmse,
                                      f"kinematic pose kept: mostly new surface ({new_surface} model voxels "
                                      f"expected in view, nothing to check against); " + self._summary(attempts),
                                      attempts, decision=NEW_SURFACE,
                                      reasons=(Reason("new_surface", f"{new_surface} model voxels expected in view: "
                                                      "mostly new surface, nothing to check against"),)
                                      + self._refusals(attempts))
        best = max(attempts, key=lambda a: a.fitness)
        return RegistrationResult(False, best.method, best.transformation, best.fitness, best.rmse,
                                  "view disagrees with the model: " + self._summary(attempts), attempts,
                                  decision=DISAGREES, reasons=self._refusals(attempts))

    def tiers(self, unverified_handover: bool) -> list:
        """The bounds a correction is checked against, in order: the handover's (and a larger
        turn needing a clearly better fit) when the kinematic pose rests on an unconfirmed
        handover, else the normal ones (and the slip tier when on)."""
        p = self.params
        wide_fit = max(p.min_fitness, p.handover_min_fitness)
        if unverified_handover:
            return [Tier("handover", p.handover_max_translation, p.handover_max_rotation_deg, wide_fit, 0.0),
                    Tier("turn", p.handover_max_translation, p.handover_turn_max_rotation_deg, wide_fit,
                         p.handover_turn_min_gain)]
        tiers = [Tier("normal", p.max_translation, p.max_rotation_deg, p.min_fitness, 0.0)]
        if p.slip_min_gain > 0:
            tiers.append(Tier("slip", p.handover_max_translation, p.handover_max_rotation_deg, wide_fit,
                              p.slip_min_gain))
        return tiers

    def _restarted(self, method: str, prob: RegistrationProblem, T: np.ndarray,
                   a: Attempt) -> tuple[np.ndarray, Attempt]:
        """The best accepted fit of ICP from turns about the view's centroid
        (handover_restart_deg, about three axes each way) when it clearly beats the fit from
        the kinematic pose: after a push or a handover the object may have turned far, and
        ICP from where it was stops short."""
        p = self.params
        best = None
        c = prob.centroid
        for deg in p.handover_restart_deg:
            for axis in np.vstack([np.eye(3), -np.eye(3)]):
                S = np.eye(4)
                S[:3, :3] = Rotation.from_rotvec(np.radians(deg) * axis).as_matrix()
                S[:3, 3] = c - S[:3, :3] @ c
                try:
                    U = self.multiscale_icp(prob.icp_src, prob.tgt, colored=(method == "colored_icp"), init=S)
                except RuntimeError:
                    continue
                b = self._check(method, prob, U)
                if b.accepted and (best is None or b.fitness > best[1].fitness):
                    best = (U, b)
        if best is None or best[1].fitness < a.fitness + p.handover_restart_min_gain:
            return T, a
        return best

    # -- methods --------------------------------------------------------------------
    def _run(self, method: str, src, tgt) -> np.ndarray:
        if method == "kinematic":
            return np.eye(4)
        if method == "paper_icp":
            return self.paper_icp(src, tgt)
        return self.multiscale_icp(src, tgt, colored=(method == "colored_icp"))

    def multiscale_icp(self, src, tgt, colored: bool, init: np.ndarray | None = None) -> np.ndarray:
        reg = o3d.pipelines.registration
        p = self.params
        T = np.eye(4) if init is None else init.copy()
        for i, (voxel, dmax, iters) in enumerate(zip(p.voxel_sizes, p.max_correspondence, p.iterations)):
            s = src.voxel_down_sample(voxel) if voxel > p.voxel_sizes[-1] else src
            t = tgt.voxel_down_sample(voxel) if voxel > p.voxel_sizes[-1] else tgt
            ensure_normals(t, p.normal_radius_factor * voxel)
            crit = reg.ICPConvergenceCriteria(relative_fitness=1e-6, relative_rmse=1e-6, max_iteration=int(iters))
            if len(s.points) < 6 or len(t.points) < 6:
                continue
            if colored:
                k = float(p.tukey_k[i]) if i < len(p.tukey_k) else 0.0
                est = (reg.TransformationEstimationForColoredICP(p.lambda_geometric, reg.TukeyLoss(k=k)) if k > 0
                       else reg.TransformationEstimationForColoredICP(lambda_geometric=p.lambda_geometric))
                r = reg.registration_colored_icp(s, t, dmax, T, est, crit)
            else:
                r = reg.registration_icp(s, t, dmax, T, reg.TransformationEstimationPointToPlane(), crit)
            T = np.asarray(r.transformation).copy()
        return T

    def paper_icp(self, src, tgt, init: np.ndarray | None = None) -> np.ndarray:
        """Downhill simplex on the thresholded sum of 6-D nearest-neighbour distances."""
        p = self.params
        w = np.sqrt(p.paper_color_weight)
        tp, tc = np.asarray(tgt.points), np.asarray(tgt.colors)
        tree = cKDTree(np.hstack([tp, w * tc]))
        sp, sc = np.asarray(src.points), np.asarray(src.colors)
        if len(sp) > p.paper_max_points:  # a fixed subsample: deterministic, and cost bounded
            idx = np.random.default_rng(0).choice(len(sp), p.paper_max_points, replace=False)
            sp, sc = sp[idx], sc[idx]
        wc = w * sc
        T0 = np.eye(4) if init is None else init.copy()
        centroid = transform_points(T0, sp).mean(axis=0)

        def pose(x):
            # Rotation about the source centroid keeps rotation and translation decoupled.
            R = from_rotvec_translation(x[:3], np.zeros(3))
            C, Ci = np.eye(4), np.eye(4)
            C[:3, 3], Ci[:3, 3] = centroid, -centroid
            return from_rotvec_translation(np.zeros(3), x[3:]) @ C @ R @ Ci @ T0

        x = np.zeros(6)
        for thr, (dt, dr) in zip(p.paper_thresholds, p.paper_simplex):
            def cost(x, thr=thr):
                q = transform_points(pose(x), sp)
                d, _ = tree.query(np.hstack([q, wc]), distance_upper_bound=thr)
                # Points without a neighbour under the threshold count as the threshold:
                # a plain "sum of distances under the threshold" is minimized by matching nothing.
                return float(np.minimum(d, thr).sum())
            simplex = np.tile(x, (7, 1))
            for k in range(6):
                simplex[k + 1, k] += dr if k < 3 else dt
            r = minimize(cost, x, method="Nelder-Mead",
                         options=dict(initial_simplex=simplex, maxfev=p.paper_max_evaluations,
                                      xatol=1e-5, fatol=1e-6 * len(sp)))
            x = r.x
        return pose(x)

    def relocate(self, src_points, src_colors, src_normals, tgt_points, tgt_colors, tgt_normals) -> RegistrationResult:
        """Where an object is that moved in the hand past every bound, from several views of
        the grasp (placed by kinematics: consistent among themselves, all off by the same
        motion). ICP against the whole model from 120 rotations spread over SO(3) (the
        icosahedral group and a copy turned 22 deg), centroids aligned, at the coarse scale;
        the best few are refined at every scale; the best fit must reach
        relocate_min_fitness. Deterministic: the starts are fixed."""
        p = self.params
        sp, tp = np.asarray(src_points, float), np.asarray(tgt_points, float)
        fs, ft = color_features(np.asarray(src_colors, float), np.asarray(tgt_colors, float), p.color_mode,
                                scalar=True)
        src = make_cloud(sp, fs, src_normals)
        tgt = ensure_normals(make_cloud(tp, ft, tgt_normals), p.normal_radius_factor * p.voxel_sizes[-1])
        tree = cKDTree(tp)

        def fitness(T):
            d, _ = tree.query(transform_points(T, sp), distance_upper_bound=p.eval_distance)
            ok = np.isfinite(d)
            return float(ok.mean()), float(np.sqrt(np.mean(d[ok] ** 2))) if ok.any() else 0.0

        kin_fit = fitness(np.eye(4))[0]
        group = Rotation.create_group("I")
        starts = Rotation.concatenate([group, group * Rotation.from_rotvec([0.22, 0.22, 0.22])])
        cs, ct = sp.mean(axis=0), tp.mean(axis=0)
        coarse = RegistrationParams(**{**p.__dict__, "voxel_sizes": p.voxel_sizes[:1],
                                       "max_correspondence": p.max_correspondence[:1],
                                       "iterations": p.iterations[:1], "tukey_k": p.tukey_k[:1]})
        rough = Registrar(coarse)
        v0 = p.voxel_sizes[0]
        src_c = src.voxel_down_sample(v0)
        tgt_c = ensure_normals(tgt.voxel_down_sample(v0), p.normal_radius_factor * v0)
        results = []
        for R in starts.as_matrix():
            T0 = np.eye(4)
            T0[:3, :3], T0[:3, 3] = R, ct - R @ cs
            try:
                T = rough.multiscale_icp(src_c, tgt_c, colored=True, init=T0)
            except RuntimeError:
                continue
            if np.all(np.isfinite(T)):
                results.append((fitness(T)[0], T))
        results.sort(key=lambda r: -r[0])
        best = None
        for _, T in results[:max(p.relocate_refine, 1)]:
            try:
                U = self.multiscale_icp(src, tgt, colored=True, init=T)
            except RuntimeError:
                continue
            fit, rmse = fitness(U)
            if best is None or fit > best[0]:
                best = (fit, rmse, U)
        if best is None:
            return RegistrationResult(False, "relocate", message="no start converged", decision=NOT_RELOCATED,
                                      reasons=(Reason("icp", "no start converged", "relocate"),))
        fit, rmse, T = best
        reasons = []
        if fit < p.relocate_min_fitness:
            reasons.append(Reason("fitness", f"fitness {fit:.2f} < {p.relocate_min_fitness:.2f}", "relocate"))
        if fit < kin_fit + p.min_fitness_gain:
            reasons.append(Reason("gain", f"fitness {fit:.2f} not better than the kinematic pose's {kin_fit:.2f}",
                                  "relocate"))
        if rmse > p.max_rmse:
            reasons.append(Reason("rmse", f"rmse {rmse * 1000:.2f} mm > {p.max_rmse * 1000:.2f} mm", "relocate"))
        msg = (f"fitness {fit:.2f} (kinematic {kin_fit:.2f}), rmse {rmse * 1000:.2f} mm, turn "
               f"{np.degrees(rotation_angle(T)):.0f} deg, center moved {centroid_shift(T, cs) * 1000:.0f} mm")
        if not reasons:
            return RegistrationResult(True, "relocate", T, fit, rmse, msg, decision=RELOCATED,
                                      reasons=(Reason("relocate", msg, "relocate"),))
        return RegistrationResult(False, "relocate", T, fit, rmse,
                                  msg + " rejected (" + "; ".join(r.text for r in reasons) + ")",
                                  decision=NOT_RELOCATED, reasons=tuple(reasons))

    # -- acceptance -----------------------------------------------------------------
    def _check(self, method: str, prob: RegistrationProblem, T: np.ndarray) -> Attempt:
        """T checked against the first tier whose bounds hold it (the kinematic pose: against
        the overlap it needs), with the reasons it fails, if any."""
        p = self.params
        if not np.all(np.isfinite(T)):
            return Attempt(method, T, 0.0, 0.0, False, (Reason("finite", "non-finite transformation", method),))
        tiers = prob.tiers
        fit, rmse, cres = self._agreement(prob, T)
        dt = centroid_shift(T, prob.centroid)
        dr = np.degrees(rotation_angle(T))
        reasons, name = [], ""
        if method == "kinematic":
            min_fit = p.min_fitness if prob.trust_kinematics else max(p.min_fitness, p.handover_min_fitness)
        else:
            tier = next((t for t in tiers if dt <= t.max_translation and dr <= t.max_rotation_deg), None)
            if tier is None:
                max_t = max(t.max_translation for t in tiers)
                max_r = max(t.max_rotation_deg for t in tiers)
                if dt > max_t:
                    reasons.append(Reason("translation", f"correction {dt * 1000:.1f} mm > {max_t * 1000:.1f} mm",
                                          method))
                if dr > max_r:
                    reasons.append(Reason("rotation", f"rotation {dr:.1f} deg > {max_r:.1f} deg", method))
                min_fit = tiers[0].min_fitness
            else:
                min_fit, gain, name = tier.min_fitness, tier.min_gain, tier.name
                if gain > 0:
                    kin_fit = self._agreement(prob, np.eye(4))[0]
                    if fit < kin_fit + gain:
                        base = tiers[0]
                        past = (f"rotation {dr:.1f} deg > {base.max_rotation_deg:.1f} deg"
                                if dr > base.max_rotation_deg
                                else f"correction {dt * 1000:.1f} mm > {base.max_translation * 1000:.1f} mm")
                        reasons.append(Reason("gain", f"{past} and fitness {fit:.2f} not {gain:.2f} above the "
                                                      f"kinematic pose's {kin_fit:.2f}", method))
        if fit < min_fit:
            reasons.append(Reason("fitness", f"fitness {fit:.2f} < {min_fit:.2f}", method))
        if fit > 0 and rmse > p.max_rmse:
            reasons.append(Reason("rmse", f"rmse {rmse * 1000:.2f} mm > {p.max_rmse * 1000:.2f} mm", method))
        return Attempt(method, T, fit, rmse, not reasons, tuple(reasons), cres, name, dt, dr, min_fit)

    def _agreement(self, prob: RegistrationProblem, T: np.ndarray) -> tuple[float, float, float]:
        """(fitness, inlier RMSE, mean chromaticity L1 difference of the inlier pairs) at T."""
        if prob.tree is None:
            return 0.0, 0.0, 0.0
        nn = prob.nearest_at_identity
        if nn is not None and np.array_equal(T, np.eye(4)):
            # The kinematic pose: the overlap query already found every point's nearest neighbour.
            d, idx = nn
            d = np.where(d <= self.params.eval_distance, d, np.inf)
        else:
            d, idx = prob.tree.query(transform_points(T, prob.points), distance_upper_bound=self.params.eval_distance)
        ok = np.isfinite(d)
        if not ok.any():
            return 0.0, 0.0, 0.0
        fit, rmse = float(ok.mean()), float(np.sqrt(np.mean(d[ok] ** 2)))
        cres = float(np.abs(prob.src_chroma[ok] - prob.tgt_chroma[idx[ok]]).sum(axis=1).mean())
        return fit, rmse, cres

    @staticmethod
    def _acceptance(a: Attempt) -> Reason:
        """Why an accepted attempt passed: the bounds that held it (the kinematic pose: its overlap)."""
        if not a.tier:
            return Reason("fitness", f"the kinematic pose overlaps the model: fitness {a.fitness:.2f} >= "
                                     f"{a.min_fitness:.2f}", a.method)
        return Reason("bounds", f"correction {a.shift * 1000:.1f} mm / {a.turn_deg:.1f} deg within the {a.tier} "
                                f"bounds, fitness {a.fitness:.2f} >= {a.min_fitness:.2f}", a.method)

    @staticmethod
    def _refusals(attempts) -> tuple:
        """The reasons of every refused attempt, in order."""
        return tuple(r for a in attempts if not a.accepted for r in a.reasons)

    @staticmethod
    def _summary(attempts) -> str:
        parts = []
        for a in attempts:
            s = f"{a.method}: fitness {a.fitness:.2f} rmse {a.rmse * 1000:.2f} mm"
            if not a.accepted:
                s += f" rejected ({a.reason})"
            parts.append(s)
        return "; ".join(parts)
