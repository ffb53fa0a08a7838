# Lockstep simulated time: the sender has published everything it will ever publish for
# stamps up to and including header.stamp (simulated time, the simulator's /clock).
#
# Every node in the loop (drivers' sim transports, controllers) sends one after finishing
# each tick; a node downstream waits for its sources' progress before acting on a tick, so
# arrival order and CPU load change nothing.

std_msgs/Header header
# Name of the sending node (rclpy Node.get_name(), without namespace).
string node
