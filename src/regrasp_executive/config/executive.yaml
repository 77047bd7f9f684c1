regrasp_executive:
  ros__parameters:
    default_selector: view_aware   # paper = Algorithm 2 of the paper
    update_ratio_threshold: 0.1
    max_regrasps: 10
    # Finish without a re-grasp when the selector predicts no candidate would bring u >= r
    # (only selectors that predict: view_aware).
    finish_by_prediction: true
    # Plans tried again (fresh candidates) after every candidate of a plan failed.
    replans: 3
    # A handover attempt that pushed the object ends its plan; the holding hand tours its
    # views again so registration re-locates the object before the next plan.
    relocalize_after_disturbance: true
    default_seed: 0
    default_arm: left
    results_root: results
    service_timeout: 8.0
    planning_timeout: 60.0
    max_joint_speed: 0.4
    min_motion_time: 0.6
    motion_timeout_margin: 10.0
    peer_wait: 5.0
    watchdog_period: 1.0
    peer_missing_timeout: 3.0
    joint_states_timeout: 5.0
    status_period: 1.0
    record_bag: true
    gripper_effort: 0.0
    grasp_failure_tolerance: 0.05
    gripper_open_position: 0.0
    gripper_closed_position: -0.959931088597
    rest_posture_left: [0.0, 0.45, 0.0, -0.6, 0.0, 0.0, 0.0]
    rest_posture_right: [0.0, -0.45, 0.0, -0.6, 0.0, 0.0, 0.0]
    grasp_width_margin: 0.2
    write_report: true
    grasp_pictures: true
