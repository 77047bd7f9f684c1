# Parameters of planner_node with their defaults, generated from regrasp_planner/parameters.py by
# python -m regrasp_executive.tools.write_parameters (test_planner_params.py checks it is current).
# Reference: docs/parameters.md.
regrasp_planner:
  ros__parameters:
    # Next-grasp selector used when a request leaves it empty (paper: Algorithm 2). (one of paper, view_aware; can change at run time)
    selector: "paper"
    # SRDF with the disabled collision pairs; empty: the SRDF beside the URDF's robot data (srdf/<robot>.srdf), or /robot_description_semantic when published. (read-only)
    srdf_file: ""
    view:
      # Minimum camera distance from the object center (paper: 0.5). (m; range [0.1, 3.0]; read-only)
      min_distance: 0.5
      # Maximum camera distance from the object center. (m; range [0.1, 3.0]; read-only)
      max_distance: 0.9
      # Random restarts per view IK after the warm starts fail. (range [0, 100]; read-only)
      restarts: 2
      # DLS iterations per view IK attempt. (range [1, 10000]; read-only)
      max_iterations: 60
    grasps:
      # Grasp candidates kept per planning call (graph nodes = 2x). (range [1, 1000]; read-only)
      max_candidates: 40
      # Contact samples drawn on the hull. (range [10, 100000]; read-only)
      samples: 400
      # Approach directions tried around each closing axis. (range [1, 64]; read-only)
      approaches: 8
      # Friction coefficient of the antipodal test (cone half-angle atan(mu)). (range [0.0, 2.0]; read-only)
      friction: 0.4
      # Largest distance from the model's centroid to a grasp's contact line (the object pivots about it); relaxed only when nothing else fits. (m; range [0.0, 0.3]; read-only)
      max_com_offset: 0.035
      # When max_com_offset is relaxed, handovers are tried nearer the center first, in bands this wide (the selector's order within a band). (m; range [0.001, 0.3]; read-only)
      relaxed_com_band: 0.005
      # Fraction of every fingertip's face the model must cover at the planned contact (no rims, thin walls, edges); relaxed only when nothing else fits. (range [0.0, 1.0]; read-only)
      min_contact_support: 0.12
      # Fraction every fingertip must still cover when min_contact_support is relaxed (a fingertip over nothing closes on air); dropped last. (range [0.0, 1.0]; read-only)
      min_contact_floor: 0.02
      # Samples drawn for grasps across a wall (a bowl's rim, a fingertip inside the hull), joined to the hull's grasps when those alone fail (0 = none). (range [0, 100000]; read-only)
      wall_tries: 1000
      # Most grasps across a wall kept per planning call (0 = none). (range [0, 1000]; read-only)
      wall_max: 20
      # How much deeper than the fingertip pads' centers a grasp's contacts are tried, deepest collision-free kept (deeper holds better). (m; range [0.0, 0.05]; read-only)
      depths: [0.02, 0.01, 0.0]
      # Largest distance of the model's centroid past the contact line along the fingers, with broad contacts; relaxed with them when nothing else fits. (m; range [0.0, 0.3]; read-only)
      max_overhang: 0.015
    handover:
      # Back-off of the receiving/releasing hand along its fingers. (m; range [0.0, 0.3]; read-only)
      approach_distance: 0.08
      # Clearance the two hands keep from each other in planned postures and motions (encoder bias puts the real hands a few mm off the model's). (m; range [0.0, 0.05]; read-only)
      hand_clearance: 0.004
      # Plans whose motions are checked against the other arm only (they may brush the object) right after each center-of-mass limit's rounds; false: only once every round with checked motions failed. (read-only)
      unchecked_after_each_limit: false
      # Random restarts per handover IK. (range [0, 100]; read-only)
      restarts: 2
      # How far the object center may be from the handover point. (m; range [0.0, 0.5]; read-only)
      center_tolerance: 0.08
    graph:
      # Compute every edge of the graph (slow) instead of the current node's only. (can change at run time)
      full: false
      # When set, every planned graph is also written there as JSON and Graphviz .dot. (can change at run time)
      dump_dir: ""
    # Fewer model points than this: no candidate. (range [1, 1000000]; can change at run time)
    min_model_points: 30
    # Planning time after which no further round of candidates starts and a round stops at its first handover; every search stops at 1.6 times it, which must stay below the executive's planning_timeout (checked when a session starts). (s; range [0.1, 3600.0]; can change at run time)
    time_budget: 25.0
    # Ranked handover plans returned (choice + alternatives). (range [1, 100]; can change at run time)
    max_plans: 5
