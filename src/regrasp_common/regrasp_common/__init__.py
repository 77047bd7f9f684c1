"""What every regrasp node shares (ROS-free core; conversions.py for messages)."""
