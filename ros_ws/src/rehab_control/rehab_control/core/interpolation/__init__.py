"""Interpolation of exercise plans through via points (pan2013 and the ROS
joint-trajectory methods): LSPB, linear, pulse linear (pan2013 eq. 3), cubic
and quintic splines, and the dynamic strategy driven by the PSTIL. No rclpy."""
