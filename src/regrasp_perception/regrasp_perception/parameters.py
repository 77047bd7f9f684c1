"""Parameters of perception_node: descriptions, units and ranges of the core's config.

The defaults are PerceptionConfig's (and NODE_ONLY's); this module adds what ROS needs to
declare and police them (parameter_spec.Param). Kept apart from the node (no rclpy) so
tests can check config/perception.yaml against the defaults without a ROS graph. Every
parameter is read when the node starts except the publish_* switches.
"""
from __future__ import annotations

from regrasp_sim.parameter_spec import Param, render_yaml, ros_value

from .core.model_builder import PerceptionConfig

NODE_NAME = "regrasp_perception"
NODE_ONLY = {"publish_recording": True, "publish_model": True, "follow_recording": False}

DESCRIPTIONS = {
    "voxel_size": "Voxel map resolution (m): constant density of P and P_i.",
    "min_range": "Points nearer than this to the sensor are dropped (m).",
    "max_range": "Points farther than this from the sensor are dropped (m).",
    "crop_radius": "Keep only points within this distance of the expected object center (m).",
    "self_filter_padding": "Points closer than this to the robot's collision geometry are removed (m).",
    "self_filter_contact_padding": "Padding of the fingertips that touch the object (m): small, or the object near the pads is lost.",
    "self_filter_contact_links": "Regex of the links touching the object (fingertips), padded by self_filter_contact_padding.",
    "self_filter_register_hand": "Fit the holding hand's pose to the points around it before filtering (bounded correction).",
    "self_filter_links": "Regex of the links whose collision geometry the self filter removes.",
    "outlier_neighbors": "Radius outlier removal: minimum neighbours (0 disables).",
    "outlier_radius_factor": "Radius outlier removal: radius in voxels.",
    "min_view_points": "A view with fewer object points after filtering is rejected.",
    "novelty_radius_voxels": "Update ratio: a P_i voxel with a P voxel this near (voxels) is not new.",
    "hand_remnant_radius": "After a handover, view points this near the holding hand that no earlier grasp saw are dropped as robot remnants (m, 0 = off).",
    "camera_pose_tolerance": "Warn when AddView's camera_pose differs more from kinematics (m).",
    "update_hand_from_registration": "The first registered view after a handover (or a suspected push) corrects the hand-in-object pose.",
    "new_surface_in_any_view": "A view of mostly unseen surface (few model voxels in its view cone) keeps its kinematic pose in any grasp; false: only the first view after a handover.",
    "new_surface_min_adjacent": "... provided this fraction of its points lies within 2 cm of the model (new surface of the object borders what was seen; a shifted frame does not).",
    "relocate_after_views": "After a handover or a suspected push, this many refused views in a row are registered together against the model from rotations all over SO(3): the object moved past every bound but held still since (0 = off).",
    "pushed_grasp_keeps_bounds": "After a suspected push (a failed handover attempt), the rest of the grasp is registered like a re-located one: handover bounds, the hand follows each correction whole, the kinematic pose needs a clear overlap.",
    "hand_follow_fraction": "Within a grasp, the fraction of each registered view's observed correction the hand-in-object pose follows (1: all, which carries each view's kinematic error to the next; 0: none, a slip is not tracked).",
    "mesh_method": "Surface reconstruction for SaveModel: poisson or ball_pivoting.",
    "poisson_depth": "Octree depth of the Poisson reconstruction.",
    "registration.method": "Registration: colored_icp (Open3D) or paper_icp (6-D distance + downhill simplex).",
    "registration.voxel_sizes": "Multi-scale ICP voxel sizes, coarse to fine (m).",
    "registration.max_correspondence": "Multi-scale ICP correspondence distances (m).",
    "registration.iterations": "Multi-scale ICP iterations per scale.",
    "registration.lambda_geometric": "Colored ICP weight of the geometric term (0..1).",
    "registration.color_mode": "Color used by registration: chromaticity (shading-invariant, default) or rgb.",
    "registration.normal_radius_factor": "Normal estimation radius in voxels.",
    "registration.eval_distance": "Distance for the fitness/RMSE acceptance check (m).",
    "registration.min_fitness": "Accept a registration only above this fitness (0..1).",
    "registration.min_fitness_gain": "Point-to-plane fallback: fitness gain over the kinematic pose needed to move away from it.",
    "registration.max_color_worsening": "A correction may not worsen the mean chromaticity difference of matched points by more (L1).",
    "registration.max_rmse": "Accept a registration only below this inlier RMSE (m).",
    "registration.max_translation": "Largest plausible correction of the kinematic pose, measured at the view's centroid (m).",
    "registration.max_rotation_deg": "Largest plausible rotation correction (deg).",
    "registration.handover_max_translation": "Same, until a view of a new grasp has confirmed the handover pose (m).",
    "registration.handover_max_rotation_deg": "Same for the rotation (deg): the object can pivot in the taking hand.",
    "registration.handover_min_fitness": "Fitness needed to accept a correction within the wider handover bounds.",
    "registration.handover_turn_max_rotation_deg": "Largest rotation after a handover (deg) accepted with the stronger overlap below: the object can turn far in the taking hand.",
    "registration.handover_turn_min_gain": "A rotation beyond handover_max_rotation_deg must fit better than the kinematic pose by this fitness.",
    "registration.relocate_min_fitness": "Re-locating (the refused views of a grasp together): the best fit must reach this fitness.",
    "registration.relocate_refine": "Re-locating: this many best coarse starts are refined at every scale.",
    "registration.handover_restart_below": "Under the handover bounds, a fit from the kinematic pose below this fitness is tried again from turns about the view (0 = off); the best fit is kept.",
    "registration.handover_restart_deg": "Turns (deg) of those restarts, about three axes each way through the view's centroid.",
    "registration.handover_restart_min_gain": "A restart replaces the fit from the kinematic pose only when its fitness is higher by this much.",
    "registration.fallbacks": "On failure try point-to-plane ICP, then the kinematic pose.",
    "registration.slip_min_gain": "Within a grasp, a correction past the normal bounds but within the handover bounds is a slip (the hand's pose follows it whole) when it fits better than the kinematic pose by this fitness (0 = off).",
    "registration.min_expected_points": "A view that should show fewer model voxels is new surface: its kinematic pose is kept.",
    "registration.min_observability": "The hand's pose follows a correction only along motions the view observes with at least this fraction of the strongest (0 = all of it).",
    "registration.target_margin": "Model crop around the view for registration (m).",
    "registration.tukey_k": "Colored ICP robust (Tukey) kernel width per scale (m, 0 = plain least squares).",
    "registration.overlap_normal_cos": "ICP uses only view points with a model point of a normal within this cosine nearby (new surface beside the model would drag the view along its edge; -1 = all points).",
    "registration.paper_color_weight": "Paper ICP: alpha, weight of RGB in the 6-D distance (m^2).",
    "registration.paper_thresholds": "Paper ICP: distance threshold of each simplex stage (m).",
    "registration.paper_simplex": "Paper ICP: initial simplex steps, (translation m, rotation rad) per stage, flattened.",
    "registration.paper_max_points": "Paper ICP: view points used (fixed subsample).",
    "registration.paper_max_evaluations": "Paper ICP: cost evaluations per simplex stage.",
    "publish_recording": "Publish every model-changing request on the recording topics (for bags).",
    "publish_model": "Publish the model cloud after each change.",
    "follow_recording": "Build the model from the recording topics (a `ros2 bag play` of a session bag) with the "
                        "session's recorded configuration, instead of from requests; the node then publishes no "
                        "recording of its own. Read only.",
}


UNIT_M, FRACTION = "m", ""
# name: (unit, range or choices); absent: a boolean or a free string.
RULES = {
    "voxel_size": (UNIT_M, (0.0005, 0.05)),
    "min_range": (UNIT_M, (0.0, 10.0)),
    "max_range": (UNIT_M, (0.01, 10.0)),
    "crop_radius": (UNIT_M, (0.01, 2.0)),
    "self_filter_padding": (UNIT_M, (0.0, 0.1)),
    "self_filter_contact_padding": (UNIT_M, (0.0, 0.1)),
    "outlier_neighbors": ("", (0, 1000)),
    "outlier_radius_factor": ("voxels", (0.5, 50.0)),
    "min_view_points": ("", (1, 10000000)),
    "novelty_radius_voxels": ("voxels", (0, 100)),
    "hand_remnant_radius": (UNIT_M, (0.0, 0.1)),
    "camera_pose_tolerance": (UNIT_M, (0.0, 1.0)),
    "hand_follow_fraction": (FRACTION, (0.0, 1.0)),
    "new_surface_min_adjacent": (FRACTION, (0.0, 1.0)),
    "relocate_after_views": ("", (0, 100)),
    "mesh_method": ("", ("poisson", "ball_pivoting")),
    "poisson_depth": ("", (4, 14)),
    "registration.method": ("", ("colored_icp", "paper_icp")),
    "registration.voxel_sizes": (UNIT_M, (0.0005, 0.05)),
    "registration.max_correspondence": (UNIT_M, (0.0005, 0.2)),
    "registration.iterations": ("", (1, 1000)),
    "registration.tukey_k": (UNIT_M, (0.0, 0.2)),
    "registration.lambda_geometric": (FRACTION, (0.0, 1.0)),
    "registration.color_mode": ("", ("chromaticity", "rgb")),
    "registration.normal_radius_factor": ("voxels", (0.5, 50.0)),
    "registration.eval_distance": (UNIT_M, (0.0005, 0.1)),
    "registration.min_fitness": (FRACTION, (0.0, 1.0)),
    "registration.min_fitness_gain": (FRACTION, (0.0, 1.0)),
    "registration.max_color_worsening": ("L1", (0.0, 3.0)),
    "registration.max_rmse": (UNIT_M, (0.0, 0.1)),
    "registration.max_translation": (UNIT_M, (0.0, 1.0)),
    "registration.max_rotation_deg": ("deg", (0.0, 180.0)),
    "registration.handover_max_translation": (UNIT_M, (0.0, 1.0)),
    "registration.handover_max_rotation_deg": ("deg", (0.0, 180.0)),
    "registration.handover_min_fitness": (FRACTION, (0.0, 1.0)),
    "registration.handover_turn_max_rotation_deg": ("deg", (0.0, 180.0)),
    "registration.handover_turn_min_gain": (FRACTION, (0.0, 1.0)),
    "registration.slip_min_gain": (FRACTION, (0.0, 1.0)),
    "registration.relocate_min_fitness": (FRACTION, (0.0, 1.0)),
    "registration.relocate_refine": ("", (1, 100)),
    "registration.handover_restart_below": (FRACTION, (0.0, 1.0)),
    "registration.handover_restart_deg": ("deg", (0.0, 180.0)),
    "registration.handover_restart_min_gain": (FRACTION, (0.0, 1.0)),
    "registration.min_expected_points": ("", (0, 10000000)),
    "registration.target_margin": (UNIT_M, (0.0, 1.0)),
    "registration.overlap_normal_cos": ("", (-1.0, 1.0)),
    "registration.min_observability": (FRACTION, (0.0, 1.0)),
    "registration.paper_color_weight": ("m^2", (0.0, 1.0)),
    "registration.paper_thresholds": (UNIT_M, (0.0001, 0.2)),
    "registration.paper_simplex": ("m, rad", (0.0, 1.0)),
    "registration.paper_max_points": ("", (10, 1000000)),
    "registration.paper_max_evaluations": ("", (10, 1000000)),
}
DYNAMIC = {"publish_recording", "publish_model"}   # read at each use; the rest at start


def _param(name: str, default) -> Param:
    unit, rule = RULES.get(name, ("", None))
    choices = rule if rule and isinstance(rule[0], str) else ()
    return Param(name=name, default=default, description=DESCRIPTIONS[name], unit=unit,
                 range=None if choices else rule, choices=choices, dynamic=name in DYNAMIC, field=name)


def relations(v: dict) -> list[str]:
    """Rules between parameters (each value alone is checked by its range)."""
    out = []
    if v["min_range"] >= v["max_range"]:
        out.append(f"min_range {v['min_range']} is not below max_range {v['max_range']}")
    scales = {k: len(v[f"registration.{k}"]) for k in ("voxel_sizes", "max_correspondence", "iterations",
                                                       "tukey_k")}
    if len(set(scales.values())) > 1:
        out.append("registration.voxel_sizes, max_correspondence, iterations and tukey_k need one value per "
                   f"scale each (got {scales})")
    stages = len(v["registration.paper_thresholds"])
    if len(v["registration.paper_simplex"]) != 2 * stages:
        out.append(f"registration.paper_simplex needs 2 values (translation, rotation) per stage of "
                   f"paper_thresholds ({stages} stages)")
    return out


def defaults() -> dict:
    """Every parameter with its default, in ROS form (flat names, flat lists)."""
    out = {k: ros_value(v) for k, v in PerceptionConfig().to_flat().items()}
    out.update(NODE_ONLY)
    return out


PARAMS = [_param(k, v) for k, v in defaults().items()]


def render() -> str:
    return render_yaml(NODE_NAME, PARAMS, [
        "Parameters of perception_node with their defaults (PerceptionConfig), generated by",
        "python -m regrasp_executive.tools.write_parameters (test_parameters.py checks it is current).",
        "Reference: docs/parameters.md."])
