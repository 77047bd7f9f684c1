# Parameters of sim_node with their defaults, generated from regrasp_sim/parameters.py by
# python -m regrasp_executive.tools.write_parameters (test_config.py checks it is current).
# Reference: docs/parameters.md.
regrasp_sim:
  ros__parameters:
    # Physics timestep; contact solref follows as 2 x timestep (the pair that holds objects in the pinch). (s; range [0.0001, 0.01]; read-only)
    timestep: 0.002
    # Sim/wall speed when nothing is commanded (saves CPU); 0 = unlimited. (range [0.0, 1000.0]; can change at run time)
    idle_real_time_factor: 1.0
    # Sim/wall speed while a trajectory runs; 0 = as fast as possible. (range [0.0, 1000.0]; can change at run time)
    busy_real_time_factor: 0.0
    # /joint_states publishing rate, in sim time. (Hz; range [1.0, 10000.0]; can change at run time)
    joint_state_rate: 50.0
    # /clock publishing rate, in sim time. (Hz; range [1.0, 10000.0]; can change at run time)
    clock_rate: 100.0
    # Ground-truth object pose rate, in sim time. (Hz; range [0.1, 10000.0]; can change at run time)
    ground_truth_rate: 10.0
    # Cap on each of those rates in wall-clock time (the sim may run 20x faster than real time). (Hz; range [1.0, 10000.0]; can change at run time)
    max_publish_rate_wall: 100.0
    # Color/depth/camera_info publishing rate, wall clock; 0 = off (captures still work). (Hz; range [0.0, 30.0]; read-only)
    image_rate: 1.0
    # Published image width. (px; range [16, 1280]; can change at run time)
    image_width: 320
    # Published image height. (px; range [16, 960]; can change at run time)
    image_height: 240
    # Capture service image width. (px; range [16, 1280]; read-only)
    capture_width: 320
    # Capture service image height. (px; range [16, 960]; read-only)
    capture_height: 240
    # Default capture range: farther points are dropped. (m; range [0.1, 10.0]; read-only)
    max_range: 1.5
    # Seed of the per-joint encoder bias (the robot's calibration error). (range [0, 2147483647]; read-only)
    sensor_seed: 0
    # Encoder white noise. (rad; range [0.0, 0.1]; read-only)
    joint_noise_std: 0.0002
    # Per-joint encoder bias std. (rad; range [0.0, 0.1]; read-only)
    joint_bias_std: 0.0015
    # Depth corruption on (the depth_* and grazing settings). (read-only)
    depth_noise: true
    # Depth noise std at 0.4 m. (m; range [0.0, 0.1]; read-only)
    depth_sigma_base: 0.0012
    # Depth noise growth: + this * (z - 0.4)^2. (m; range [0.0, 0.1]; read-only)
    depth_sigma_quad: 0.0019
    # Disparity quantization step at 1 m, grows with z^2; 0 = off. (m; range [0.0, 0.1]; read-only)
    depth_quantization: 0.0015
    # Pixels seen more obliquely than this are dropped. (deg; range [0.0, 90.0]; read-only)
    grazing_angle_deg: 78.0
    # Fraction of randomly missing depth pixels. (range [0.0, 1.0]; read-only)
    depth_dropout: 0.002
    # Color noise std on the 0..255 scale; 0 = off. (range [0.0, 255.0]; read-only)
    rgb_noise_std: 3.0
    # Default gripper effort limit (the URDF's). (N*m; range [0.01, 100.0]; read-only)
    gripper_effort: 1.0
    # Fraction of handover closings whose fingers slide off the object (failure injection, as in the paper's Fig. 7); 0 = off. (range [0.0, 1.0]; read-only)
    grasp_failure_rate: 0.0
    # Seed of the grasp-failure draws. (range [0, 2147483647]; read-only)
    grasp_failure_seed: 0
    # Default gripper settle time limit, sim time. (s; range [0.01, 600.0]; can change at run time)
    gripper_timeout: 2.0
    # Default time allowed after a trajectory's end to reach the goal, sim time. (s; range [0.0, 600.0]; can change at run time)
    trajectory_timeout: 1.0
    # Object loaded at start-up (built-in name or mesh path); empty = none. (read-only)
    initial_object: ""
    # Arm holding initial_object. (one of left, right; read-only)
    initial_arm: "left"
    # Grasp seed for initial_object. (range [0, 2147483647]; read-only)
    initial_seed: 0
    # Where the true mesh of the loaded object is written. (read-only)
    ground_truth_dir: "/tmp/regrasp_sim_ground_truth"
    # render_observer picture width when the request gives 0. (px; range [16, 1280]; can change at run time)
    observer_width: 640
    # render_observer picture height when the request gives 0. (px; range [16, 960]; can change at run time)
    observer_height: 480
    # Default observer camera azimuth (base_link; 180 = in front of the robot looking back at it). (deg; range [-360.0, 360.0]; can change at run time)
    observer_azimuth: 200.0
    # Default observer camera elevation (< 0 = from above). (deg; range [-90.0, 90.0]; can change at run time)
    observer_elevation: -15.0
    # Default observer camera distance from its aim point. (m; range [0.1, 20.0]; can change at run time)
    observer_distance: 1.2
