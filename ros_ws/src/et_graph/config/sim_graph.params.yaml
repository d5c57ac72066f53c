# Parameters of the simulated graph (ros2 launch et_graph sim_graph.launch.py), applied on top of
# what the launch file computes from the orchestrator's defaults (et_graph.bringup.node_specs);
# the values below ARE those defaults (tests/graph/test_bringup.py keeps them equal). Edit a copy
# and pass it as params_file:=<path>. Per-run values (task, policy, mode, record) are launch
# arguments. A robot's agent is keyed by its node name, e.g.
#   et_agent_robot_0:
#     ros__parameters:
#       request_budget_s: 0.1
# Every parameter and its range: `ros2 param describe <node> <name>`, or the PARAMETERS table in
# each node's module.
et_sim:
  ros__parameters:
    speed: 1.0
    mocap_rate_hz: 120.0
    failure: config
    pose_reliability: best_effort
et_server:
  ros__parameters:
    pose_reliability: best_effort
    use_sim_time: true
