"""ROS 2 communication server: broadcasts, field requests and communication cost accounting."""
