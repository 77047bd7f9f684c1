# The dual-arm observation graph (paper Sec. IV) for inspection and recording.
# Frame of the grasp poses: header.frame_id (the object frame, "object").
std_msgs/Header header

# Nodes: one grasp + arm each (Grasp.arm tells the arm).
Grasp[] nodes
# Number of the 20 view-sphere views reachable and collision-free per node
# (same length as nodes; 0 when not computed yet).
uint32[] reachable_views
# Edges: a handover between nodes[edge_from[k]] and nodes[edge_to[k]] is
# possible (different arms, compatible placements, IK solvable, collision-free).
# Undirected; each pair is listed once.
uint32[] edge_from
uint32[] edge_to
