"""ROS 2 nodes of the stack: thin shells around the ROS-free cores (one module per node)."""
