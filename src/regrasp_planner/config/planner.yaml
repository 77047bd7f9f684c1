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
      # Samples drawn for grasps across a wall (a bowl's rim, a fingertip inside the hull), ranked with the hull's grasps (0 = none). (range [0, 100000]; read-only)
      wall_tries: 1000
      # Most grasps across a wall kept per planning call (0 = none). (range [0, 1000]; read-only)
      wall_max: 20
      # How much deeper than the fingertip pads' centers a grasp's contacts are tried, deepest collision-free kept (deeper holds better). (m; range [0.0, 0.05]; read-only)
      depths: [0.02, 0.01, 0.0]
      # Hold margin below which a grasp is refused: how many times over, less one, it carries the measured weight in its worst orientation (stability model); without a measured weight only grasps touching nothing are refused. (range [-1.0, 100.0]; read-only)
      min_hold_margin: 0.5
      # Hold margin from which a grasp is firm: firm grasps go in the selector's order, the others after them, steadiest first. (range [-1.0, 100.0]; read-only)
      firm_hold_margin: 1.0
      # Density that turns the model's hull volume into a weight when no weight was measured. (kg/m^3; range [1.0, 20000.0]; read-only)
      assumed_density: 550.0
    handover:
      # Back-off of the receiving/releasing hand along its fingers. (m; range [0.0, 0.3]; read-only)
      approach_distance: 0.08
      # Clearance the two hands keep from each other in planned postures and motions (encoder bias puts the real hands a few mm off the model's). (m; range [0.0, 0.05]; read-only)
      hand_clearance: 0.004
      # Random restarts per handover IK. (range [0, 100]; read-only)
      restarts: 2
      # How far the object center may be from the handover point. (m; range [0.0, 0.5]; read-only)
      center_tolerance: 0.08
      # Once a handover has motions, the search stops after this many more ranked grasps in a row have none. (range [0, 1000]; read-only)
      alternative_tries: 4
    graph:
      # Compute every edge of the graph (slow) instead of the current node's only. (can change at run time)
      full: false
      # When set, every planned graph is also written there as JSON and Graphviz .dot. (can change at run time)
      dump_dir: ""
    # Fewer model points than this: no candidate. (range [1, 1000000]; can change at run time)
    min_model_points: 30
    # Planning time after which the search stops once it has a handover plan; every search stops at 1.6 times it, which must stay below the executive's planning_timeout (checked when a session starts). (s; range [0.1, 3600.0]; can change at run time)
    time_budget: 25.0
    wrist_ft:
      # Weigh the held object with the holding wrist's force/torque sensor (wrist_ft/<arm>) for the stability model; false, or no reading: its weight is assumed from the model's volume (grasps.assumed_density). (can change at run time)
      weigh: true
      # Latest wrist readings whose median mass is the object's weight (one reading is about +-30 g: 50 of them, 1 s at the sim's 50 Hz, about +-4 g). (range [1, 10000]; read-only)
      samples: 50
    # Ranked handover plans returned (choice + alternatives). (range [1, 100]; can change at run time)
    max_plans: 5
