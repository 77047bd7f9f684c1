# Parameters of executive_node with their defaults, generated from regrasp_executive/parameters.py by
# python -m regrasp_executive.tools.write_parameters (test_parameters.py checks it is current).
# Reference: docs/parameters.md.
regrasp_executive:
  ros__parameters:
    # Next-grasp selector when the request names none (paper: Algorithm 2 of the paper; the planner refuses an unknown one). (can change at run time)
    default_selector: "view_aware"
    # Algorithm 3 threshold r used when the request gives <= 0. (range [0.0, 0.99]; can change at run time)
    update_ratio_threshold: 0.1
    # Give up after this many successful handovers. (range [0, 1000]; can change at run time)
    max_regrasps: 10
    # Plans tried again with fresh candidates after every candidate of a plan failed. (range [0, 100]; can change at run time)
    replans: 3
    # A handover attempt that pushed the object ends its plan: the holding hand tours its views again, registration re-locates the object in it, and the planner plans from there. (can change at run time)
    relocalize_after_disturbance: true
    # At a handover, once the giver has loosened its grip the taker's wrist must carry this share of the object's weight (both wrists' force/torque sensors), or the giver takes it back; 0 (default): not weighed -- both hands closed on the object also push each other through it. (range [0.0, 1.0]; can change at run time)
    release_load_share: 0.0
    # Objects lighter than this are not weighed at a handover (the wrists' noise is their weight). (kg; range [0.0, 100.0]; can change at run time)
    release_min_weight: 0.03
    # Wall time over which the wrists' force/torque readings are gathered for one weighing (their median). (s; range [0.05, 10.0]; can change at run time)
    wrist_window: 0.5
    # When a session is finished: prediction = no reachable grasp is predicted to add >= r of new surface (the measured update ratio where the selector predicts nothing); update_ratio = the paper's Algorithm 3 (u < r); auto = update_ratio for the paper's selector, prediction otherwise. (one of auto, prediction, update_ratio; can change at run time)
    finish_rule: "auto"
    # Seed when the request gives < 0. (range [0, 2147483647]; can change at run time)
    default_seed: 0
    # Arm holding the object at the start when the request names none. (one of left, right; can change at run time)
    default_arm: "left"
    # Sessions without output_dir go to <results_root>/<session_id>. (can change at run time)
    results_root: "results"
    # Timeout of quick calls (capture, gripper, add_view, finish check). (s; range [0.1, 3600.0]; can change at run time)
    service_timeout: 8.0
    # Timeout of view and next-grasp planning and of reset/save; must exceed the planner's longest search (its time_budget x its hard stop), checked when a session starts. (s; range [1.0, 36000.0]; can change at run time)
    planning_timeout: 60.0
    # Trajectories are timed so no joint moves faster (faster lets a held object slip). (rad/s; range [0.01, 5.0]; can change at run time)
    max_joint_speed: 0.4
    # Shortest trajectory duration. (s; range [0.0, 60.0]; can change at run time)
    min_motion_time: 0.6
    # Time allowed beyond a trajectory's duration (sim time). (s; range [0.0, 3600.0]; can change at run time)
    motion_timeout_margin: 10.0
    # A start request waits this long for missing peers before it is refused. (s; range [0.0, 600.0]; can change at run time)
    peer_wait: 5.0
    # How often the peers' liveness is checked. (s; range [0.05, 60.0]; read-only)
    watchdog_period: 1.0
    # A peer absent from the ROS graph this long is dead and aborts the session (a killed process leaves the graph after the DDS lease, 4 s with scripts/fastdds_profile.xml). (s; range [0.1, 600.0]; can change at run time)
    peer_missing_timeout: 3.0
    # No /joint_states this long from a sim still in the graph: the sim is pinged (its parameter service); answering, it is slow and waited for. (s; range [0.1, 600.0]; can change at run time)
    joint_states_timeout: 5.0
    # A silent peer that does not answer a ping this long is dead and aborts the session. (s; range [0.1, 600.0]; can change at run time)
    ping_timeout: 2.0
    # Status is published this often, and on every transition. (s; range [0.05, 60.0]; read-only)
    status_period: 1.0
    # Record the session to <output_dir>/bag (rosbag2, MCAP). (can change at run time)
    record_bag: true
    # Effort for gripper commands; 0 uses the sim's default. (N*m; range [0.0, 100.0]; can change at run time)
    gripper_effort: 0.0
    # Fingers this close to fully closed closed on nothing. (rad; range [0.0, 1.0]; can change at run time)
    grasp_failure_tolerance: 0.05
    # Where the free left arm waits, clear of the held object (arm_left_1..7). (rad; range [-3.2, 3.2]; can change at run time)
    rest_posture_left: [0.0, 0.45, 0.0, -0.6, 0.0, 0.0, 0.0]
    # Where the free right arm waits (arm_right_1..7). (rad; range [-3.2, 3.2]; can change at run time)
    rest_posture_right: [0.0, -0.45, 0.0, -0.6, 0.0, 0.0, 0.0]
    # Fingers closing this much past the grasp width's position missed. (rad; range [0.0, 1.0]; can change at run time)
    grasp_width_margin: 0.2
    # Gripper joint command that opens the fingers fully. (rad; range [-1.5, 1.5]; can change at run time)
    gripper_open_position: 0.0
    # Gripper joint command that closes the fingers fully. (rad; range [-1.5, 1.5]; can change at run time)
    gripper_closed_position: -0.959931088597
    # Write <output_dir>/report.html (pictures, plots, the summary) when a session ends. (can change at run time)
    write_report: true
    # Ask the sim for an observer's picture of each grasp (at the start and after each handover) for the report. (can change at run time)
    grasp_pictures: true
