# Record of one field request (RequestFields call) as handled by the server; published for
# logging and analysis of communication.

# header.stamp: time the server handled the request (s, ns). header.frame_id: unused ("").
std_msgs/Header header

# Episode index (count, 0-based).
uint32 episode
# Environment step the request referred to (count, 0-based).
uint32 step

# Index of the requesting agent (0 .. N-1).
uint8 requester
# Which agents' fields were requested; length N (number of agents), index = agent id.
bool[] agent_mask
# Which state fields were requested; length L (number of fields per agent), index = field id.
bool[] field_mask
# Number of (agent, field) pairs actually returned (count); this is what the request costs.
uint32 fields_returned

# True if the server served the request; false if it was rejected (see `error`).
bool accepted
# Reason for rejection ("" when accepted), e.g. mask length mismatch or stale step.
string error
