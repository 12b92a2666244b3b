"""Small joint-level controllers for bring-up and tests (ROS-free cores)."""
