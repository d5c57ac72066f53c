# Pushing with domain randomization (issue 9): the paper's task (pushing.yaml) with every
# hidden parameter drawn per episode from its seed. Ranges and why: docs/tasks.md.
extends: pushing
randomization:
  # Any robot may fail (robots 1, 2, 3 equally), or none (10%): the agents cannot know which
  # in advance, so finding out by asking is the communication's job.
  failure_probabilities: [0.3, 0.3, 0.3, 0.1]
  failure_time_range_s: [2.0, 15.0]     # from the start of the push to its middle
  goal_offset_m: [0.5, 0.5]             # goal x in [2.0, 3.0] m, y in [-0.5, 0.5] m
  payload_mass_scale: [0.75, 1.25]      # +-25%: an unknown load
  payload_friction_scale: [0.75, 1.25]  # +-25%: another floor
  drive_force_scale: [0.8, 1.2]         # +-20% per robot: batteries, wheel wear
  robot_position_jitter_m: 0.03         # robots placed by hand
  robot_yaw_jitter_rad: 0.1
  pose_noise_m: 0.005                   # mocap noise and calibration error
  pose_noise_rad: 0.01
  pose_latency_steps: [0, 1]            # up to one 4 Hz period old (the server's snapshot)
  answer_loss_probability: 0.05         # lost field answers (the agent holds -1)
