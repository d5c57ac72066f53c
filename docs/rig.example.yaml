# A motion-capture rig with three robots, for scripts/run_robots.py (unknown keys are errors).
task: pushing                        # the task YAML the policy was trained on (goal, layout)
policy: policies/pushing-event
payload_pose_topic: /vrpn_mocap/payload/pose
robots:                              # agent i is the i-th robot
  - {name: robot_0, pose_topic: /vrpn_mocap/robot_0/pose, cmd_topic: /robot_0/cmd_vel, cmd_type: twist}
  - {name: robot_1, pose_topic: /vrpn_mocap/robot_1/pose, cmd_topic: /robot_1/cmd_vel, cmd_type: twist}
  - {name: robot_2, pose_topic: /vrpn_mocap/robot_2/pose, cmd_topic: /robot_2/cmd_vel, cmd_type: twist}
mocap_rate_hz: 120.0                 # pre-flight requires >= 80 % of it for every body
workspace: [-1.0, -1.5, 3.5, 1.5]    # geofence x_min, y_min, x_max, y_max [m]
max_speed_mps: 0.15                  # stricter than the trained 0.2 m/s (0: trained bound)
max_turn_rate_radps: 0.0
watchdog_s: 0.5
estop_topic: /et/estop               # latched std_msgs/Bool, True = stop, heartbeat required
estop_timeout_s: 0.5
dry_run: true                        # first run: commands go to <cmd_topic>_preview only
discovery: localhost                 # "subnet" to reach robots on the network (explicit)
domain_id: 42
