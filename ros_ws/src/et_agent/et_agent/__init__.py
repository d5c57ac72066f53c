"""ROS 2 agent node(s) running et_core policies."""
