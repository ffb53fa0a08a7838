"""Drivers for the fish robot's sensors: Honeywell HMR3300 compass, Druck PDCR4010 pressure.

The pure protocol layer lives in :mod:`fish_drivers.core` (no rclpy, no wall clock: every
time is an argument). ROS nodes adapt it to topics and parameters.
"""
