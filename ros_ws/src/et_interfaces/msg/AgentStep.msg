# What one agent decided at one control step (published with its command; the lockstep
# simulator advances when every live agent has sent the one for the current step).
# header.stamp: the snapshot stamp t_k the decision was based on.
std_msgs/Header header
uint32 episode
uint32 step
# Agent index (0 .. N-1).
uint8 agent
# Control input u_i in SI units (pushing: [u_v m/s, u_omega rad/s]; transport: [f_x N, f_y N]).
float64[] control
# Communication inputs chosen now, used for the next step's request (eqs. 2-3): c_i (N), d_i (L).
float64[] comm_agents
float64[] comm_fields
# Wall-clock delay from receiving the broadcast of step k to publishing this command (ms).
float64 latency_ms
# Fields requested for this step that were not answered within the budget (counted as -1).
uint32 missed_fields
