# Parameters of the regrasp_sim node (ros2 run regrasp_sim sim_node --ros-args --params-file ...).
regrasp_sim:
  ros__parameters:
    # physics timestep (s); contact solref follows as 2 x timestep (measured to hold objects)
    timestep: 0.002
    # sim/wall speed when nothing is commanded (saves CPU); <= 0 = unlimited
    idle_real_time_factor: 1.0
    # sim/wall speed while a trajectory runs; <= 0 = as fast as possible
    busy_real_time_factor: 0.0
    # /joint_states publishing rate (Hz of sim time)
    joint_state_rate: 50.0
    # /clock publishing rate (Hz of sim time)
    clock_rate: 100.0
    # ground-truth object pose rate (Hz of sim time)
    ground_truth_rate: 10.0
    # cap on each of those rates in wall-clock Hz (the sim may run 20x faster)
    max_publish_rate_wall: 100.0
    # color/depth/camera_info publishing rate (Hz wall); 0 = off (captures still work)
    image_rate: 1.0
    # published image width (px)
    image_width: 320
    # published image height (px)
    image_height: 240
    # capture service image width (px)
    capture_width: 320
    # capture service image height (px)
    capture_height: 240
    # default capture range (m): farther points are dropped
    max_range: 1.5
    # seed of the per-joint encoder bias (the robot's calibration error)
    sensor_seed: 0
    # encoder white noise (rad)
    joint_noise_std: 0.0002
    # per-joint encoder bias std (rad)
    joint_bias_std: 0.0015
    # depth corruption on (the four depth_* / grazing settings below)
    depth_noise: true
    # depth noise std at 0.4 m (m)
    depth_sigma_base: 0.0012
    # depth noise growth: + this * (z - 0.4)^2 (m)
    depth_sigma_quad: 0.0019
    # disparity quantization step at 1 m, grows with z^2 (m); 0 = off
    depth_quantization: 0.0015
    # pixels seen more obliquely than this are dropped (deg)
    grazing_angle_deg: 78.0
    # fraction of randomly missing depth pixels
    depth_dropout: 0.002
    # color noise std (0..255)
    rgb_noise_std: 3.0
    # default gripper effort limit (N*m; the URDF limit)
    gripper_effort: 1.0
    # fraction of handover closings whose fingers slide off the object (paper Fig. 7 failure injection; 0 = off)
    grasp_failure_rate: 0.0
    # seed of the grasp-failure draws
    grasp_failure_seed: 0
    # default gripper settle time limit (s sim)
    gripper_timeout: 2.0
    # default time allowed after a trajectory's end to reach the goal (s sim)
    trajectory_timeout: 1.0
    # object loaded at start-up (built-in name or mesh path); empty = none
    initial_object: ""
    # arm holding initial_object
    initial_arm: "left"
    # grasp seed for initial_object
    initial_seed: 0
    # where the true mesh of the loaded object is written
    ground_truth_dir: "/tmp/regrasp_sim_ground_truth"
    # render_observer picture width when the request gives 0 (px)
    observer_width: 640
    # render_observer picture height when the request gives 0 (px)
    observer_height: 480
    # default observer camera azimuth (deg, base_link; 180 = in front of the robot looking back at it)
    observer_azimuth: 200.0
    # default observer camera elevation (deg; < 0 = from above)
    observer_elevation: -15.0
    # default observer camera distance from its aim point (m)
    observer_distance: 1.2
