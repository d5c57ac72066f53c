# Planar force an agent applies to its own body for the next environment step.

# header.stamp: time the command was issued (s, ns).
# header.frame_id: frame the force is expressed in (world frame, e.g. "world").
std_msgs/Header header

# Force along the frame's x axis (N).
float64 force_x_n
# Force along the frame's y axis (N).
float64 force_y_n
