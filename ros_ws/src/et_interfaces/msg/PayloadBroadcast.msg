# Broadcast signal b, sent by the server to every agent once per environment step.
# The layout of `values` is defined by the task configuration; `labels` names each entry.

# header.stamp: simulation time the signal refers to (s, ns).
# header.frame_id: frame of any spatial entries in `values` (world frame, e.g. "world").
std_msgs/Header header

# Episode index (count, 0-based).
uint32 episode
# Environment step within the episode (count, 0-based).
uint32 step

# The broadcast signal b, flattened. Units are per entry as named by `labels`
# (positions m, velocities m/s, angles rad, forces N; dimensionless otherwise).
float64[] values
# One label per entry of `values` (same length), e.g. "payload_x_m"; may be empty when the
# layout is fixed by the task configuration.
string[] labels
