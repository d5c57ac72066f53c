"""The launch-free orchestrator library (rclpy): et_graph.graph."""
