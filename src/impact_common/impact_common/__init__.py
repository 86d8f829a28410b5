"""rclpy plumbing shared by the impact suite's nodes (the maths lives in impact_dynamics)."""
