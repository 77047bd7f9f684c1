"""How long a planning call may take: the planner stops by it, and whoever waits for the
planner (the executive's planning_timeout) must wait longer. No ROS, no heavy imports."""

# Every search for handover plans stops at this many times the time budget, plans or not
# (the postures-only fallback after it is quick).
HARD_STOP = 1.6


def longest_search(time_budget: float) -> float:
    """Seconds after which a next-grasp search has stopped, whatever it found."""
    return float(time_budget) * HARD_STOP
