# Parameters of the regrasp_viewer state publisher (robot links + object frame on TF).
regrasp_state_publisher:
  ros__parameters:
    # Hz (wall clock); upper bound on /tf messages: joint states arriving faster are skipped (TF interpolates between stamps); <= 0 = one per joint state
    max_rate: 30.0
