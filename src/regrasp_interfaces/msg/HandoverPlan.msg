# How to move the object from the holding hand to the other hand.

# The new grasp (Grasp.arm = the receiving arm), pose in the object frame.
Grasp grasp
# Joint names shared by the three postures below (both arms + head, rad).
string[] joint_names
# Both hands on the object: the handover posture.
float64[] handover_positions
# Receiving hand at its approach offset (open, before closing on the object).
float64[] approach_positions
# Releasing hand retreated after opening (receiving hand still at grasp).
float64[] retreat_positions
# Receiving gripper command that should close on the object (rad, gripper joint),
# derived from the grasp width.
float64 expected_gripper_position
# The selector's estimate of the update ratio (Algorithm 3, 0..1) the views of this
# grasp will bring; -1 when the selector makes no prediction (e.g. "paper").
float64 predicted_update_ratio
# The selector's estimate of the share of the model's hull surface still to see (no
# point on it, no view taken looked at it), the same for every plan of a call; -1 when
# the selector makes none.
float64 predicted_unseen_fraction
