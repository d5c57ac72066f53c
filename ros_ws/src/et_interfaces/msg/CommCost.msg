# Communication cost accounting, published by the server once per environment step.
# Cost unit: one (agent, field) pair transmitted in response to a field request.

# header.stamp: simulation time of the step (s, ns). header.frame_id: unused ("").
std_msgs/Header header

# Episode index (count, 0-based).
uint32 episode
# Environment step within the episode (count, 0-based).
uint32 step

# Cost incurred during this step (fields transmitted, summed over all requests).
uint32 step_cost
# Cost accumulated since the start of the episode, including this step (fields transmitted).
uint32 episode_cost
