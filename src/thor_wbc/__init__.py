"""Whole-body control stack for series-elastic humanoids (Hopkins et al., IJHR 2015).

ROS-free cores live in subpackages (``robot``, ``dynamics``, ``wbc``, ``planning``,
``drives``, ``estimation``); ``thor_wbc.ros`` holds the thin rclpy layer.
"""
