# Parameters of the planner node (descriptions: `ros2 param describe /regrasp_planner <name>`
# or regrasp_planner/planner_node.py PARAMS).
regrasp_planner:
  ros__parameters:
    # Next-grasp selector used when a request leaves it empty ("paper" = Algorithm 2).
    selector: paper
    # SRDF with disabled collision pairs; empty = srdf/<robot>.srdf beside the URDF's meshes.
    srdf_file: ""
    view:
      min_distance: 0.5      # m, camera to object center (paper: >= 500 mm)
      max_distance: 0.9      # m
      restarts: 2            # random restarts per view IK after warm starts
      max_iterations: 60     # DLS iterations per attempt
    grasps:
      max_candidates: 40     # grasp candidates per call (graph nodes = 2 x this)
      samples: 400           # contact samples on the hull
      approaches: 8          # approach directions around each closing axis
      friction: 0.4          # antipodal friction cone: atan(mu)
      max_com_offset: 0.035  # m, centroid to contact line (the object pivots about it)
      relaxed_com_band: 0.005  # m: relaxed, the limit's handovers are tried nearest the center first, in such bands
      min_contact_support: 0.12  # fraction of each fingertip's face on the object (no rims, walls, edges)
      min_contact_floor: 0.02    # ... still needed when that is relaxed (no fingertip over nothing)
      wall_tries: 1000       # samples for grasps across a wall (bowl rim), when the hull's fail (0 = none)
      wall_max: 20           # most wall grasps kept per call
      depths: [0.02, 0.01, 0.0]  # m past the pad centers the contacts are tried, deepest collision-free kept
      max_overhang: 0.015    # m, centroid past the contact line along the fingers (with broad contacts)
    handover:
      approach_distance: 0.08  # m, back-off of receiving / releasing hand
      hand_clearance: 0.004    # m, the two hands keep this far apart in planned postures and motions
      restarts: 2              # random restarts per handover IK
      unchecked_after_each_limit: false  # other-arm-only motions after each limit's rounds (false: after all rounds)
      center_tolerance: 0.08   # m, object center to the handover point
    graph:
      full: false            # true: every edge (slow); false: only the current node's edges
      dump_dir: ""           # write every planned graph as JSON + .dot there (empty: off)
    min_model_points: 30     # fewer model points -> "no candidate"
    time_budget: 25.0        # s: no new round, a round stops at its first handover; all stop at 1.6x (executive waits 60 s)
    max_plans: 5             # choice + alternatives returned by plan_next_grasp
