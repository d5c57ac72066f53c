"""What every et_transport node shares (rclpy; the logic stays in the ROS-free packages)."""
