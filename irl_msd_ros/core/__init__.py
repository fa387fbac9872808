"""Numerical core of irl_msd_ros: pure numpy/scipy, never rclpy (see irl-msd-math.md)."""
