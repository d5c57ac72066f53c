# Parameters of the simulated graph (ros2 launch et_graph sim_graph.launch.py), applied on top of
# what the launch file computes (et_graph.bringup.node_specs). Written from the nodes' contracts
# (et_sim/contract.py, et_server/contract.py) by `python -m et_graph.params_file`: do not edit;
# edit a copy and pass it as params_file:=<path>. Per-run values (task, policy, mode, record)
# are launch arguments. A robot's agent is keyed by its node name, e.g.
#   et_agent_robot_0:
#     ros__parameters:
#       request_budget_s: 0.1
# (et_agent/contract.py lists an agent's parameters.)
et_sim:
  ros__parameters:
    # realtime: multiple of real time; in [0.01, 100]
    speed: 1.0
    # mocap pose rate per body [Hz]; in [1, 10000]
    mocap_rate_hz: 120.0
    # pose topics are <mocap_prefix>/<body>/pose
    mocap_prefix: "/vrpn_mocap"
    # frame of the published poses
    frame_id: "world"
    # lockstep: an agent silent this long is declared lost, its robot stops [s]; in [0.01, 3600]
    lockstep_timeout_s: 5.0
    # spring: the paper's penalty contacts, as trained; rigid: pymunk's collision solver; one of spring, rigid
    contact_model: "spring"
    # config: the task's actuator failure; enabled, disabled: forced on, off; one of config, enabled, disabled
    failure: "config"
    # independent teams in one world; in [1, 16]
    teams: 1
    # distance between the teams' origins along y [m]; in [0, 1000]
    team_spacing_m: 3.0
    # the payload's mocap body name
    payload_name: "payload"
    # publish /clock and stamp sim time (false: wall-clock stamps, as a mocap driver)
    publish_clock: true
    # mocap pose QoS: best_effort (as vrpn_mocap) or reliable; one of best_effort, reliable
    pose_reliability: "best_effort"
    # mocap position noise std [m]; in [0, 10]
    pose_noise_m: 0.0
    # mocap yaw noise std [rad]; in [0, 10]
    pose_noise_rad: 0.0
    # probability that a pose sample is not published; in [0, 1]
    pose_dropout: 0.0
    # seed of the mocap noise and dropouts; in [0, 2147483647]
    noise_seed: 0
    # lockstep: re-send the step's poses and tick after this long [s]; in [0.001, 60]
    resend_after_s: 0.2
et_server:
  ros__parameters:
    # mocap topics are <mocap_prefix>/<body>/<pose_suffix>
    mocap_prefix: "/vrpn_mocap"
    # see mocap_prefix
    pose_suffix: "pose"
    # the payload's mocap body name
    payload_name: "payload"
    # the robots' applied inputs: /<robot>/<applied_input_topic> ('' = the task's: applied_cmd_vel for pushing, applied_wrench for transport)
    applied_input_topic: ""
    # this team's origin in a shared world (its mocap y is shifted by it) [m]; in [-1000, 1000]
    origin_y_m: 0.0
    # mocap samples in the least-squares velocity estimate; in [2, 1000]
    velocity_window: 2
    # a body's pose older than this is not delivered [s]; in [0.001, 60]
    stale_after_s: 0.5
    # rejected requests per agent service and step still published as events; in [0, 10000]
    requests_per_step: 4
    # per body, payload first: remapped pose topics ([''] = the mocap_prefix scheme)
    pose_topics: [""]
    # pose subscription depth (a lockstep step's samples arrive in one burst); in [1, 100000]
    pose_queue_depth: 100
    # best_effort (matches any publisher) or reliable (loses no sample); one of best_effort, reliable
    pose_reliability: "best_effort"
    # tick: freeze on the simulator's tick; timer: every control period (robot mode); one of tick, timer
    snapshot_trigger: "tick"
    # stamped (the task's command kind with a header: TwistStamped, WrenchStamped) or plain (Twist, Wrench: stamped on arrival); one of stamped, plain
    applied_input_type: "stamped"
    # re-send the broadcast to agents that have not asked yet after this long [s]; in [0.001, 60]
    resend_after_s: 0.2
    # client-server: serve the agents' field requests; false: peer-to-peer, broadcast b only
    serve_fields: true
    use_sim_time: true
et_recorder:
  ros__parameters:
    # record every topic whose name starts with one of these
    topic_prefixes: ["/vrpn_mocap/", "/et/", "/clock", "/robot_", "/team_"]
    # close a chunk this often: a killed recorder loses at most this much [s]; in [0.01, 3600]
    flush_period_s: 0.5
