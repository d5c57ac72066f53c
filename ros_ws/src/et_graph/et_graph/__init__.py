"""The launch-free orchestrator library (rclpy): the graph as processes and episodes
(``et_graph.graph``, its node plan ``et_graph.bringup``), the ``run_graph`` command line
(``et_graph.run``), robot mode (``et_graph.robots``, its rig file ``et_graph.rig``) and the replay
of a recording (``et_graph.replay``)."""
