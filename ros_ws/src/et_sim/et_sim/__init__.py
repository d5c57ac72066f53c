"""ROS 2 simulation node(s) wrapping the et_core environment."""
