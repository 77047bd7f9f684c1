# A parallel-jaw grasp on the object: one node of the dual-arm observation graph
# is (grasp pose, arm).

# Stable identifier of the grasp candidate within one planning session; 0 = a grasp the
# planner did not issue (the first grasp, or one whose pose perception re-located after the
# object moved in the hand).
uint32 id
# Holding arm: "left" or "right".
string arm
# Pose of the gripper tool frame (<arm> gripper_*_base_link convention, see
# regrasp_planner docs) expressed in the object frame (m, unit quaternion).
geometry_msgs/Pose pose
# Distance between the two contact points along the closing direction (m).
float64 width
# Planner score of this candidate (higher is better, unitless, >= 0).
float64 score
