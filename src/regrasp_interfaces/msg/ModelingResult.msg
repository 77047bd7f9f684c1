# Final result of one modeling session, published once on /regrasp/result
# (latched, transient local). summary.json in output_dir holds the same.

std_msgs/Header header
string session_id
# Final state name: DONE, GAVE_UP or ABORTED.
string status
string object
string selector
uint32 regrasps
uint32 grasp_failures
uint32 views_captured
# Points (voxels) in the final model.
uint32 points
float64 update_ratio_final
# Against the true mesh when known (-1 otherwise): coverage at 5 mm (0..1),
# Chamfer-L1 (mm), F-score at 5 mm (0..1).
float64 coverage
float64 chamfer_l1_mm
float64 f_score_5mm
# Simulated and wall-clock durations of the session (s).
float64 sim_time_s
float64 wall_time_s
# Directory holding model.ply, mesh.ply, summary.json and the bag.
string output_dir
# The grasps held, in order (first = initial grasp).
Grasp[] grasp_sequence
string detail
