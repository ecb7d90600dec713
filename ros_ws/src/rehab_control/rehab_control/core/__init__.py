"""Plain-Python core (no rclpy)."""
