# Published by the simulator when an episode ends (ground truth, not mocap estimates).
std_msgs/Header header
uint32 episode
uint32 seed
# Control steps run.
uint32 steps
# Final payload position within the task's success radius of the goal.
bool success
# Final payload-goal distance (m).
float64 final_distance_m
# Transport performance E of eq. (9): minus the sum over steps of the payload-goal distance (m).
float64 performance
# Agents whose commands stopped arriving during the episode (their robots were stopped).
uint8[] lost_agents
