"""fish_control: gaits, gait synthesis and cycle-averaged control of the UW fish robot.

The ROS-free core lives in :mod:`fish_control.core` (paper sections 5 and 6.2; see
``CONTROL.md``). The ``*_node`` modules adapt it to ROS 2 topics and parameters.
"""
