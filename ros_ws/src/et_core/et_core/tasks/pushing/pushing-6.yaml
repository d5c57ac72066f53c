# Cooperative pushing with six robots (issues 30 and 33): the paper's task (pushing.yaml,
# three robots) with the team doubled and the payload scaled so that the task is as hard per
# robot: one robot alone cannot push it, the team minus one can, with the same margin, and
# each surviving robot carries the paper's share of the load. How each quantity was scaled,
# and the check: docs/tasks.md ("Team size"). Everything not named here is pushing.yaml's.
extends: pushing
payload:
  # A face for six robots: the paper's 0.22 m spacing (2 cm between 0.2 m discs), the outer
  # centres 0.05 m inside the corners: 5 * 0.22 + 2 * 0.05 = 1.2 m.
  side_m: 1.2
  # Coulomb friction mu*m*g scaled with (N-1)/2: 0.2 * 12 * 9.81 = 23.54 N. The five robots
  # left after the failure push 40 N, 1.70x the friction as the paper's two (16 N vs 9.42 N),
  # each 4.71 N of it; one robot (8 N) or two (16 N) cannot move it, three (24 N) barely can.
  mass_kg: 12.0
  # I scaled as m s^2: 1.3e-2 * (12 / 4.8) * (1.2 / 0.5)^2.
  inertia_kgm2: 0.1872
  friction_coefficient: 0.2  # the same floor
  # Viscous turning resistance scaled as a Coulomb contact patch's, mu m g s: x 2.5 x 2.4.
  rotational_friction_nms: 90.0
robots:
  count: 6
  # Six abreast at the paper's 0.22 m spacing behind the payload's rear face, facing +x. They
  # stand 0.25 m behind it (the paper: 0.10 m) so that no payload yaw in [-pi/8, pi/8]
  # touches a robot at the start (the larger square's corner swings farther back).
  initial_positions_m:
    [[-0.95, -0.55], [-0.95, -0.33], [-0.95, -0.11], [-0.95, 0.11], [-0.95, 0.33], [-0.95, 0.55]]
  initial_yaws_rad: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
comm:
  # exchanges at t = 0, 5, ..., 35 s: 8 x (6*6*6) = 1728 per episode (high: 150 x 216 = 32400)
  low_rate_period_s: 5.0
