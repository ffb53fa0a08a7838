"""The graph contract of the fish robot stack, shared by every node.

Topic names, QoS profiles and event handlers, joint names and the entry-point helper live
here once so that a publisher and its subscribers cannot disagree. Names are relative, so a
whole robot can be pushed into a namespace with ``--ros-args -r __ns:=/fish1``.
"""

from fish_graph import topics
from fish_graph.events import (
    StackEvents,
    create_taken_subscription,
    subscription_events,
    take_queued,
)
from fish_graph.joints import JOINT_NAMES, NUM_JOINTS
from fish_graph.node_main import run_node
from fish_graph.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS

__all__ = [
    "COMMAND_QOS",
    "JOINT_NAMES",
    "NUM_JOINTS",
    "SENSOR_QOS",
    "STATE_QOS",
    "StackEvents",
    "create_taken_subscription",
    "run_node",
    "subscription_events",
    "take_queued",
    "topics",
]
