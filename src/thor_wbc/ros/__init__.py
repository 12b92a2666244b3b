"""Thin rclpy layer: environment defaults, node runner, bag tools, and the nodes."""
