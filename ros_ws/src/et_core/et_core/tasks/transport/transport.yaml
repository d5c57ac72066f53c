# Cooperative transport with point agents rigidly attached to a square payload
# (paper section V-A, Table I). Values marked "ours" are not given by the paper.
task: transport
timing:
  control_period_s: 0.1      # Table I
  dynamics_dt_s: 0.1         # Table I: one integration step per control step
  episode_steps: 25          # Table I
payload:
  side_m: 0.5                # 0.5 x 0.5 m square
  mass_kg: 1.0
  inertia_kgm2: 4.2e-2
  # Table I "translational friction coefficient 0.3": Coulomb, force mu*m*g = 2.94 N against
  # the motion, never reversing a velocity within a step (a slow payload stops instead).
  friction_coefficient: 0.3
  # Table I "rotational friction coefficient 10": viscous torque -c*omega [N m s]. With
  # I = 4.2e-2, c*dt/I = 24 (explicit Euler needs < 2), so it is integrated exactly.
  rotational_friction_nms: 10.0
agents:
  count: 4                   # one at each edge midpoint
  force_bound_n: 1.5         # ours: |f_x|, |f_y| <= 1.5 N per agent (4 agents: 6 N > 2.94 N friction)
episode:
  goal_half_width_m: 1.0     # ours: x* uniform in [-1, 1]^2 m; the payload starts at the origin at rest
  initial_yaw_half_range_rad: 3.141592653589793  # ours: initial yaw uniform in [-pi, pi]
comm:
  penalty_lambda: 0.2        # paper V-A
  low_rate_period_s: 5.0     # longer than the 2.5 s episode: low-fixed-rate exchanges only at t = 0
success_radius_m: 0.1        # ours: the paper reports E only for this task
gravity_mps2: 9.81
