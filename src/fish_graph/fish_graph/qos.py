"""QoS profiles of the stack.

Sensor streams are best effort with a shallow queue (``qos_profile_sensor_data``): a late
sample is worth less than the next one. Commands, setpoints and states are reliable with a
depth of 10 so that a controller's once-per-cycle output is never silently dropped.
"""

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

SENSOR_QOS = qos_profile_sensor_data
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
STATE_QOS = COMMAND_QOS

# Lockstep progress: reliable, and deep enough that a subscriber busy for a few ticks loses
# none (a later report supersedes an earlier one anyway).
PROGRESS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# /clock as a lockstep node reads it: every tick of simulated time is one message, so none
# may be lost (rclpy's own time source keeps only the latest, best effort).
CLOCK_QOS = PROGRESS_QOS

# Sensor streams as their publishers offer them (the simulator's truth, the drivers'
# outputs): reliable, so each subscriber chooses. On the robot a subscriber takes
# SENSOR_QOS (best effort: a late sample is worth less than the next one); in lockstep it
# takes LOCKSTEP_QOS, since a sample lost there would change the run.
SENSOR_PUBLISH_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LOCKSTEP_QOS = PROGRESS_QOS
