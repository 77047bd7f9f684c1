# Progress of the modeling loop (paper Algorithm 1), published on
# /regrasp/status on every transition and at >= 1 Hz.

uint8 STATE_IDLE=0
uint8 STATE_RESETTING=1
uint8 STATE_OBSERVE=2
uint8 STATE_CHECK_FINISH=3
uint8 STATE_PLAN_NEXT_GRASP=4
uint8 STATE_HANDOVER=5
uint8 STATE_DONE=6
uint8 STATE_GAVE_UP=7
uint8 STATE_ABORTED=8

std_msgs/Header header
# Session this status belongs to ("" when idle with no session yet).
string session_id
# One of STATE_*; state_name is the same as text (e.g. "OBSERVE").
uint8 state
string state_name
# Successful handovers so far.
uint32 regrasps
# Handover attempts that failed (fingers closed on nothing).
uint32 grasp_failures
# Views captured in this session (all grasps).
uint32 views_captured
# Voxels in the model P + P_i.
uint32 points_in_model
# Update ratio u of the last finish check (0..1; -1 before the first check).
float64 last_update_ratio
# Coverage estimate of the true shape (0..1), -1 when unknown (no ground truth).
float64 coverage_estimate
# Arm holding the object: "left" or "right".
string active_arm
# Wall-clock time since the session started (s).
float64 elapsed_time
# Human-readable detail of what is happening (or why it stopped).
string detail
