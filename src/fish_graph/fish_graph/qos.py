"""QoS profiles of the stack.

Sensor streams are taken best effort with a shallow queue (``qos_profile_sensor_data``) on
the robot: a late sample is worth less than the next one. Their publishers offer them
reliably, so that a subscriber can choose: in lockstep simulated time the nodes of the loop
take them reliably (``LOCKSTEP_QOS``), since a sample lost there would change the run.
Commands, setpoints and states are reliable with a depth of 10 so that a controller's
once-per-cycle output is never silently dropped.
"""

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)


def _reliable(depth: int) -> QoSProfile:
    """Reliable, volatile, keeping the last ``depth`` messages."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


SENSOR_QOS = qos_profile_sensor_data
# The simulator's truth and the drivers' outputs as their publishers offer them.
SENSOR_PUBLISH_QOS = _reliable(5)
COMMAND_QOS = _reliable(10)
STATE_QOS = COMMAND_QOS
# Lockstep: the progress reports, the sensor streams the loop takes and /clock as a
# lockstep node reads it (every tick is one message; rclpy's own time source keeps only the
# latest, best effort), deep enough that a node busy for a few ticks loses none.
PROGRESS_QOS = _reliable(100)
LOCKSTEP_QOS = PROGRESS_QOS
CLOCK_QOS = PROGRESS_QOS
