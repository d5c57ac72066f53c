# Published by the simulator once every body's pose for control step `step` is out, so the
# server can freeze its snapshot for that step (lockstep and real time alike).
# header.stamp: simulation time of the step start t_k = step * control_period.
std_msgs/Header header
# Episode index (count, from the orchestrator's reset).
uint32 episode
# Control step index k (0-based) within the episode.
uint32 step
# True when the episode has ended (step == T): no command is expected for it.
bool done
