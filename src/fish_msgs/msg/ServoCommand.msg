# Joint angle targets for the robot's four servos.
#
# Angles in rad, in the paper's joint order. A publisher sets `mask[i]` true for the joints
# it commands; the others are left to whoever owns them (a depth controller commands only the
# pectoral fins). Signs: every angle is a right-handed rotation about its joint axis (as in
# sensor_msgs/JointState): the tail joints about body +z, so positive swings the tail tip
# toward -y (starboard); the pectoral fins about body +y, so positive pitches the leading
# edge down.

uint8 PEDUNCLE = 0
uint8 CAUDAL = 1
uint8 PECTORAL_RIGHT = 2
uint8 PECTORAL_LEFT = 3

std_msgs/Header header
float64[4] angle
bool[4] mask
