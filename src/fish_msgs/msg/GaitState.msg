# Where the gait generator is in its cycle.
#
# Controllers of the cycle-averaged kind update once per completed cycle: they watch
# `cycle_index` change.

std_msgs/Header header
string gait_name
# Gait phase in [0, 2 pi), rad.
float64 phase
# Number of whole cycles completed since the generator started.
uint32 cycle_index
# Period of the current cycle, s.
float64 period
