# Depth below the water surface from a pressure sensor.

std_msgs/Header header
# Depth, m, positive down (world ENU z = -depth).
float64 depth
# Variance of depth, m^2; 0 means unknown.
float64 variance
