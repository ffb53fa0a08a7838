# State of a cycle-averaged feedback controller (heading or depth).
#
# Units follow the controlled quantity: rad for heading, m for depth (positive down);
# `output` is the joint angle contribution in rad.

std_msgs/Header header
float64 setpoint
float64 measurement
# setpoint - measurement, latest sample (heading wrapped to (-pi, pi]).
float64 error
# Error averaged over the last completed gait cycle.
float64 averaged_error
float64 output
uint32 cycle_index
bool saturated
bool stale
