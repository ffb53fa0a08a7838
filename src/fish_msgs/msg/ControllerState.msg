# State of a cycle-averaged feedback controller (heading or depth).
#
# Units follow the controlled quantity: rad for heading, m for depth (positive down);
# `output` is the joint angle contribution in rad.

std_msgs/Header header
float64 setpoint
float64 measurement
# The controller's error term e of the paper's section 6.2, latest sample: heading
# wrap(setpoint - measurement) to (-pi, pi]; depth x3d - x3 = measurement - setpoint (z up).
float64 error
# Error averaged over the last completed gait cycle.
float64 averaged_error
float64 output
uint32 cycle_index
bool saturated
bool stale
