# Cooperative pushing with actuator failure (paper section V-B, Table II).
# Values marked "ours" are not given by the paper.
task: pushing
timing:
  control_period_s: 0.25     # Table II (4 Hz, as in the real-robot demo)
  dynamics_dt_s: 0.05        # Table II: 5 integration substeps per control step
  episode_steps: 150         # Table II: 37.5 s
payload:
  side_m: 0.5                # ours: the paper gives no size
  mass_kg: 4.8
  inertia_kgm2: 1.3e-2
  # Coulomb friction mu*m*g = 9.42 N against the motion, never reversing a velocity in a step.
  friction_coefficient: 0.2
  # Viscous torque -c*omega [N m s]; c*dt/I = 58 at dt = 0.05 s, far beyond explicit Euler's
  # limit of 2, so it is integrated exactly (constant torque over the step, exponential decay).
  rotational_friction_nms: 15.0
robots:
  count: 3
  radius_m: 0.10
  mass_kg: 1.1
  inertia_kgm2: 5.3e-3
  max_speed_mps: 0.2         # |u_v| <= 0.2 m/s
  max_turn_rate_radps: 0.5   # |u_omega| <= 0.5 rad/s
  # ours: wheel force limit along and across the heading. Two robots (16 N) can overcome the
  # payload's 9.42 N friction; one (8 N) cannot, so losing robot 1 matters.
  drive_force_n: 8.0
  drive_torque_nm: 0.5       # ours
  # ours: the three robots stand side by side behind the payload, facing +x (the goal).
  initial_positions_m: [[-0.45, -0.22], [-0.45, 0.0], [-0.45, 0.22]]
  initial_yaws_rad: [0.0, 0.0, 0.0]
contacts:
  payload_robot_stiffness_npm: 300.0   # Table II
  robot_robot_stiffness_npm: 20.0      # Table II
failure:
  enabled: true
  robot: 0                   # the paper's robot 1
  time_s: 5.0                # applied input u = 0 from t = 5 s (control step 20) on; nobody is told
episode:
  payload_position_m: [0.0, 0.0]
  goal_m: [2.5, 0.0]         # ours: 2.5 m ahead (12.5 s at full speed; the episode lasts 37.5 s)
  initial_yaw_half_range_rad: 0.39269908169872414   # yaw uniform in [-pi/8, pi/8]
comm:
  penalty_lambda: 0.01       # paper V-B
  low_rate_period_s: 5.0     # exchanges at t = 0, 5, ..., 35 s: 8 x (3*3*6) = 432 per episode
success_radius_m: 0.2        # paper: final payload position within 0.2 m of the goal
gravity_mps2: 9.81
