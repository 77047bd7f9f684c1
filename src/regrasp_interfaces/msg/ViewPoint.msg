# One view of the view sphere (icosahedron face center in the object frame) and
# the joint configuration that realizes it for the current grasp.

# Index of the icosahedron face, 0..19.
uint32 view_index
# Unit viewing direction from the object center towards the camera, object frame.
geometry_msgs/Vector3 direction
# Camera distance from the object center (m), >= 0.5 by default.
float64 distance
# Target configuration (arms + head joints, rad).
string[] joint_names
float64[] positions
# Predicted fraction of the object's current model visible from this view past
# the gripper (0..1; -1 when unknown).
float64 visible_fraction
