# Parameters of perception_node (ros2 run regrasp_perception perception_node
#   --ros-args --params-file config/perception.yaml). Defaults = PerceptionConfig.
regrasp_perception:
  ros__parameters:
    # Voxel map resolution (m): constant density of P and P_i.
    voxel_size: 0.003
    # Points nearer than this to the sensor are dropped (m).
    min_range: 0.1
    # Points farther than this from the sensor are dropped (m).
    max_range: 2.0
    # Keep only points within this distance of the expected object center (m).
    crop_radius: 0.2
    # Points closer than this to the robot's collision geometry are removed (m).
    self_filter_padding: 0.008
    # Regex of the links whose collision geometry the self filter removes.
    self_filter_links: ".*"
    # Radius outlier removal: minimum neighbours (0 disables).
    outlier_neighbors: 3
    # Radius outlier removal: radius in voxels.
    outlier_radius_factor: 2.5
    # A view with fewer object points after filtering is rejected.
    min_view_points: 50
    # Update ratio: a P_i voxel with a P voxel this near (voxels) is not new.
    novelty_radius_voxels: 1
    # Warn when AddView's camera_pose differs more from kinematics (m).
    camera_pose_tolerance: 0.01
    # Apply each accepted registration correction to the hand-in-object pose.
    update_hand_from_registration: true
    # Surface reconstruction for SaveModel: poisson or ball_pivoting.
    mesh_method: "poisson"
    # Octree depth of the Poisson reconstruction.
    poisson_depth: 8
    # Publish every model-changing request on the recording topics (for bags).
    publish_recording: true
    # Publish the model cloud after each change.
    publish_model: true
    registration:
      # Registration: colored_icp (Open3D) or paper_icp (6-D distance + downhill simplex).
      method: "colored_icp"
      # Multi-scale ICP voxel sizes, coarse to fine (m).
      voxel_sizes: [0.009, 0.005, 0.003]
      # Multi-scale ICP correspondence distances (m).
      max_correspondence: [0.02, 0.01, 0.006]
      # Multi-scale ICP iterations per scale.
      iterations: [25, 15, 10]
      # Colored ICP weight of the geometric term (0..1).
      lambda_geometric: 0.968
      # Normal estimation radius in voxels.
      normal_radius_factor: 2.5
      # Distance for the fitness/RMSE acceptance check (m).
      eval_distance: 0.006
      # Accept a registration only above this fitness (0..1).
      min_fitness: 0.3
      # Accept a registration only below this inlier RMSE (m).
      max_rmse: 0.0035
      # Largest plausible correction of the kinematic pose (m).
      max_translation: 0.02
      # Largest plausible rotation correction (deg).
      max_rotation_deg: 8.0
      # On failure try point-to-plane ICP, then the kinematic pose.
      fallbacks: true
      # Model crop around the view for registration (m).
      target_margin: 0.03
      # Paper ICP: alpha, weight of RGB in the 6-D distance (m^2).
      paper_color_weight: 0.001
      # Paper ICP: distance threshold of each simplex stage (m).
      paper_thresholds: [0.012, 0.005]
      # Paper ICP: initial simplex steps, (translation m, rotation rad) per stage, flattened.
      paper_simplex: [0.006, 0.05, 0.002, 0.015]
      # Paper ICP: view points used (fixed subsample).
      paper_max_points: 600
      # Paper ICP: cost evaluations per simplex stage.
      paper_max_evaluations: 600
